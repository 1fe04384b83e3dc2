"""Which cases a sweep runs: every grid point (:class:`GridPlanner`) or, for a bisected key,
the rounds that narrow each grid point's bracket (:class:`BisectPlanner`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from . import spec as sp
from .cases import Task


class GridPlanner:
    """Every point of the grid (x zip groups) once."""

    def __init__(self, spec: sp.SweepSpec):
        self.spec = spec
        self.tasks = [Task.make(spec.run_dict(p.assign), p.coords, p.assign, index=i)
                      for i, p in enumerate(spec.points())]

    def initial(self) -> list[Task]:
        return list(self.tasks)

    def on_result(self, task: Task, row: dict[str, Any]) -> list[Task]:
        return []

    def remaining(self) -> int:
        return 0

    def table(self) -> list[dict[str, Any]] | None:
        return None


@dataclass
class _Group:
    coords: dict[str, Any]
    assign: dict[str, Any]
    lo: float
    hi: float
    pending: set = field(default_factory=set)
    values: dict = field(default_factory=dict)  # x -> bool
    round_points: list = field(default_factory=list)
    p_lo: bool | None = None
    rounds: int = 0
    n_cases: int = 0
    status: str = "running"
    message: str = ""


class BisectPlanner:
    """For each grid point, refine [lo, hi] of the bisected key until the predicate flips
    within tolerance.  ``points`` cases per round (1: bisection; more use more workers)."""

    def __init__(self, spec: sp.SweepSpec):
        assert spec.bisect is not None
        self.spec, self.b = spec, spec.bisect
        self.groups = [_Group(p.coords, p.assign, self.b.lo, self.b.hi) for p in spec.points()]
        self.counter = 0

    def _task(self, gi: int, x: float) -> Task:
        g = self.groups[gi]
        g.pending.add(x)
        g.n_cases += 1
        self.counter += 1
        coords = {**g.coords, self.b.dim: x}
        assign = {**g.assign, self.b.key: x}
        return Task.make(self.spec.run_dict(assign), coords, assign, tag=(gi, x),
                         index=self.counter)

    def initial(self) -> list[Task]:
        out = []
        for gi, g in enumerate(self.groups):
            g.round_points = [g.lo, g.hi]
            out += [self._task(gi, g.lo), self._task(gi, g.hi)]
        return out

    def on_result(self, task: Task, row: dict[str, Any]) -> list[Task]:
        gi, x = task.tag
        g = self.groups[gi]
        if x not in g.pending:
            return []
        g.pending.discard(x)
        if g.status != "running":
            return []
        if row.get("status") != "completed":
            g.status = "failed"
            g.message = (f"case {task.id} at {self.b.dim} = {x:g} {row.get('status')}: "
                         f"{row.get('error') or ''}").strip()
            return []
        try:
            g.values[x] = sp.evaluate(self.b.predicate, row)
        except sp.Undefined as e:
            g.status = "failed"
            g.message = (f"the predicate needs {e.args[0]}, which case {task.id} at "
                         f"{self.b.dim} = {x:g} does not have (is sheetfold.analysis.folds "
                         "available?)")
            return []
        if g.pending:
            return []
        return self._advance(gi)

    def _advance(self, gi: int) -> list[Task]:
        g = self.groups[gi]
        if g.p_lo is None:
            g.p_lo = g.values[g.lo]
            if g.values[g.hi] == g.p_lo:
                g.status = "no_transition"
                g.message = (f"the predicate is {g.p_lo} at both ends of "
                             f"[{g.lo:g}, {g.hi:g}]: widen the bracket")
                return []
        else:
            pts = g.round_points
            j = next(i for i in range(1, len(pts)) if g.values[pts[i]] != g.p_lo)
            g.lo, g.hi = pts[j - 1], pts[j]
            g.rounds += 1
        if self.b.converged(g.lo, g.hi):
            g.status = "converged"
            return []
        if g.rounds >= self.b.max_rounds:
            g.status = "max_rounds"
            g.message = f"stopped after {g.rounds} rounds"
            return []
        inner = [x for x in self.b.interior(g.lo, g.hi) if g.lo < x < g.hi]
        if not inner:
            g.status = "converged"
            return []
        g.round_points = [g.lo, *inner, g.hi]
        return [self._task(gi, x) for x in inner]

    def remaining(self) -> int:
        n = 0
        for g in self.groups:
            if g.status == "running":
                lo, hi, r = g.lo, g.hi, 0
                while not self.b.converged(lo, hi) and r < self.b.max_rounds - g.rounds:
                    pts = [lo, *self.b.interior(lo, hi), hi]
                    k = len(pts) // 2
                    lo, hi, r = pts[k - 1], pts[k], r + 1
                n += r * self.b.points
        return n

    def table(self) -> list[dict[str, Any]]:
        d = self.b.dim
        out = []
        for g in self.groups:
            ok = g.status in ("converged", "max_rounds")
            out.append({**g.coords,
                        f"{d}_critical": self.b.midpoint(g.lo, g.hi) if ok else math.nan,
                        f"{d}_lo": g.lo if g.p_lo is not None else math.nan,
                        f"{d}_hi": g.hi if g.p_lo is not None else math.nan,
                        "predicate_at_lo": math.nan if g.p_lo is None else float(g.p_lo),
                        "bisect_status": g.status, "bisect_message": g.message,
                        "rounds": g.rounds, "n_cases": g.n_cases})
        return out


def plan(spec: sp.SweepSpec):
    return BisectPlanner(spec) if spec.bisect is not None else GridPlanner(spec)
