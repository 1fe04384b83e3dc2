"""Fold analysis on synthetic sheets with known l_f, w_f, h_f and morphology.

The synthetic sheet is a chain of analytic folds alternating sides (docs/fold_analysis.md):
each fold starts at the footprint x = -s c on the ground, lies flat over a length g, rises
in a straight line to height d at x = s (W - R), turns round the far end on a semicircle of
radius R (far end at x = s W), comes back along the top at height d + 2 R, turns down on a
quarter circle and drops vertically to its closing footprint x = s c.  So w_f = W (from the
centre line x = 0 between the footprints), h_f = d + 2 R, the sheet on the ground is g
(plus the bit of the rise below the contact height) and l_f is the sum of the pieces.
It is sampled at spacing a0 and "laid down" frame by frame with the unlaid rest hanging
vertically above the laying point, as a feed would.

Tolerances are tied to the sampling: fold boundaries are particles, so l_f is exact to
one spacing a0; w_f and h_f are sampled extremes of circles of radius R, exact to
a0^2 / (8 R) (the footprints are put on particles); the contact run is exact to 2 a0 plus the part of
the curve within the contact height of the ground (sqrt(2 R y_c) on a circle, y_c L / d on
the rise).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sheetfold import io
from sheetfold.analysis import folds as fa

LC = 0.04  # m
DYNAMIC = Path(__file__).resolve().parents[1] / "examples" / "dynamic.toml"
A0 = 0.1 * LC


# ----------------------------------------------------------------------------- synthetic sheet

def _fold_pieces(s: int, c: float, W: float, R: float, g: float, d: float):
    """Pieces of one fold (side s) as a list of callables u in [0, 1] -> (x, y) and lengths."""
    pieces = []

    def line(p, q):
        p, q = np.asarray(p, float), np.asarray(q, float)
        return (lambda u: p + (q - p) * u), float(np.hypot(*(q - p)))

    def arc(cx, cy, r, a0_, a1_):
        return (lambda u: np.array([cx + r * math.cos(a0_ + (a1_ - a0_) * u),
                                    cy + r * math.sin(a0_ + (a1_ - a0_) * u)])), abs(a1_ - a0_) * r

    pieces.append(line((-c, 0.0), (-c + g, 0.0)))
    pieces.append(line((-c + g, 0.0), (W - R, d)))
    pieces.append(arc(W - R, d + R, R, -math.pi / 2, math.pi / 2))
    pieces.append(line((W - R, d + 2 * R), (c + R, d + 2 * R)))
    pieces.append(arc(c + R, d + R, R, math.pi / 2, math.pi))
    pieces.append(line((c, d + R), (c, 0.0)))
    # mirror for the left side
    out = []
    for f, length in pieces:
        if length <= 0:
            continue
        out.append(((lambda f: (lambda u: f(u) * np.array([s, 1.0])))(f), length))
    return out


def synthetic_sheet(specs, a0=A0, hang=3 * LC):
    """(positions of the laid sheet plus a hanging tail, fold lengths, fold ends in arclength).

    ``specs`` is a list of dicts (s, c, W, R, g, d) in metres; consecutive folds must share
    their footprint (c of fold j = c of fold j+1 with opposite s).
    """
    pieces, lengths = [], []
    for sp in specs:
        p = _fold_pieces(**sp)
        pieces += p
        lengths.append(sum(length for _, length in p))
    # the next fold's start on the ground, so that the last fold's end touches down
    last = specs[-1]
    tail = np.array([last["s"] * last["c"], 0.0]), np.array([-last["s"], 0.0]) * 0.5 * LC
    pieces.append(((lambda u: tail[0] + tail[1] * u), 0.5 * LC))
    total = sum(length for _, length in pieces)
    starts = np.cumsum([0.0] + [length for _, length in pieces])
    n = int(total / a0) + 1
    s = np.arange(n) * a0
    pos = np.empty((n, 2))
    for i, si in enumerate(s):
        k = min(int(np.searchsorted(starts, si, side="right")) - 1, len(pieces) - 1)
        f, length = pieces[k]
        pos[i] = f(min((si - starts[k]) / length, 1.0))
    ends = np.cumsum(lengths)
    # the particle nearest each footprint touches the ground there (a discrete sheet that
    # lands always has a particle in contact; this moves it by at most a0 / 2)
    for e, sp in zip(ends, specs):
        pos[int(round(e / a0))] = (sp["s"] * sp["c"], 0.0)
    return pos, np.array(lengths), ends, hang


def laid_frames(pos, hang, a0=A0, per_frame=0.5 * LC, modulate=None):
    """Frames laying the sheet down: (times, positions list); laid length = t (V = 1 m/s).

    ``modulate(j_particles_mask, t) -> y factor`` optionally scales the heights of laid
    particles (a vibrating fold).
    """
    n_total = len(pos)
    s = np.arange(n_total) * a0
    times, frames = [], []
    lam = 0.0
    while True:
        laid = s <= lam + 1e-12
        k = int(laid.sum())
        n_hang = int(hang / a0)
        p = pos[:k].copy()
        if modulate is not None:
            p[:, 1] *= modulate(np.arange(k), lam)
        tail = np.column_stack([np.full(n_hang, p[-1, 0]), p[-1, 1] + a0 * np.arange(1, n_hang + 1)])
        frames.append(np.vstack([p, tail]))
        times.append(lam)
        if k == n_total:
            break
        lam = min(lam + per_frame, s[-1])
    return np.array(times), frames


def spec_chain(n, c, W, R, g=None, d=0.0, first_side=1):
    """n folds alternating from ``first_side``, all with the same shape (lengths in l_c)."""
    if g is None:
        g = W - R + c  # flat all the way to the far end: line contact
    return [dict(s=first_side * (-1) ** j, c=c * LC, W=W * LC, R=R * LC, g=g * LC, d=d * LC)
            for j in range(n)]


def _check_geometry(f, length, W, h, R, contact=None, contact_tol=None):
    """l_f to one spacing; w_f, h_f to the sampling error a0^2 / (8 R) of a circle's extreme."""
    tol = A0**2 / (8 * R) + 1e-12
    assert abs(f["fold_length"] - length) <= A0 + 1e-12
    assert abs(f["fold_width"] - W) <= tol, (f["fold_width"], W)
    assert abs(f["fold_height"] - h) <= tol, (f["fold_height"], h)
    if contact is not None:
        assert abs(f["contact_length"] - contact) <= contact_tol, (f["contact_length"], contact)


# ----------------------------------------------------------------------------- geometry

@pytest.mark.parametrize("offset_lc", [0.0, 0.4])
def test_line_contact_folds_known_geometry(offset_lc):
    """Six line-contact folds; with an offset the pattern's centre is off the feed line."""
    W, R, c = 3.4, 0.45, 1.5
    specs = spec_chain(6, c=c, W=W, R=R)
    pos, lengths, ends, hang = synthetic_sheet(specs)
    pos[:, 0] += offset_lc * LC
    times, frames = laid_frames(pos, hang)
    folds = fa.detect_folds(times, frames, A0, LC)
    assert len(folds) == 6
    y_c = fa.CONTACT_HEIGHT_LC * LC
    for j, f in enumerate(folds):
        assert f["index"] == j
        assert f["side"] == (1 if j % 2 == 0 else -1)
        assert f["side_name"] == ("right" if j % 2 == 0 else "left")
        g = (W - R + c) * LC
        _check_geometry(f, lengths[j], W * LC, 2 * R * LC, R * LC, contact=g,
                        contact_tol=2 * A0 + math.sqrt(2 * R * LC * y_c))
        assert f["morphology"] == "line"
        assert f["fold_length_lc"] == pytest.approx(f["fold_length"] / LC)
        # other widths: from the closing footprint and from the feed line
        assert f["loop_width"] == pytest.approx((W - c) * LC, abs=A0**2 / (8 * R * LC))
        assert f["width_from_feed"] == pytest.approx((W + f["side"] * offset_lc) * LC,
                                                     abs=A0**2 / (8 * R * LC))
        assert f["footprints"] == pytest.approx([(-f["side"] * c + offset_lc) * LC,
                                                 (f["side"] * c + offset_lc) * LC], abs=1e-9)
        assert f["x_centre"] == pytest.approx(offset_lc * LC, abs=1e-9)
        # the fold closed when its end touched down: the frame that laid it
        assert f["touchdown_time"] == pytest.approx(ends[j], abs=0.5 * LC + A0)
    assert [f["complete"] for f in folds] == [True] * 5 + [False]
    # touchdown particles are the fold ends, to one particle
    t_td, i_td = fa.detect_touchdowns(times, frames, A0, LC)
    assert np.all(np.abs(i_td * A0 - ends) <= 0.5 * A0 + 1e-12)


def test_point_contact_folds_known_geometry():
    W, R, c, d = 1.0, 0.3, 0.1, 0.3
    specs = spec_chain(5, c=c, W=W, R=R, g=0.0, d=d, first_side=-1)
    pos, lengths, ends, hang = synthetic_sheet(specs)
    times, frames = laid_frames(pos, hang)
    folds = fa.detect_folds(times, frames, A0, LC)
    assert len(folds) == 5
    for j, f in enumerate(folds):
        assert f["side"] == (-1 if j % 2 == 0 else 1)
        _check_geometry(f, lengths[j], W * LC, (d + 2 * R) * LC, R * LC)
        assert f["contact_length"] <= 2 * A0
        assert f["morphology"] == "point"


@pytest.mark.parametrize("g_lc, expected", [(0.2, "point"), (0.35, "point"),
                                            (0.7, "line"), (1.2, "line")])
def test_morphology_either_side_of_threshold(g_lc, expected):
    """Sheet on the ground g below / above LINE_CONTACT_LC (0.5 l_c) by 0.15 l_c or more."""
    W, R, c, d = 2.0, 0.4, 0.3, 0.4
    specs = spec_chain(3, c=c, W=W, R=R, g=g_lc, d=d)
    pos, lengths, ends, hang = synthetic_sheet(specs)
    times, frames = laid_frames(pos, hang)
    folds = fa.detect_folds(times, frames, A0, LC)
    assert len(folds) == 3
    y_c = fa.CONTACT_HEIGHT_LC * LC
    rise = math.hypot((W - R + c - g_lc) * LC, d * LC)
    for f, length in zip(folds, lengths):
        _check_geometry(f, length, W * LC, (d + 2 * R) * LC, R * LC, contact=g_lc * LC,
                        contact_tol=2 * A0 + y_c * rise / (d * LC))
        assert f["morphology"] == expected
    # the threshold is a parameter: the same folds flip with it
    flipped = fa.detect_folds(times, frames, A0, LC,
                              line_contact=(g_lc + (0.3 if expected == "line" else -0.15)) * LC)
    assert all(f["morphology"] != expected for f in flipped)


def test_analyse_shape_matches_sequence_on_final_shape():
    specs = spec_chain(4, c=1.0, W=3.0, R=0.4)
    pos, lengths, ends, hang = synthetic_sheet(specs)
    times, frames = laid_frames(pos, hang)
    seq = fa.detect_folds(times, frames, A0, LC)
    shape = fa.analyse_shape(pos, A0, LC)
    assert len(shape) == 4
    for a, b in zip(seq, shape):
        for key in ("first_particle", "last_particle", "side", "morphology"):
            assert a[key] == b[key]
        for key in ("fold_length", "fold_width", "fold_height", "contact_length"):
            assert a[key] == pytest.approx(b[key], abs=1e-12)


def test_kernel_log_and_frame_detection_agree():
    specs = spec_chain(4, c=1.0, W=3.0, R=0.4)
    pos, lengths, ends, hang = synthetic_sheet(specs)
    times, frames = laid_frames(pos, hang)
    t_td, i_td = fa.detect_touchdowns(times, frames, A0, LC)
    a = fa.detect_folds(times, frames, A0, LC)
    b = fa.detect_folds(times, lambda k: frames[k], A0, LC, touchdown_times=t_td,
                        touchdown_index=i_td)
    assert [f["last_particle"] for f in a] == [f["last_particle"] for f in b] == i_td.tolist()
    # a touchdown logged slightly earlier than the frame that shows it is used on that frame
    c = fa.detect_folds(times, frames, A0, LC, touchdown_times=t_td - 0.1 * LC,
                        touchdown_index=i_td)
    assert [f["closing_frame"] for f in c] == [f["closing_frame"] for f in a]


def test_short_spurious_fold_is_dropped():
    specs = spec_chain(3, c=1.0, W=3.0, R=0.4)
    pos, lengths, ends, hang = synthetic_sheet(specs)
    times, frames = laid_frames(pos, hang)
    t_td, i_td = fa.detect_touchdowns(times, frames, A0, LC)
    # a bounce 0.3 l_c after the first touchdown logged as a touchdown of its own
    j = int(round(0.3 * LC / A0))
    t2 = np.insert(t_td, 1, t_td[0] + 0.3 * LC)
    i2 = np.insert(i_td, 1, i_td[0] + j)
    folds = fa.detect_folds(times, frames, A0, LC, touchdown_times=t2, touchdown_index=i2)
    assert [f["last_particle"] for f in folds] == i_td.tolist()
    kept = fa.detect_folds(times, frames, A0, LC, touchdown_times=t2, touchdown_index=i2,
                           min_fold=0.2 * LC)
    assert len(kept) == len(i_td) + 1


def test_window_mean_of_a_vibrating_fold():
    """Laid folds breathing as h(t) = h0 (1 + a cos(2 pi (t - t_close) / T_window))."""
    W, R, c = 3.0, 0.4, 1.0
    specs = spec_chain(4, c=c, W=W, R=R)
    pos, lengths, ends, hang = synthetic_sheet(specs)
    period = lengths[1]  # identical folds: the window of fold j lasts one fold length
    a = 0.3
    bounds = np.concatenate([[0], np.round(ends / A0)]).astype(int)

    def modulate(idx, t):
        fac = np.ones(len(idx))
        for j in range(len(ends)):
            closed = ends[j]
            if t >= closed:
                sel = (idx >= bounds[j]) & (idx <= bounds[j + 1])
                fac[sel] = 1 + a * math.cos(2 * math.pi * (t - closed) / period)
        return fac

    times, frames = laid_frames(pos, hang, per_frame=0.05 * LC, modulate=modulate)
    win = fa.detect_folds(times, frames, A0, LC)
    close = fa.detect_folds(times, frames, A0, LC, measure="close")
    h0 = 2 * R * LC
    for fw, fc in zip(win[:-1], close[:-1]):
        assert fc["fold_height"] == pytest.approx(h0 * (1 + a), rel=0.01)
        assert fw["fold_height"] == pytest.approx(h0, rel=0.02)
        assert fw["fold_height_max_lc"] == pytest.approx(h0 * (1 + a) / LC, rel=0.01)
        assert fw["fold_height_min_lc"] == pytest.approx(h0 * (1 - a) / LC, rel=0.01)
        assert fw["fold_height_close_lc"] == pytest.approx(fc["fold_height_lc"])
        # the width does not breathe
        assert fw["fold_width"] == pytest.approx(W * LC, abs=A0**2 / (8 * R * LC))


def test_fold_geometry_direct():
    # an L: 1 l_c flat on the ground then straight up 0.8 l_c, on the left of the feed
    flat = np.column_stack([-np.arange(11) * A0, np.zeros(11)])
    up = np.column_stack([np.full(8, -1.0 * LC), np.arange(1, 9) * A0])
    pos = np.vstack([flat, up])
    g = fa.fold_geometry(pos, 0, len(pos) - 1, A0, LC, footprints=(0.0, 0.0))
    assert g["side"] == -1
    assert g["fold_width"] == pytest.approx(1.0 * LC)
    assert g["fold_height"] == pytest.approx(0.8 * LC)
    assert g["contact_length"] == pytest.approx(1.0 * LC)
    assert g["morphology"] == "line"
    g = fa.fold_geometry(pos, 5, len(pos) - 1, A0, LC, footprints=(0.0, 0.0))
    assert g["contact_length"] == pytest.approx(0.5 * LC)
    assert g["morphology"] == "point"  # 0.5 l_c is not above the 0.5 l_c threshold
    with pytest.raises(ValueError):
        fa.fold_geometry(pos, 3, len(pos), A0, LC)


# ----------------------------------------------------------------------------- steady state

def _folds(values, complete=None):
    out = []
    for j, (l, w, h) in enumerate(values):
        out.append({"index": j, "fold_length": l * LC, "fold_length_lc": l, "fold_width": w * LC,
                    "fold_height": h * LC, "contact_length": 2 * LC, "morphology": "line",
                    "side": 1 if j % 2 == 0 else -1,
                    "complete": True if complete is None else complete[j]})
    return out


def test_steady_reached_after_transient():
    vals = [(5.4, 2.4, 1.0), (5.7, 2.6, 0.95), (8.9, 4.2, 0.90), (8.0, 3.7, 0.92),
            (8.1, 3.6, 0.93), (7.9, 3.65, 0.91), (8.05, 3.7, 0.92)]
    folds = _folds(vals)
    st = fa.steady_state(folds)
    assert st["reached"] is True
    assert st["steady_from_fold"] == 3
    assert st["n_folds"] == 4
    assert st["fold_length_lc"] == pytest.approx(np.mean([8.0, 8.1, 7.9, 8.05]))
    assert st["fold_width_std_lc"] == pytest.approx(np.std([3.7, 3.6, 3.65, 3.7], ddof=1))
    assert st["fold_height"] == pytest.approx(np.mean([0.92, 0.93, 0.91, 0.92]) * LC)
    assert st["morphology"] == "line" and st["alternating"] is True
    assert fa.steady_state_reached(folds)
    assert not fa.steady_state_reached(folds[:5])  # 8.9, 8.0, 8.1 differ by > 5 %


def test_steady_not_reached():
    # alternating +-6 % in l_f never settles within 5 %
    vals = [(5.0, 2.0, 0.8)] + [(8.0 * (1.06 if j % 2 else 0.94), 3.6, 0.9) for j in range(8)]
    st = fa.steady_state(_folds(vals))
    assert st["reached"] is False and st["steady_from_fold"] is None
    assert st["n_folds"] == 8  # all but the start-up fold
    assert st["fold_length_lc"] == pytest.approx(8.0, rel=0.01)
    assert not fa.steady_state_reached(_folds(vals))
    # the same within a 10 % tolerance is steady
    assert fa.steady_state(_folds(vals), tol=0.1)["reached"] is True


def test_steady_start_up_fold_never_counts():
    vals = [(8.0, 3.6, 0.9)] * 3
    assert fa.steady_state(_folds(vals))["reached"] is False  # only 2 after fold 0
    assert fa.steady_state(_folds(vals + [(8.0, 3.6, 0.9)]))["steady_from_fold"] == 1


def test_steady_ignores_incomplete_and_handles_empty():
    vals = [(5.0, 2.0, 0.8)] + [(8.0, 3.6, 0.9)] * 3
    assert fa.steady_state(_folds(vals))["reached"] is True
    folds = _folds(vals, complete=[True, True, True, False])
    assert fa.steady_state(folds)["reached"] is False
    assert not fa.steady_state_reached(folds)
    for few in ([], _folds(vals[:1])):
        st = fa.steady_state(few, l_c=LC)
        assert st["reached"] is False and st["n_folds"] == 0
        assert st["fold_length_lc"] is None and st["morphology"] is None
    st = fa.steady_state(_folds(vals[:2]))
    assert st["n_folds"] == 1 and st["fold_length_lc"] == pytest.approx(8.0)
    assert st["fold_length_std_lc"] == 0.0


# ----------------------------------------------------------------------------- run hook

def _summary(i_td, t_td):
    return {"status": "completed",
            "parameters": {"numerics": {"spacing": A0}},
            "derived": {"gravitobending_length": LC},
            "folds": {"touchdowns": len(i_td), "touchdown_times": list(map(float, t_td)),
                      "touchdown_particles": list(map(int, i_td))}}


def _steady_sheet():
    specs = spec_chain(6, c=1.5, W=3.4, R=0.45)
    specs[0] = dict(specs[0], W=2.5 * LC, R=0.4 * LC)  # a different start-up fold
    pos, lengths, ends, hang = synthetic_sheet(specs)
    times, frames = laid_frames(pos, hang)
    return times, frames, lengths


REQUIRED_STEADY = ("fold_length_lc", "fold_width_lc", "fold_height_lc", "fold_length_std_lc",
                   "fold_width_std_lc", "fold_height_std_lc", "fold_length", "fold_width",
                   "fold_height", "morphology", "n_folds", "steady_from_fold", "reached")


def _check_hook_output(out, summary, lengths):
    assert set(out) >= {"folds", "steady"}
    for key in ("touchdowns", "touchdown_times", "touchdown_particles"):
        assert out["folds"][key] == summary["folds"][key]
    lst = out["folds"]["list"]
    assert len(lst) == 6
    for key in ("index", "side", "touchdown_time", "first_particle", "last_particle",
                "fold_length", "fold_length_lc", "fold_width", "fold_width_lc", "fold_height",
                "fold_height_lc", "contact_length", "morphology", "measured_from"):
        assert all(key in f for f in lst), key
    st = out["steady"]
    for key in REQUIRED_STEADY:
        assert key in st, key
    assert st["reached"] is True and st["steady_from_fold"] == 1
    assert st["n_folds"] == 4  # folds 1-4; fold 5's window is still open
    assert st["fold_width_lc"] == pytest.approx(3.4, abs=0.01)
    assert st["fold_height_lc"] == pytest.approx(0.9, abs=0.01)
    assert st["fold_length_lc"] == pytest.approx(lengths[1] / LC, abs=A0 / LC)
    assert st["fold_length"] == pytest.approx(st["fold_length_lc"] * LC)
    assert st["morphology"] == "line"
    json.dumps(out)  # plain JSON types


def test_summarise_run_on_a_run_folder(tmp_path):
    times, frames, lengths = _steady_sheet()
    t_td, i_td = fa.detect_touchdowns(times, frames, A0, LC)
    w = io.TrajectoryWriter(tmp_path / io.TRAJECTORY, 16, attrs={
        "spacing": A0, "gravitobending_length": LC, "config": "{}"})
    for t, p in zip(times, frames):
        w.append(t, p, np.zeros_like(p), {"kinetic": 0.0})
    w.set_touchdowns(t_td, i_td)
    w.close()
    summary = _summary(i_td, t_td)
    out = fa.summarise_run(tmp_path, None, summary)
    _check_hook_output(out, summary, lengths)


def _steady_memory_frames():
    """The synthetic steady sheet's frames in memory, with the kernel's touchdown log."""
    times, frames, lengths = _steady_sheet()
    t_td, i_td = fa.detect_touchdowns(times, frames, A0, LC)
    mem = io.MemoryFrames()
    for t, p in zip(times, frames):
        mem.append(t, p, np.zeros_like(p), {})
    mem.set_touchdowns(t_td, i_td)
    return mem, lengths, t_td, i_td


def test_summarise_run_in_memory():
    mem, lengths, t_td, i_td = _steady_memory_frames()
    summary = _summary(i_td, t_td)
    _check_hook_output(fa.summarise_run(None, mem, summary), summary, lengths)
    # without the kernel's log on the frames, the summary's touchdowns are used
    del mem.touchdown_time, mem.touchdown_index
    _check_hook_output(fa.summarise_run(None, mem, summary), summary, lengths)


def test_summarise_run_judges_steady_with_the_runs_own_steady_folds():
    """summary.json's steady state uses ``run.steady_folds``, the criterion an ``until =
    "steady"`` run stops on (it used the default 3 whatever the run said).

    The synthetic sheet has 4 complete folds that agree after a different start-up fold:
    4 successive agreeing folds are there, 5 are not."""
    mem, lengths, t_td, i_td = _steady_memory_frames()
    steady = {}
    for k in (3, 4, 5):
        summary = _summary(i_td, t_td)
        summary["parameters"]["run"] = {"steady_folds": k}
        steady[k] = fa.summarise_run(None, mem, summary)["steady"]
    assert steady[3]["reached"] and steady[4]["reached"]
    assert steady[3]["steady_from_fold"] == steady[4]["steady_from_fold"] == 1
    assert steady[4]["fold_length_lc"] == pytest.approx(lengths[1] / LC, abs=A0 / LC)
    assert steady[5]["reached"] is False


def test_summarise_run_without_folds_does_not_fail():
    mem = io.MemoryFrames()
    hanging = np.column_stack([np.zeros(20), 0.05 * LC + np.arange(20) * A0])
    for k in range(5):
        mem.append(0.01 * k, hanging, np.zeros_like(hanging), {})
    summary = _summary([], [])
    out = fa.summarise_run(None, mem, summary)
    assert out["folds"]["list"] == [] and out["folds"]["touchdowns"] == 0
    st = out["steady"]
    assert st["reached"] is False and st["n_folds"] == 0 and st["fold_length_lc"] is None
    json.dumps(out)
    # a broken input is reported, not raised: the run's summary must still be written
    out = fa.summarise_run(None, None, {"folds": {"touchdowns": 0}})
    assert "error" in out["folds"] and out["steady"]["reached"] is False
    assert out["warnings"]


# ----------------------------------------------------------------------------- real runs

def test_hook_in_a_tiny_real_run(tmp_path):
    """The hook through simulate() on a real (coarse, soft-contact: ~3 s) run of 16 l_c.

    summary.json keeps the kernel's keys and gains ours; the first fold lands on the side
    of the initial perturbation (+1), the next one on the other side, both line contact.
    """
    from sheetfold import config
    from sheetfold.simulation import simulate

    problem = config.load(DYNAMIC, [
        "numerics.spacing_lc=0.125", "numerics.contact_stiffness_factor=10",
        "run.frames=150", "run.fed_length_lc=16",
        # clamped: its first two folds are clean; pinned adds a 1 l_c start-up bounce fold
        "numerics.feed_boundary=\"clamped\""])
    simulate(problem, tmp_path, analyse=fa.summarise_run)
    s = json.loads((tmp_path / io.SUMMARY).read_text())
    assert {"touchdowns", "touchdown_times", "touchdown_particles", "list"} <= set(s["folds"])
    assert "error" not in s["folds"]
    folds = s["folds"]["list"]
    assert len(folds) == s["folds"]["touchdowns"] >= 2
    assert [f["last_particle"] for f in folds] == s["folds"]["touchdown_particles"][:len(folds)]
    assert folds[0]["complete"] and folds[0]["side"] == 1 and folds[1]["side"] == -1
    for f in folds:
        assert 3.0 < f["fold_length_lc"] < 11.0 and f["morphology"] == "line"
        assert 1.5 < f["fold_width_lc"] < 5.0 and 0.5 < f["fold_height_lc"] < 1.5
    for key in REQUIRED_STEADY:
        assert key in s["steady"], key
    assert s["steady"]["reached"] is False  # two folds are not a steady state


@pytest.mark.slow
def test_dynamic_run_folds(tmp_path):
    """The paper's dynamic case, coarse (about a minute): line-contact folds alternating."""
    from sheetfold import config
    from sheetfold.simulation import simulate

    problem = config.load(DYNAMIC, [
        "run.fed_length_lc=30", "numerics.spacing_lc=0.13", "run.frames=300"])
    result = simulate(problem, tmp_path, analyse=fa.summarise_run)
    folds = result.summary["folds"]["list"]
    assert len(folds) >= 3
    later = [f for f in folds if f["index"] >= 1]
    assert all(a["side"] == -b["side"] for a, b in zip(later, later[1:]))
    for f in later:
        assert f["morphology"] == "line"
        assert 4.0 < f["fold_length_lc"] < 11.0
        assert 2.0 < f["fold_width_lc"] < 5.0
        assert 0.6 < f["fold_height_lc"] < 1.3
