"""The figures of ``sheetfold reproduce``, drawn from a study's JSON alone, styled like the
paper's (black lines and open symbols, lengths in units of l_c); the paper's own numbers or
laws overlaid in red where it gives them."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import paper

PAPER_COLOR = "#c0392b"
MARKERS = "osD^v<>ph"
LINES = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]


def _figure(w: float, h: float, ncols: int = 1, nrows: int = 1, **kw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.family": "serif", "mathtext.fontset": "dejavuserif",
                         "font.size": 9, "axes.linewidth": 0.8, "xtick.direction": "in",
                         "ytick.direction": "in", "xtick.top": True, "ytick.right": True,
                         "legend.frameon": False})
    fig, axes = plt.subplots(nrows, ncols, figsize=(w, h), squeeze=False, **kw)
    return fig, axes


def _save(fig, path: Path | str, dpi: int = 130) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _stamp(fig, doc: dict[str, Any]) -> None:
    preset = doc.get("preset", "full")
    m = (doc.get("method") or {}).get("used")
    text = f"sheetfold reproduce {doc.get('study')}" + (f" --preset {preset}" if preset != "full"
                                                         else "")
    if m:
        text += f"  (method: {m})"
    fig.text(0.995, 0.005, text, ha="right", va="bottom", fontsize=6, color="0.45")


def _finish(fig, doc: dict[str, Any], path: Path, a, xlabel: str, ylabel: str, title: str,
            title_size: float = 8.0) -> None:
    """The last panel's labels, title and legend (upper left), the stamp, and the file."""
    a.set_xlabel(xlabel)
    a.set_ylabel(ylabel)
    a.set_title(title, fontsize=title_size)
    a.legend(fontsize=6, loc="upper left")
    _stamp(fig, doc)
    _save(fig, path)


def _plain_log_axes(a) -> None:
    """Log axes labelled in plain numbers, the minor ticks at 2, 3 and 5 too (a range of
    less than a decade still has labels)."""
    from matplotlib.ticker import FuncFormatter

    def minor(v, _):
        m = v / 10 ** math.floor(math.log10(v) + 1e-9)
        return f"{v:g}" if round(m) in (2, 3, 5) and abs(m - round(m)) < 1e-6 else ""

    for axis in (a.xaxis, a.yaxis):
        if axis.get_scale() == "log":
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(FuncFormatter(minor))
    a.tick_params(which="minor", labelsize=6)


def _shape(ax, pts, **kw):
    a = np.asarray(pts, dtype=float)
    if a.size:
        ax.plot(a[:, 0], a[:, 1], **kw)


def _sheet_frame(ax, ylim) -> None:
    """A panel of sheet shapes: the ground, the feed line, equal axes in units of l_c."""
    ax.axhline(0, color="k", lw=0.6)
    ax.axvline(0, color="0.5", lw=0.6, ls=":")
    ax.set_aspect("equal")
    ax.set_ylim(*ylim)
    ax.set_xlabel("$x / l_c$")
    ax.set_ylabel("$y / l_c$")


# ----------------------------------------------------------------------------- validation

def plot_validation(doc: dict[str, Any], path: Path) -> None:
    fig, ax = _figure(9.0, 3.4, ncols=2)
    a, b = ax[0]
    el = doc["elastica"]
    tc = np.asarray(el.get("theory_curve") or [], dtype=float)
    if tc.size:
        a.plot(tc[:, 0], tc[:, 1], "k-", lw=1, label="extensible elastica (shooting)")
    rows = el["rows"]
    a.plot([r["end_shortening"] for r in rows], [r["deflection_sim"] for r in rows], "o",
           mfc="none", mec="k", ls="--", color="k", lw=0.6, label="particle model (ours)")
    a.set_xlabel(r"$\Delta L / L_0$")
    a.set_ylabel(r"$\zeta / h$")
    a.set_title(f"(a) Fig. 11: clamped film, N = {el['film']['particles']}, "
                f"max error {100 * el['max_abs_error']:.2f} %", fontsize=8.5)
    a.legend(fontsize=7, loc="lower right")
    beam = doc["damped_beam"]
    nu = np.array([r["viscosity"] for r in beam["rows"]])
    b.plot(nu, [r["damping_ratio_theory"] for r in beam["rows"]], "k-", lw=1,
           label=r"theory $\zeta_1 = (\pi^2\nu/2L^2)\sqrt{\rho I/EA}$")
    b.plot(nu, [r["damping_ratio_sim"] for r in beam["rows"]], "o", mfc="none", mec="k",
           label=f"particle model (ours), N = {beam['rows'][0]['particles']}")
    pp = [(r["viscosity"], r["paper"]["damping_ratio_sim"]) for r in beam["rows"] if r.get("paper")]
    if pp:
        b.plot(*zip(*pp), "x", color=PAPER_COLOR, ms=7, label="paper, Table II (simulation)")
    b.set_xlabel(r"$\nu$ (m$^2$/s)")
    b.set_ylabel(r"$\zeta_1$")
    ok = "all rows pass" if beam.get("pass") else "SOME ROWS FAIL"
    b.set_title(f"(b) Table II: damped simply supported beam ({ok})", fontsize=8.5)
    b.legend(fontsize=7, loc="upper left")
    _stamp(fig, doc)
    _save(fig, path)


# ----------------------------------------------------------------------------- quasistatic

def plot_quasistatic(doc: dict[str, Any], path: Path) -> None:
    fig, ax = _figure(10.0, 3.8, ncols=2, gridspec_kw={"width_ratios": [1.5, 1]})
    a, b = ax[0]
    runs = [r for r in doc.get("runs", []) if r.get("shapes")]
    if runs:
        r = runs[len(runs) // 2]
        for i, (c, pts) in enumerate(sorted(r["shapes"].items())):
            _shape(a, pts, color="k", lw=1.0 if c != "6" else 1.8, ls=LINES[i % len(LINES)],
                   label=f"{c}: t = {r['events'][c]['time']:.1f} s, fed "
                         f"{r['events'][c]['fed_length_lc']:.1f} $l_c$")
        _sheet_frame(a, (-0.3, 4.5))
        c6 = r.get("curve6")
        if c6:
            a.set_title(f"(a) Fig. 2: first fold, $V_0$ = {doc['settings']['froude']:g}"
                        f"$\\sqrt{{gH}}$, $l_c$ = {1e3 * r['l_c']:.1f} mm; curve 6: "
                        f"$w_f$ = {c6['width_centre_lc']:.3f}, $h_f$ = {c6['height_lc']:.3f} $l_c$",
                        fontsize=8)
        a.legend(fontsize=6, loc="upper right")
    closed = [r for r in doc.get("runs", []) if r.get("closed")]
    if closed:
        lc = np.array([1e3 * r["l_c"] for r in closed])
        w = np.array([1e3 * r["l_c"] * r["curve6"]["width_centre_lc"] for r in closed])
        h = np.array([1e3 * r["l_c"] * r["curve6"]["height_lc"] for r in closed])
        xx = np.linspace(0, 1.1 * lc.max(), 50)
        b.plot(lc, w, "ks", mfc="none", label="$w_f$ (ours)")
        b.plot(lc, h, "ko", mfc="none", label="$h_f$ (ours)")
        if doc.get("fold_width_lc"):
            b.plot(xx, doc["fold_width_lc"] * xx, "k-", lw=1,
                   label=f"fit $w_f$ = {doc['fold_width_lc']:.3f} $l_c$")
            b.plot(xx, doc["fold_height_lc"] * xx, "k--", lw=1,
                   label=f"fit $h_f$ = {doc['fold_height_lc']:.4f} $l_c$")
        b.plot(xx, paper.QUASISTATIC_WIDTH_LC * xx, "-", color=PAPER_COLOR, lw=0.8,
               label=f"paper $w_f$ = {paper.QUASISTATIC_WIDTH_LC} $l_c$")
        b.plot(xx, paper.QUASISTATIC_HEIGHT_LC * xx, "--", color=PAPER_COLOR, lw=0.8,
               label=f"paper $h_f$ = {paper.QUASISTATIC_HEIGHT_LC} $l_c$")
        b.plot(xx, paper.MK_WIDTH_LC * xx, ":", color="0.4", lw=0.8,
               label=f"MK $w_f$ = {paper.MK_WIDTH_LC}, $h_f$ = {paper.MK_HEIGHT_LC} $l_c$")
        b.plot(xx, paper.MK_HEIGHT_LC * xx, ":", color="0.4", lw=0.8)
        b.set_xlim(0, xx[-1])
        b.set_ylim(0, None)
    _finish(fig, doc, path, b, "$l_c$ (mm)", "$w_f$, $h_f$ (mm)",
            "(b) Fig. 3: fold width and height vs $l_c$", title_size=8.5)


# ----------------------------------------------------------------------------- dynamic

def plot_dynamic(doc: dict[str, Any], path: Path) -> None:
    fig, ax = _figure(11.0, 4.6, ncols=2, gridspec_kw={"width_ratios": [1, 2.4]})
    a, b = ax[0]
    sh = doc.get("shapes", {})
    for i, f in enumerate(sh.get("first_fold", [])):
        _shape(a, f["shape"], color="k", lw=1.0, ls=LINES[i % len(LINES)],
               label=f"{i + 1}: t = {f['time']:.3f} s")
    _sheet_frame(a, (-0.3, None))
    s = doc["settings"]
    a.set_title(f"(a) Fig. 4: the first fold\n$H$ = {s['height_lc']:g} $l_c$, "
                f"$V_0/\\sqrt{{gH}}$ = {s['froude']:g}, $\\mu/\\mu_*$ = {s['viscosity_ratio']:g}",
                fontsize=8)
    a.legend(fontsize=6, loc="upper right")
    st = sh.get("steady")
    if st:
        _shape(b, st["shape"], color="k", lw=0.8)
    _sheet_frame(b, (-0.3, 2.5))

    def pm(k):
        v, e = doc.get(k), doc.get(k.replace("_lc", "_std_lc"))
        return "-" if v is None else (f"{v:.3f}" + (f" $\\pm$ {e:.3f}" if e else ""))

    b.set_title(f"(b) Fig. 5: steady state (t = {st['time']:.2f} s; folds overlap: no "
                f"self-contact)\n$l_f$ = {pm('fold_length_lc')}, $w_f$ = {pm('fold_width_lc')}, "
                f"$h_f$ = {pm('fold_height_lc')} $l_c$, {doc.get('morphology')} contact"
                if st else "(b) Fig. 5", fontsize=8)
    _stamp(fig, doc)
    _save(fig, path)


# ----------------------------------------------------------------------------- speed sweep

def plot_speed_sweep(doc: dict[str, Any], path: Path) -> None:
    fig, ax = _figure(5.6, 4.4)
    a = ax[0][0]
    phis = {r["viscosity_ratio"]: r for r in doc.get("phi", [])}
    allfr = []
    for i, cv in enumerate(doc.get("curves", [])):
        pts = [p for p in cv["points"] if p["fold_length_lc"] is not None]
        if not pts:
            continue
        fr = np.array([p["froude"] for p in pts])
        lf = np.array([p["fold_length_lc"] for p in pts])
        err = np.array([p.get("fold_length_std_lc") or 0.0 for p in pts])
        allfr += list(fr)
        mu = cv["viscosity_ratio"]
        mk = MARKERS[i % len(MARKERS)]
        a.errorbar(fr, lf, yerr=err, fmt=mk + "-", color="k", mfc="none", ms=5, lw=0.9,
                   capsize=2, label=f"$\\mu/\\mu_*$ = {mu:g} ($\\mu$ = {cv['viscosity']:.0f} Pa s)")
        open_ = [p for p in pts if p["morphology"] == "point"]
        if open_:
            a.plot([p["froude"] for p in open_], [p["fold_length_lc"] for p in open_], mk,
                   color="k", ms=3)
        r = phis.get(mu)
        if r and r.get("phi"):
            xx = np.geomspace(min(r["froude_used"]) / 1.6, max(fr) * 1.2, 20)
            a.plot(xx, paper.eq13(r["phi"], xx), ls="--", color=PAPER_COLOR, lw=0.8,
                   label=f"Eq. 13, $\\varphi$ = {r['phi']:.2f} (slope {r['slope']:.2f})"
                   if r.get("slope") is not None else f"Eq. 13, $\\varphi$ = {r['phi']:.2f}")
    a.axhline(paper.CRITICAL_FOLD_LENGTH_LC, color="0.6", lw=0.6, ls=":")
    if allfr:
        a.text(min(allfr), paper.CRITICAL_FOLD_LENGTH_LC * 1.04, "paper $l_{f,c}$ = 4.65 $l_c$",
               fontsize=6.5, color="0.4")
    a.set_xscale("log")
    a.set_yscale("log")
    _plain_log_axes(a)
    a.set_xlabel(r"$V_0/\sqrt{gH}$")
    a.set_ylabel("$l_f / l_c$")
    a.set_title("Fig. 6: steady fold length (small filled symbols: point contact;\n"
                "dashed red: Eq. 13 with our $\\varphi(\\mu)$; the paper's points are not tabulated)",
                fontsize=8)
    a.legend(fontsize=6, loc="lower left")
    _stamp(fig, doc)
    _save(fig, path)


# ----------------------------------------------------------------------------- geometry

def plot_geometry(doc: dict[str, Any], path: Path) -> None:
    fig, ax = _figure(10.0, 4.0, ncols=2)
    a, b = ax[0]
    pts = doc.get("points", [])
    lf = np.array([p["fold_length_lc"] for p in pts], dtype=float)
    h = np.array([p["fold_height_lc"] for p in pts], dtype=float)
    w = np.array([p["fold_width_lc"] for p in pts], dtype=float)
    pt = np.array([p["morphology"] == "point" for p in pts], dtype=bool)
    fp = doc.get("fold_points", [])
    if fp:
        flf = np.array([p["fold_length_lc"] for p in fp], dtype=float)
        a.plot(flf, [p["fold_height_lc"] for p in fp], ".", color="0.8", ms=3,
               label="every fold", zorder=0)
        b.plot(flf, [p["fold_width_lc"] for p in fp], ".", color="0.8", ms=3, zorder=0)
    xmax = max([8.0] + list(lf[np.isfinite(lf)] + 0.5))
    xx = np.linspace(0, xmax, 50)
    for axis, y, name in ((a, h, "$h_f$"), (b, w, "$w_f$")):
        if len(lf):
            axis.plot(lf[pt], y[pt], "ko", mfc="none", ms=5, label="point contact (steady, ours)")
            axis.plot(lf[~pt], y[~pt], "ks", mfc="none", ms=5, label="line contact (steady, ours)")
    lfc = doc.get("critical_fold_length_lc")
    if doc.get("m") is not None:
        x1 = np.linspace(0, lfc or paper.CRITICAL_FOLD_LENGTH_LC, 20)
        a.plot(x1, doc["m"] * x1 + doc["n"], "k-", lw=1,
               label=f"ours: $h_f$ = {doc['m']:.3f} $l_f$ + {doc['n']:.3f}")
    if doc.get("height_plateau_lc") is not None:
        a.plot([lfc or paper.CRITICAL_FOLD_LENGTH_LC, xmax], [doc["height_plateau_lc"]] * 2,
               "k-", lw=1)
    x1 = np.linspace(0, paper.CRITICAL_FOLD_LENGTH_LC, 20)
    a.plot(x1, paper.eq14(x1), "--", color=PAPER_COLOR, lw=0.8,
           label=f"paper Eq. 14: {paper.M} $l_f$ + {paper.N}")
    a.plot([paper.CRITICAL_FOLD_LENGTH_LC, xmax], [paper.HEIGHT_PLATEAU_LC] * 2, "--",
           color=PAPER_COLOR, lw=0.8, label="paper: ~0.9 $l_c$ plateau")
    a.axvline(paper.CRITICAL_FOLD_LENGTH_LC, color=PAPER_COLOR, lw=0.6, ls=":")
    if lfc:
        a.axvline(lfc, color="k", lw=0.6, ls=":")
        a.text(lfc, 0.05, f" $l_{{f,c}}$ = {lfc:.2f}\n (paper 4.65)", fontsize=7)
    a.set_xlabel("$l_f / l_c$")
    a.set_ylabel("$h_f / l_c$")
    a.set_title("(a) Fig. 7(a): fold height", fontsize=8.5)
    a.legend(fontsize=6, loc="lower right")
    a.set_xlim(0, xmax)
    a.set_ylim(0, None)
    if doc.get("p") is not None:
        b.plot(xx, doc["p"] * xx + doc["q"], "k-", lw=1,
               label=f"ours: $w_f$ = {doc['p']:.3f} $l_f$ {doc['q']:+.3f}")
    b.plot(xx, paper.eq15(xx), "--", color=PAPER_COLOR, lw=0.8,
           label=f"paper Eq. 15: {paper.P} $l_f$ {paper.Q:+}")
    b.set_xlabel("$l_f / l_c$")
    b.set_ylabel("$w_f / l_c$")
    b.set_title("(b) Fig. 7(b): fold width", fontsize=8.5)
    b.legend(fontsize=6, loc="upper left")
    b.set_xlim(0, xmax)
    b.set_ylim(0, None)
    _stamp(fig, doc)
    _save(fig, path)


# ----------------------------------------------------------------------------- phase diagram

def plot_phase_diagram(doc: dict[str, Any], path: Path) -> None:
    fig, ax = _figure(5.6, 4.2)
    a = ax[0][0]
    rows = doc.get("rows", [])
    mu = np.array([r["viscosity_ratio"] for r in rows], dtype=float)

    def col(k):
        return np.array([np.nan if r.get(k) is None else r[k] for r in rows], dtype=float)

    vc = col("critical_froude_sim")
    lo = np.array([r["bracket"][0] for r in rows], dtype=float)
    hi = np.array([r["bracket"][1] for r in rows], dtype=float)
    ok = np.isfinite(vc)
    if ok.any():
        a.errorbar(mu[ok], vc[ok], yerr=[vc[ok] - lo[ok], hi[ok] - vc[ok]], fmt="ko-",
                   mfc="none", ms=5, lw=1, capsize=2, label="simulation (bisection, ours)")
    e16 = col("critical_froude_eq16")
    if np.isfinite(e16).any():
        a.plot(mu, e16, "--", color=PAPER_COLOR, lw=1,
               label=r"Eq. 16: $\varphi(\mu)/4.65$ (our $\varphi$)")
    e16o = col("critical_froude_eq16_our_lfc")
    if np.isfinite(e16o).any():
        a.plot(mu, e16o, ":", color="k", lw=1, label=r"$\varphi(\mu)/l_{f,c}$ (our $l_{f,c}$)")
    crv = col("critical_froude_from_speed_curve")
    if np.isfinite(crv).any():
        a.plot(mu, crv, "x", color="0.4", label="Fig. 6 curve at $l_f$ = 4.65 $l_c$")
    top = np.nanmax(np.concatenate([hi, e16, [1.0]]))
    a.set_ylim(0, 1.25 * top)
    a.text(0.05, 0.92, "point contact", transform=a.transAxes, fontsize=8)
    a.text(0.65, 0.05, "line contact", transform=a.transAxes, fontsize=8)
    a.set_xlabel(r"$\mu/\mu_*$")
    a.set_ylabel(r"$V_c/\sqrt{gH}$")
    a.set_title("Fig. 8: phase diagram of the fold morphology", fontsize=8.5)
    a.legend(fontsize=6.5, loc="upper right")
    _stamp(fig, doc)
    _save(fig, path)


# ----------------------------------------------------------------------------- convergence

def plot_convergence(doc: dict[str, Any], path: Path) -> None:
    cases = doc.get("cases", {})
    fig, ax = _figure(4.0 * max(1, len(cases)), 3.4, ncols=max(1, len(cases)))
    keys = ("fold_length_lc", "fold_width_lc", "fold_height_lc")
    names = ("$l_f$", "$w_f$", "$h_f$")
    tol = doc.get("tolerance", 0.02)
    for a, (name, c) in zip(ax[0], cases.items()):
        x = np.arange(3)
        for j, (var, mk) in enumerate((("a0/2", "s"), ("dt/2", "o"))):
            ch = c["changes"][var]
            v = [100 * (ch[k] if ch[k] is not None else np.nan) for k in keys]
            a.plot(x + 0.1 * (j - 0.5), v, mk, color="k", mfc="none" if j else "k",
                   label=f"{var} vs base")
        a.axhspan(-100 * tol, 100 * tol, color="0.9", zorder=0)
        a.axhline(0, color="k", lw=0.6)
        a.set_xticks(x, names)
        a.set_ylabel("change (%)")
        b = c["values"]["base"]
        for j, var in enumerate(("a0/2", "dt/2")):
            v = c["values"][var]
            err = [100 * math.hypot(v[k.replace("_lc", "_se_lc")] or 0,
                                    b[k.replace("_lc", "_se_lc")] or 0) / (b[k] or 1)
                   for k in keys]
            ch = c["changes"][var]
            a.errorbar(np.arange(3) + 0.1 * (j - 0.5),
                       [100 * (ch[k] if ch[k] is not None else np.nan) for k in keys],
                       yerr=err, fmt="none", ecolor="0.5", lw=0.8, capsize=2)
        a.set_title(f"{name}: Fr = {c['settings']['froude']:g}, $\\mu/\\mu_*$ = "
                    f"{c['settings']['viscosity_ratio']:g}, a0 = {c['settings']['spacing_lc']:g} "
                    f"$l_c$\nbase: $l_f$ = {b['fold_length_lc'] or float('nan'):.2f} $l_c$ "
                    f"({b['n']} folds), {b['morphology']}; bars: 1 SE", fontsize=7.5)
        a.legend(fontsize=6.5)
    _stamp(fig, doc)
    _save(fig, path)


# ----------------------------------------------------------------------------- viscosity

TOUCHDOWN_FOLDS = "; touchdown folds"  #: the viscosity study's label of touchdown-bounded folds




def _viscosity_rows(doc: dict[str, Any], variant: str = "a0") -> list[dict[str, Any]]:
    return [r for r, d in zip(doc.get("rows", []), doc.get("row_details", []))
            if d["variant"] == variant and r["fold_length_lc"] is not None]


def _viscosity_fig6(a, doc: dict[str, Any], options: str, touchdown: bool) -> None:
    """Fig. 6 for one model: l_f against the speed, one curve per viscosity (a0 rows);
    solid: alternating folds, dashed grey (``touchdown``): touchdown-bounded folds."""
    for td, color, ls in (("", "k", "-"), (TOUCHDOWN_FOLDS, "0.6", "--"))[:1 + touchdown]:
        rows = [r for r in _viscosity_rows(doc) if r["options"] == options + td]
        for i, mu in enumerate(sorted({r["viscosity_ratio"] for r in rows})):
            pts = sorted((r["froude"], r["fold_length_lc"], r["fold_length_se_lc"] or 0.0)
                         for r in rows if r["viscosity_ratio"] == mu)
            fr, lf, se = (np.array(v) for v in zip(*pts))
            a.errorbar(fr, lf, yerr=se, fmt=MARKERS[i % len(MARKERS)], ls=ls, color=color,
                       mfc="none", ms=5, lw=0.8, capsize=2,
                       label=f"$\\mu/\\mu_*$ = {mu:g}" + (" (touchdown folds)" if td else ""))
    a.set_xscale("log")
    a.set_yscale("log")
    _plain_log_axes(a)
    a.set_xlabel(r"$V_0/\sqrt{gH}$")
    a.set_ylabel("$l_f / l_c$ (mean $\\pm$ 1 SE)")
    a.set_title(f"Fig. 6: {options} (a0 = {doc['settings']['spacing_lc']:g} $l_c$)", fontsize=8)
    a.legend(fontsize=5.5)


def _viscosity_trend(a, doc: dict[str, Any], ours: str) -> None:
    """l_f against the viscosity: the paper-literal set at a0, a0/2, dt/2 (and at a0 with the
    touchdown-bounded folds) and our defaults to the highest viscosity."""
    fams: dict[tuple, list] = {}
    for r, d in zip(doc.get("rows", []), doc.get("row_details", [])):
        literal = "paper-literal, reference"
        if r["fold_length_lc"] is not None and r["options"] in (literal, ours,
                                                                  literal + TOUCHDOWN_FOLDS):
            name = r["options"].split(",")[0] + (" (touchdown folds)" if r["options"].endswith(
                TOUCHDOWN_FOLDS) else "")
            fams.setdefault((name, d["variant"], r["froude"]), []).append(r)
    for i, ((opt, var, fr), rs) in enumerate(sorted(fams.items())):
        rs.sort(key=lambda r: r["viscosity_ratio"])
        a.errorbar([r["viscosity_ratio"] for r in rs], [r["fold_length_lc"] for r in rs],
                   yerr=[r["fold_length_se_lc"] or 0.0 for r in rs],
                   fmt=MARKERS[i % len(MARKERS)], ls=LINES[i % len(LINES)],
                   color="k" if opt.startswith("paper") else "0.55", mfc="none", ms=4, lw=0.8,
                   capsize=2, label=f"{opt}, {var}, Fr = {fr:g}")
    a.set_xscale("symlog", linthresh=1.0)
    a.set_yscale("log")
    _plain_log_axes(a)
    a.set_xlabel(r"$\mu/\mu_*$ (symlog; 7.4 = 2000 Pa s, 37000 = 1e7 Pa s)")
    a.set_ylabel("$l_f / l_c$")
    a.set_title("$l_f$ against the viscosity (black: paper-literal; grey: our defaults)",
                fontsize=8)
    a.legend(fontsize=5.5)


def _viscosity_options(a, doc: dict[str, Any]) -> None:
    """Each literal option alone (and the baseline, and all of them): the change of l_f from
    mu = 0 to the options' highest viscosity, both fold definitions."""
    s = doc["settings"]
    mu = max(s["option_viscosity_ratios"])
    ts = [t for t in doc.get("trends", []) if t["variant"] == "a0"
          and t["froude"] == s["option_froude"] and t["viscosity_ratio"] == mu
          and t["options"].split(";")[0] in {"paper-literal, reference", "defaults, reference"}
          | {o for o in (t["options"].split(";")[0],) if o.startswith("defaults + ")}]
    ts.sort(key=lambda t: (t["options"].endswith(TOUCHDOWN_FOLDS), t["options"]))
    y = np.arange(len(ts))
    for td, mk in ((False, "o"), (True, "s")):
        sel = [i for i, t in enumerate(ts) if t["options"].endswith(TOUCHDOWN_FOLDS) == td]
        a.errorbar([100 * ts[i]["change"] for i in sel], y[sel],
                   xerr=[100 * (ts[i]["change_se"] if ts[i]["change_se"] is not None
                                else np.nan) for i in sel],
                   fmt=mk, color="k" if not td else "0.5", mfc="none", capsize=2,
                   label="touchdown folds" if td else "alternating folds")
    a.axvline(0, color="k", lw=0.6)
    a.set_yticks(y, [t["options"].replace("defaults + ", "+ ").replace(", reference", "")
                     .replace(TOUCHDOWN_FOLDS, "") for t in ts], fontsize=5.5)
    a.set_xlabel(f"change of $l_f$, $\\mu$ = 0 $\\to$ {mu:g} $\\mu_*$ (%)")
    a.set_title(f"literal options alone on our defaults (reference, Fr = "
                f"{s['option_froude']:g}; bars: 1 SE)", fontsize=8)
    a.legend(fontsize=6)


def plot_viscosity(doc: dict[str, Any], path: Path) -> None:
    """Fig. 6 for the paper-literal model and ours, l_f against mu, the options alone."""
    ours = "defaults, " + doc["method"]["used"]
    fig, ax = _figure(9.0, 7.0, ncols=2, nrows=2)  # at 110 dpi: under 200 KB as a PNG
    _viscosity_fig6(ax[0][0], doc, "paper-literal, reference", touchdown=True)
    _viscosity_fig6(ax[0][1], doc, ours, touchdown=False)
    _viscosity_trend(ax[1][0], doc, ours)
    _viscosity_options(ax[1][1], doc)
    _stamp(fig, doc)
    _save(fig, path, dpi=110)


# ----------------------------------------------------------------------------- pinned feed

def plot_pinned_feed(doc: dict[str, Any], path: Path) -> None:
    """(a) l_f against V0 per viscosity, clamped (filled, solid) and pinned (open, dashed);
    (b) w_f and h_f against l_f, both feeds."""
    fig, ax = _figure(10.0, 4.2, ncols=2)
    a, b = ax[0]
    for feed, ls, fill in (("clamped", "-", "k"), ("pinned", "--", "none")):
        f = doc["feeds"][feed]
        for i, cv in enumerate(f["curves"]):
            pts = [p for p in cv["points"] if p["fold_length_lc"] is not None]
            if not pts:
                continue
            mk = MARKERS[i % len(MARKERS)]
            a.plot([p["froude"] for p in pts], [p["fold_length_lc"] for p in pts], mk, ls=ls,
                   color="k", mfc=fill, ms=5, lw=0.9,
                   label=f"{feed}, $\\mu/\\mu_*$ = {cv['viscosity_ratio']:g}")
            for p in pts:
                b.plot(p["fold_length_lc"], p["fold_width_lc"], mk, color="k", mfc=fill, ms=4)
                b.plot(p["fold_length_lc"], p["fold_height_lc"], mk, color="0.5", mfc=fill, ms=4)
    a.axhline(paper.CRITICAL_FOLD_LENGTH_LC, color="0.6", lw=0.6, ls=":")
    a.set_xscale("log")
    a.set_yscale("log")
    _plain_log_axes(a)
    a.set_xlabel(r"$V_0/\sqrt{gH}$")
    a.set_ylabel("$l_f / l_c$")
    a.set_title("(a) steady fold length (dotted: the paper's $l_{f,c}$ = 4.65 $l_c$)", fontsize=8)
    a.legend(fontsize=6, loc="lower left")
    x = np.linspace(0.5, 12.0, 20)
    b.plot(x, paper.eq15(x), color=PAPER_COLOR, lw=0.8, ls="--", label="Eq. 15 (paper)")
    x14 = np.linspace(0.5, paper.CRITICAL_FOLD_LENGTH_LC, 10)  # point contact, below l_fc
    b.plot(x14, paper.eq14(x14), color=PAPER_COLOR, lw=0.8, ls=":", label="Eq. 14 (paper)")
    _finish(fig, doc, path, b, "$l_f / l_c$", "$w_f / l_c$ (black), $h_f / l_c$ (grey)",
            "(b) fold width and height (filled: clamped, open: pinned)")
