"""The fold analysis learns the pile (issue #11): touchdowns on the sheet already laid, fold
heights from the surface a fold lands on, the pile's height (docs/fold_analysis.md, "The
pile").

Checked against hand-built geometry: flat layers D apart (a pile of known height) with an
analytic fold of test_folds.py lying on it, laid frame by frame; and on a real stacked run
against the distance of each pile touchdown's particle to the laid sheet.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sheetfold.analysis import folds as fa
from sheetfold.analysis import pile as pl
from sheetfold.analysis.tracker import FoldTracker
from test_folds import A0, DYNAMIC, LC, spec_chain, synthetic_sheet

D = 0.05 * LC  # a thick "sheet": the pile's 3 layers stand 0.15 l_c, 15 contact heights
LAYERS = 3
P = LAYERS * D  # where a midline resting on the pile sits
W, R, C = 3.4, 0.45, 1.5  # the fold (l_c): far end, radius of its turns, footprints


def _layers(n: int, half: float) -> np.ndarray:
    """n flat layers over |x| <= half, D apart, joined at alternate ends, laid bottom first
    and ending at the left (x = -half) on the top one."""
    xs = np.arange(-half, half + 0.5 * A0, A0)
    rows = []
    for k in range(n):
        x = xs if (n - k) % 2 == 0 else xs[::-1]
        rows.append(np.column_stack([x, np.full(len(x), k * D)]))
    return np.vstack(rows)


def _laid(pos: np.ndarray, start: int, per: int = 5) -> tuple[np.ndarray, list[np.ndarray]]:
    """Frames laying ``pos`` from particle ``start`` on, ``per`` particles a frame (the first
    ``start`` lie there from the start, in four frames: the pile already laid), the rest
    hanging far off to the side (a synthetic tail must not pass through the laid loops,
    which the real sheet's self-contact would not let it do)."""
    tail = np.column_stack([np.full(30, 50 * LC), 10 * LC + A0 * np.arange(30)])
    ks = [start] * 4 + list(range(start + per, len(pos), per)) + [len(pos)]
    return np.arange(len(ks)) * 0.01, [np.vstack([pos[:k], tail]) for k in ks]


def _pile_and_fold():
    """Frames of: the pile, a stretch on it from x = -5 l_c to the start of fold A (left,
    over that stretch), then fold B (right, over the bare pile: the one checked).

    B's far end is W from the centre line, its top 2 R above the flat stretch it rises
    from, which lies on the pile: so h_f = 2 R above the surface P, its top at P + 2 R."""
    pile = _layers(LAYERS, 5 * LC)
    specs = spec_chain(2, c=C, W=W, R=R, first_side=-1)
    chain, lengths, ends, _ = synthetic_sheet(specs)
    chain[:, 1] += P
    xs = np.arange(-5 * LC, chain[0, 0] - 0.5 * A0, A0)  # fold A starts at x = +c
    stretch = np.column_stack([xs, np.full(len(xs), P)])
    pos = np.vstack([pile, stretch, chain])
    offset = len(pile) + len(stretch)
    times, frames = _laid(pos, offset)
    return times, frames, lengths, offset + np.round(ends / A0).astype(int)


def test_surface_and_profile_of_a_hand_built_pile():
    """The surface over N flat layers D apart is N D (0 beside them, on the ground); under
    a point inside the pile it is that of the layers below it only."""
    pile = _layers(LAYERS, 2 * LC)
    x = np.array([-1.0, 0.0, 1.3, 3.0]) * LC
    s = pl.surface_under(x, np.full(4, np.inf), pile, D)
    assert s == pytest.approx([P, P, P, 0.0], abs=1e-15)
    assert pl.surface_under(x[:1], np.array([1.5 * D]), pile, D) == pytest.approx([2 * D])
    prof = pl.pile_profile(pile, A0, D)
    assert prof["max_height"] == pytest.approx(P) and prof["mean_height"] == pytest.approx(P)


def test_layer_spacings_of_a_hand_built_pile():
    """N flat layers D apart (joined by vertical turns at alternate ends): every vertical
    line over them crosses N layers, N - 1 gaps of D each between layers in contact; the
    same layers 2 D apart are not in contact (gaps over 1.5 D)."""
    pile = _layers(LAYERS, 2 * LC)
    lines = len(np.arange(-2 * LC, 2 * LC, A0))
    got = pl.layer_spacings(pile, A0, D)
    assert got["max_layers"] == LAYERS and got["contact_gaps"] == (LAYERS - 1) * lines
    for k in ("q1_gap", "median_gap", "q3_gap"):
        assert got[k] == pytest.approx(D, rel=1e-9), k
    apart = pile * np.array([1.0, 2.0])
    got = pl.layer_spacings(apart, A0, D)
    assert got["max_layers"] == LAYERS and got["contact_gaps"] == 0 and got["median_gap"] is None


def test_fold_on_a_pile_is_measured_from_the_pile():
    """The fold closes by touching the pile (no ground contact at all): with the pile it is
    found and measured from the surface, h_f = 2 R, pile height P (+ D where its closing drop
    lands on fold A's start, one layer more), line contact on the pile."""
    times, frames, lengths, ends = _pile_and_fold()
    ground_t, ground_i = fa.detect_touchdowns(times, frames, A0, LC)
    assert len(ground_i) == 0  # nothing of it comes down to the ground after the start
    tracker = FoldTracker(A0, LC, pile=D)
    for t, pos in zip(times, frames):
        tracker.update(t, pos)
    folds = tracker.folds()
    pile = tracker.pile_summary()
    assert pile["touchdowns_pile"] == 2 and pile["touchdowns_ground"] == 0
    assert np.all(np.abs(np.array(pile["touchdown_particles"]) - ends) <= 1)
    b = folds[1]  # fold B: from fold A's end to its own
    assert b["closed_on"] == "pile" and b["side"] == 1
    tol = A0**2 / (8 * R * LC) + 1e-12
    assert abs(b["fold_length"] - lengths[1]) <= A0 + 1e-12
    assert b["fold_width"] == pytest.approx(W * LC, abs=tol)
    assert b["fold_height"] == pytest.approx(2 * R * LC, abs=tol)
    assert b["fold_top"] == pytest.approx(P + 2 * R * LC, abs=tol)
    assert b["pile_height"] == pytest.approx(P + D, abs=1e-12)
    g = (W - R + C) * LC  # its flat stretch lies on the pile
    assert b["contact_length"] == pytest.approx(g, abs=2 * A0 + np.sqrt(2 * R * LC * 0.01 * LC))
    assert b["morphology"] == "line"
    assert pile["final_max_height"] >= P + 2 * R * LC - tol  # the loops stand on the pile


def test_without_the_pile_the_same_frames_measure_from_the_ground():
    """The same fold, analysed as the paper's case (no pile): no touchdown, since nothing
    comes below 0.01 l_c; the kernel-free rule of test_folds is unchanged."""
    times, frames, _, _ = _pile_and_fold()
    tracker = FoldTracker(A0, LC)
    for t, pos in zip(times, frames):
        tracker.update(t, pos)
    assert tracker.folds() == [] and tracker.pile_summary() is None


@pytest.fixture(scope="module")
def stacked_run(tmp_path_factory):
    """A coarse real run of the dynamic case with self-contact, 45 l_c fed (~1.5 min): its
    third fold lands on the pile (at 30 l_c, since the fast stage's friction fallback of
    c374976, its touchdowns were all on the ground)."""
    from sheetfold import config
    from sheetfold.simulation import simulate

    out = tmp_path_factory.mktemp("stacked")
    problem = config.load(DYNAMIC, [
        "numerics.method=\"fast\"", "numerics.spacing_lc=0.125", "run.frames=450",
        "run.fed_length_lc=45", "sheet.self_contact=true"])
    simulate(problem, out, analyse=fa.summarise_run)
    return out, json.loads((out / "summary.json").read_text()), problem


def test_a_stacked_run_logs_its_touchdowns_on_the_pile(stacked_run):
    """More touchdowns than the ground contacts alone (the kernel's log); each pile
    touchdown's particle is within D + the contact height of the sheet laid before it,
    on the frame it was found, and above the ground."""
    from sheetfold.io import Trajectory

    out, s, problem = stacked_run
    p = s["folds"]["pile"]
    d = problem.sheet.thickness
    assert p["contact_distance"] == pytest.approx(d)
    assert p["touchdowns_pile"] >= 1
    assert len(p["touchdown_particles"]) > s["folds"]["touchdowns"]
    traj = Trajectory(out)
    times = np.asarray(traj.time)
    lc = problem.derived.gravitobending_length
    gap = max(2, int(0.25 * lc / problem.numerics.spacing))
    for t, i, on in zip(p["touchdown_times"], p["touchdown_particles"], p["touchdown_on"]):
        pos = traj.positions(int(np.argmin(np.abs(times - t))))
        if on == "ground":
            assert pos[i, 1] < 0.01 * lc
            continue
        laid = pos[: i - gap]
        dist = pl.segment_distances(pos[i:i + 1], laid).min()
        assert dist < d + 0.01 * lc and pos[i, 1] > 0.01 * lc
    folds = s["folds"]["list"]
    assert [f["last_particle"] for f in folds] == p["touchdown_particles"][:len(folds)]
    for f in folds:
        assert f["fold_top"] >= f["fold_height"] and f["pile_height"] >= 0.0


def _hook(frames, times, sheet):
    """The summary.json hook on in-memory frames with the given ``[sheet]`` parameters and
    an empty kernel log (the kernel logs ground contacts only)."""
    from sheetfold import io

    mem = io.MemoryFrames()
    for t, p in zip(times, frames):
        mem.append(t, p, np.zeros_like(p), {})
    summary = {"parameters": {"numerics": {"spacing": A0}, "sheet": sheet},
               "derived": {"gravitobending_length": LC},
               "folds": {"touchdowns": 0, "touchdown_times": [], "touchdown_particles": []}}
    return fa.summarise_run(None, mem, summary)


def test_the_hook_reports_the_pile_only_with_self_contact():
    """summary.json: with self-contact, folds.pile and the folds on the pile (B measured from
    it); without, the paper's analysis, no pile keys at all (nothing lands, no fold)."""
    times, frames, _, ends = _pile_and_fold()
    on = _hook(frames, times, {"self_contact": True, "thickness": 1e-4,
                               "self_contact_thickness": D})
    p = on["folds"]["pile"]
    assert p["contact_distance"] == D and p["touchdown_on"] == ["pile", "pile"]
    assert on["folds"]["touchdowns"] == 0 and on["folds"]["n_folds"] == 2
    assert on["folds"]["list"][1]["fold_height_lc"] == pytest.approx(2 * R, abs=A0 / LC)
    assert "pile_height" in on["folds"]["definitions"]
    json.dumps(on)
    off = _hook(frames, times, {"self_contact": False, "thickness": 1e-4})
    assert "pile" not in off["folds"] and off["folds"]["list"] == []


def test_a_stacked_run_stays_within_the_speed_sleeping_assumes(stacked_run):
    """Sleeping with self-contact keeps the frozen sheet out of reach of D plus the way a
    particle moves between two placements of the boundary at a bound of its speed,
    max(10 V0, 2 sqrt(V0^2 + 2 g H)) (feeding.sleep_reach_of).  On every frame of the
    stacked run no particle moves at half of it (measured 1.9 V0 on the main job's frames,
    the bound being 10 V0 here): the bound holds with room for what happens between
    frames."""
    import math

    from sheetfold import feeding
    from sheetfold.io import Trajectory

    out, _, problem = stacked_run
    traj = Trajectory(out)
    fastest = max(float(np.hypot(*traj.velocities(k).T).max()) for k in range(len(traj)))
    interval = 1.0  # the reach is D + bound * interval
    bound = feeding.sleep_reach_of(problem, interval) - problem.sheet.thickness
    v0 = problem.feed.speed
    fall = math.sqrt(v0**2 + 2 * problem.sheet.gravity * problem.feed.height)
    assert bound == pytest.approx(max(10 * v0, 2 * fall))
    assert fastest < 0.5 * bound


def test_the_regime_is_judged_on_the_touchdowns_on_the_pile_too(stacked_run):
    """With self-contact a fold landing on the laid sheet is a touchdown for the regime as
    for the fold list: the sheet fed since the last touchdown is counted from the pile's
    last one, never earlier than the kernel's (ground) log alone would put it; without
    a pile the kernel's log is used as before."""
    from sheetfold.analysis import regime

    _, s, _ = stacked_run
    pile_times = s["folds"]["pile"]["touchdown_times"]
    assert regime.touchdown_times(s) == pile_times
    assert max(pile_times) > max(s["folds"]["touchdown_times"])  # a later one, on the pile
    ground_only = {**s, "folds": {k: v for k, v in s["folds"].items() if k != "pile"}}
    assert regime.touchdown_times(ground_only) == s["folds"]["touchdown_times"]
    assert s["regime"]["fed_since_touchdown_lc"] == pytest.approx(
        regime.fed_since_touchdown(s))
    assert regime.fed_since_touchdown(s) < regime.fed_since_touchdown(ground_only)
