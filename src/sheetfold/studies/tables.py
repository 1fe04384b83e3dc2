"""The markdown tables of REPRODUCTION.md, made from the study JSONs alone
(``sheetfold reproduce --table``): paper vs ours, the numerics and compute time of every
study, the quasistatic study's definitions and variants, the convergence study, the
viscosity study's rows and the pinned-feed study's points."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .common import DEFAULT_OUT, rel
from .registry import ORDER


def _study(folder: Path | str, name: str) -> Any:
    """A study's JSON from ``folder``, or None where it has not been run."""
    path = Path(folder) / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def _num(v, fmt: str) -> str:
    """A table cell: the number in ``fmt``, or "-" for none."""
    return "-" if v is None else format(v, fmt)


def comparison_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The markdown table of every ``folder/*.json`` comparison (REPRODUCTION.md)."""
    lines = ["| study | quantity | paper | ours | difference | target | result | note |",
             "|---|---|---|---|---|---|---|---|"]

    def f(v):
        if v is None:
            return "-"
        if isinstance(v, bool):
            return str(v)
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    for name in ORDER:
        path = Path(folder) / f"{name}.json"
        if not path.exists():
            lines.append(f"| {name} | (not run: `sheetfold reproduce {name}`) | | | | | | |")
            continue
        doc = json.loads(path.read_text())
        tag = "" if doc.get("preset") == "full" else f" ({doc.get('preset')} preset)"
        for r in doc.get("comparison", []):
            d = r.get("relative_difference")
            diff = (f"{100 * d:+.2f} %" if d is not None else f(r.get("difference")))
            res = {True: "PASS", False: "FAIL", None: ""}[r.get("pass")]
            cells = [f"{name}{tag}", r["quantity"], f(r["paper"]), f(r["ours"]), diff,
                     r.get("target", ""), res, r.get("note", "")]
            lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _case_numerics(doc: Any) -> list[dict[str, Any]]:
    """Every case record (method, spacing_lc, dt, ...) anywhere in a study JSON."""
    found = []
    if isinstance(doc, dict):
        if {"method", "spacing_lc", "dt", "id"} <= set(doc):
            found.append(doc)
        else:
            for v in doc.values():
                found += _case_numerics(v)
    elif isinstance(doc, list):
        for v in doc:
            found += _case_numerics(v)
    return found


def numerics_table(folder: Path | str = DEFAULT_OUT) -> str:
    """Per study and method: the cases the study ran itself, their particle spacings a0, time
    steps dt and contact stiffnesses, and the sum of their simulation wall times
    (``run_info.case_wall_seconds_by_method``: the compute time from scratch); the
    validation runs its own chains (its time: the study's wall time)."""
    lines = ["| study | method | cases | a0 / l_c | dt (s) | k_c / k_a | case wall time |",
             "|---|---|---|---|---|---|---|"]
    total, n_total = 0.0, 0
    for name in ORDER:
        path = Path(folder) / f"{name}.json"
        if not path.exists():
            continue
        doc = json.loads(path.read_text())
        ri = doc.get("run_info", {})
        recs = list({r["id"]: r for r in _case_numerics(doc)}.values())
        by = ri.get("case_wall_seconds_by_method")
        if name == "validation":
            total += ri.get("wall_seconds", 0.0)
            lines.append(f"| {name} | (own chains, rerun every time) | - | - | - | - | "
                         f"{ri.get('wall_seconds', 0):.0f} s |")
            continue
        own = doc.get("uncached_cases")
        if own:  # paths of equilibria, run by the study itself outside the case cache
            total += own["wall_seconds"]
            n_total += own["cases"]
            a0s = ", ".join(f"{v:g}" for v in own["spacing_lc"])
            lines.append(f"| {name} | {own['method']} (rerun every time) | {own['cases']} | "
                         f"{a0s} | - | 0 (rigid ground) | {_duration(own['wall_seconds'])} |")
            continue
        if by is None:  # a JSON from before run_info had the case times
            by = {m: {"cases": None, "wall_seconds": None} for m in
                  sorted({r["method"] for r in recs})}
        if not by:
            src = ", ".join(doc.get("settings", {}).get("sources", [])) or "other studies"
            lines.append(f"| {name} | (none: reads the cases of {src}) | 0 | - | - | - | - |")
            continue
        for m, e in by.items():
            rs = [r for r in recs if r["method"] == m]
            a0 = sorted({round(r["spacing_lc"], 4) for r in rs if r.get("spacing_lc")})
            dts = [r["dt"] for r in rs if r.get("dt")]
            kc = sorted({r.get("contact_stiffness_factor") for r in rs
                         if r.get("contact_stiffness_factor") is not None})
            a0s = (", ".join(f"{v:g}" for v in a0) if len(a0) <= 4 else
                   f"{a0[0]:g} - {a0[-1]:g}") if a0 else "-"
            dt = (f"{min(dts):.3g}" if max(dts) == min(dts) else
                  f"{min(dts):.3g} - {max(dts):.3g}") if dts else "-"
            w = e.get("wall_seconds")
            if w is not None:
                total += w
                n_total += e["cases"]
            lines.append(f"| {name} | {m} | {'-' if e['cases'] is None else e['cases']} | {a0s} | "
                         f"{dt} | {', '.join(f'{v:g}' for v in kc) or '-'} | "
                         f"{'-' if w is None else _duration(w)} |")
    lines.append(f"| total | | {n_total} | | | | {_duration(total)} |")
    return "\n".join(lines) + "\n"


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds:.0f} s ({seconds / 60:.1f} min)"
    return f"{seconds:.0f} s ({seconds / 3600:.2f} h)"


def quasistatic_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The quasistatic study: w_f, h_f slopes by definition, and every variant's first fold."""
    doc = _study(folder, "quasistatic")
    if doc is None:
        return ""
    pp, fi = doc["paper"], doc["fits"]
    lines = ["| quantity (slope against l_c) | curve 6 | curve 5 | curve 6 vs paper | "
             "curve 6 vs MK |", "|---|---|---|---|---|"]
    for key in ("width_centre_lc", "width_feed_lc", "width_loop_lc", "span_lc", "height_lc"):
        ref = ("fold_height_lc", "mk_fold_height_lc") if key == "height_lc" else \
            ("fold_width_lc", "mk_fold_width_lc")
        c6, c5 = (fi[f"{w}.{key}"]["proportional"] for w in ("curve6", "curve5"))
        lines.append(f"| {key} | {c6['slope']:.4g} +- {c6['slope_se']:.1g} | {c5['slope']:.4g} | "
                     f"{100 * rel(c6['slope'], pp[ref[0]]):+.1f} % | "
                     f"{100 * rel(c6['slope'], pp[ref[1]]):+.1f} % |")
    lines += ["", "| variant (E = 300 MPa) | method | dt (s) | w_f centre | loop width | h_f | "
              "closing footprint x | fed at closing | l_f |", "|---" * 9 + "|"]
    for name, v in doc.get("variants", {}).items():
        head = f"| {name} | {v.get('method')} | {v.get('dt') or 0:.3g} |"
        if not v.get("closed"):
            why = (f"{v.get('status')} at {v.get('fed_length_lc') or 0:.2f} l_c fed"
                   if v.get("status") != "completed" else
                   f"no closed fold in {v.get('fed_length_lc') or 0:.1f} l_c "
                   f"(widest spread {v.get('spread_max_lc') or 0:.2f})")
            lines.append(f"{head} {why} | | | | | |")
            continue
        c6 = v["curve6"]
        lines.append(f"{head} {c6['width_centre_lc']:.3f} | {c6['width_loop_lc']:.3f} | "
                     f"{c6['height_lc']:.4f} | {v['footprints_lc'][1]:+.2f} | "
                     f"{v['fed_at_close_lc']:.2f} | {v['fold_length_lc']:.1f} |")
    return "\n".join(lines) + "\n"


def _spacing_cell(r: dict[str, Any]) -> str:
    tilt = r.get("perturbation", 1e-3)
    return (f"{r['spacing_lc']:g}, a0 / {r.get('steps_per_particle', 4)}"
            + (f", tilt {tilt:g} rad" if tilt != 1e-3 else ""))


def _snap_cell(j: dict[str, Any] | None) -> str:
    if not j:
        return "-"
    return (f"{j['moved_lc']:.2f} l_c at {j['fed_length_lc']:.3f}, {j['step_a0']:.2g} a0, "
            f"{j['lowest_eigenvalue']:.3f}")


def quasistatic_limit_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The quasistatic-limit study: every path's first fold, the limit a0 -> 0, and the
    dynamic runs it is compared with."""
    doc = _study(folder, "quasistatic-limit")
    if doc is None:
        return ""

    lines = ["| path (quasistatic) | a0 / l_c, step | H / l_c | l_c / h | w_f / l_c | h_f / l_c | "
             "w_f, h_f at closing | fed at closing | closing x | widest | "
             "snaps (largest: moved, step, lowest eigenvalue before) | "
             "contact ratio | wall |", "|---" * 13 + "|"]
    seen = set()
    for part in ("spacing", "heights", "slenderness", "step", "perturbation"):
        for r in doc.get(part, []):
            key = (r["spacing_lc"], r["height_lc"], round(r["slenderness"], 3),
                   r.get("steps_per_particle"), r.get("perturbation"))
            if key in seen:
                continue
            seen.add(key)
            if not r.get("closed"):
                lines.append(f"| {part} | {_spacing_cell(r)} | {r['height_lc']:g} | "
                             f"{r['slenderness']:.0f} | no closed fold | | | | | | | | |")
                continue
            lines.append(
                f"| {part} | {_spacing_cell(r)} | {r['height_lc']:g} | {r['slenderness']:.0f} | "
                f"{r['width_from_feed_lc']:.4f} | {r['fold_height_lc']:.4f} | "
                f"{r['width_from_feed_close_lc']:.3f}, {r['fold_height_close_lc']:.3f} | "
                f"{r['fed_at_close_lc']:.3f} | {r['closing_x_lc']:+.3f} | "
                f"{r['spread_max_lc']:.3f} | {r['snaps']} ({_snap_cell(r.get('largest_snap'))}) | "
                f"{r['max_contact_ratio']:.2f} | {r['wall_seconds']:.0f} s |")
    if doc.get("limit"):
        lines += ["", "| a0 -> 0 (spacings halving) | finest | first order | measured order | "
                  "Richardson at it | vs MK |", "|---" * 6 + "|"]
    mk = {"width_from_feed_lc": doc["paper"]["mk_width_lc"],
          "fold_height_lc": doc["paper"]["mk_height_lc"]}
    for key, e in doc.get("limit", {}).items():
        ref = mk.get(key)
        lines.append(f"| {key} | {e['finest']:.5f} | {_num(e['first_order'], '.5f')} | "
                     f"{_num(e['order'], '.2f')} | {_num(e['measured_order'], '.5f')} | "
                     + (f"{100 * rel(e['value'], ref):+.2f} % |" if ref and e.get("value")
                        is not None else "- |"))
    dyn = (doc.get("dynamic") or {}).get("rows") or []
    if dyn:
        lines += ["", "| dynamic (study quasistatic), Fr | runs | method, a0 / l_c | "
                  "w_f / l_c (far end to feed line) | h_f / l_c | fed at closing | "
                  r"closing \|x\| |", "|---" * 7 + "|"]
        for r in dyn:
            lo, hi = r["width_from_feed_lc_range"]
            spread = f" ({lo:.3f} - {hi:.3f})" if r["runs"] > 1 else ""
            lines.append(f"| {r['froude']:g} | {r['runs']} | {r['method']}, "
                         f"{r['spacing_lc']:.2g} | {r['width_from_feed_lc']:.3f}{spread} | "
                         f"{r['fold_height_lc']:.4f} | {r['fed_at_close_lc']:.3f} | "
                         f"{r['closing_x_lc']:.3f} |")
    return "\n".join(lines) + "\n"


def convergence_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The convergence study: means +- standard errors over the same folds, and the relative
    change of each variant (in standard errors of the difference)."""
    doc = _study(folder, "convergence")
    if doc is None:
        return ""
    var = ("base", "a0/2", "dt/2")
    lines = ["| case | quantity | base | a0/2 | change | dt/2 | change |",
             "|---|---|---|---|---|---|---|"]
    for name, c in doc.get("cases", {}).items():
        v, ch, nu = c["values"], c["changes"], c["numerics"]
        lines.append(f"| {name} | a0 / l_c; dt (s) | " + " | | ".join(
            f"{nu[k]['spacing_lc']:g}; {nu[k]['dt']:.3g}" for k in var) + " | |")
        lines.append(f"| {name} | folds averaged | " + " | | ".join(
            str(v[k]["n"]) for k in var) + " | |")
        for q, label in (("fold_length", "l_f / l_c"), ("fold_width", "w_f / l_c"),
                         ("fold_height", "h_f / l_c")):
            cells = []
            for k in var:
                cells.append(f"{v[k][q + '_lc']:.4g} +- {v[k][q + '_se_lc']:.2g}")
                if k != "base":
                    d, z = ch[k][q + "_lc"], ch[k]["in_standard_errors"][q + "_lc"]
                    cells.append("-" if d is None else f"{100 * d:+.2f} % ({z:+.1f} SE)")
            lines.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def phase_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The phase-diagram study's V_c three ways per viscosity: the morphology bisection,
    the speed sweep's l_f(V0) curve crossing the paper's l_fc (how the paper reads V_c off
    Fig. 6) and Eq. 16, each against Eq. 16 with the paper's l_fc."""
    doc = _study(folder, "phase-diagram")
    if doc is None:
        return ""

    def cell(v, ref):
        if v is None:
            return "-"
        return f"{v:.3f}" + ("" if not ref else f" ({100 * (v / ref - 1):+.1f} %)")

    lines = ["| mu/mu_* | V_c/sqrt(gH): morphology bisection (bracket) | l_f(V0) crosses "
             "l_fc = 4.65 l_c | Eq. 16, paper's l_fc | Eq. 16, our l_fc |",
             "|---|---|---|---|---|"]
    for r in doc.get("rows", []):
        eq16 = r["critical_froude_eq16"]
        lo, hi = r["bracket"]
        lines.append(f"| {r['viscosity_ratio']:g} | {cell(r['critical_froude_sim'], eq16)} "
                     f"[{lo:.3f}, {hi:.3f}] | "
                     f"{cell(r['critical_froude_from_speed_curve'], eq16)} | {cell(eq16, None)} | "
                     f"{cell(r['critical_froude_eq16_our_lfc'], eq16)} |")
    return "\n".join(lines) + "\n"


def viscosity_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The viscosity study: one line per row of its JSON (a family's realisations pooled)."""
    doc = _study(folder, "viscosity")
    if doc is None:
        return ""

    lines = ["| options (fold definition) | mu/mu_* | Fr | a0 / l_c | dt (s) | runs | folds | "
             "l_f / l_c | w_f / l_c | h_f / l_c | morphology | steady | max angle (deg) |",
             "|---" * 13 + "|"]
    for r, d in zip(doc.get("rows", []), doc.get("row_details", [])):
        lf = _num(r["fold_length_lc"], ".3g")
        if r["fold_length_se_lc"] is not None:
            lf += f" +- {r['fold_length_se_lc']:.2g}"
        lines.append(f"| {r['options']} | {r['viscosity_ratio']:g} | {r['froude']:g} | "
                     f"{_num(r['spacing_lc'], '.3g')} | {_num(r['dt'], '.3g')} | "
                     f"{r['n_realisations']} | {d['n_folds']} | {lf} | "
                     f"{_num(r['fold_width_lc'], '.3g')} | {_num(r['fold_height_lc'], '.3g')} | "
                     f"{r['morphology'] or '-'} | {r['steady']} | "
                     f"{_num(d.get('max_bending_angle_deg'), '.0f')} |")
    return "\n".join(lines) + "\n"


def pinned_feed_table(folder: Path | str = DEFAULT_OUT) -> str:
    """The pinned-feed study: each (viscosity, speed) point's steady fold, clamped and
    pinned, and the pinned one's relative difference."""
    doc = _study(folder, "pinned-feed")
    if doc is None:
        return ""
    lines = ["| mu/mu_* | V0/sqrt(gH) | clamped l_f | pinned l_f | pinned - clamped | "
             "clamped w_f, h_f | pinned w_f, h_f | morphology (clamped, pinned) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in doc["rows"]:
        a, b, d = r["clamped"], r["pinned"], r["pinned_over_clamped_minus_1"]
        lines.append(
            f"| {r['viscosity_ratio']:g} | {r['froude']:g} | {_num(a['fold_length_lc'], '.3f')} | "
            f"{_num(b['fold_length_lc'], '.3f')} | "
            f"{'-' if d['fold_length_lc'] is None else format(100 * d['fold_length_lc'], '+.1f') + ' %'} | "
            f"{_num(a['fold_width_lc'], '.3f')}, {_num(a['fold_height_lc'], '.3f')} | "
            f"{_num(b['fold_width_lc'], '.3f')}, {_num(b['fold_height_lc'], '.3f')} | "
            f"{a['morphology'] or '-'}, {b['morphology'] or '-'} |")
    return "\n".join(lines) + "\n"


def all_tables(folder: Path | str = DEFAULT_OUT) -> str:
    """Every table, each followed by a blank line (those of studies not run left out)."""
    tables = (comparison_table(folder), numerics_table(folder), quasistatic_table(folder),
              quasistatic_limit_table(folder), phase_table(folder), convergence_table(folder),
              viscosity_table(folder), pinned_feed_table(folder))
    return "".join(t + "\n" for t in tables if t)
