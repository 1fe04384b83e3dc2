"""What a sweep did (:class:`SweepReport`) and its progress bar."""

from __future__ import annotations

import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import cases


@dataclass
class SweepReport:
    """What a sweep did: one row per case, the bisection table, counts and failures."""

    name: str
    out: Path
    rows: list[dict[str, Any]]
    bisect: list[dict[str, Any]] | None
    skipped: int
    ran: int
    interrupted: bool
    where: str
    wall_seconds: float
    written: list[Path] = field(default_factory=list)

    @property
    def counts(self) -> Counter:
        return Counter(r["status"] for r in self.rows)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] in cases.FAILED]

    @property
    def ok(self) -> bool:
        return not self.interrupted and not self.failed and all(
            r["status"] == "completed" for r in self.rows)

    def text(self, coords: list[str] | None = None) -> str:
        c = self.counts
        parts = [f"{c.get('completed', 0)} completed"]
        if self.skipped:
            parts[0] += f" ({self.skipped} already done, skipped)"
        if self.failed:
            parts.append(f"{len(self.failed)} failed")
        pending = len(self.rows) - sum(c.get(s, 0) for s in cases.FINAL)
        if pending:
            parts.append(f"{pending} not finished")
        lines = [f"sweep {self.name}: {len(self.rows)} cases on {self.where} in "
                 f"{self.wall_seconds:.1f} s: " + ", ".join(parts)]
        if self.interrupted:
            lines.append("interrupted: rerun the same command to resume "
                         "(finished cases are kept, running ones continue from their checkpoint)")
        if self.failed:
            by = Counter(r["status"] for r in self.failed)
            lines.append("failed: " + ", ".join(f"{n} {s}" for s, n in sorted(by.items())))
            for r in self.failed:
                where = ", ".join(f"{k}={_fmt(r.get(k))}" for k in (coords or []) if k in r)
                lines.append(f"  {r['id']} [{where}] {r['status']}: {r.get('error') or ''}")
            lines.append(f"  details: {self.out}/cases/<id>/case.json")
        if self.bisect:
            bad = [b for b in self.bisect if b["bisect_status"] not in ("converged", "max_rounds")]
            lines.append(f"bisection: {len(self.bisect) - len(bad)} of {len(self.bisect)} "
                         "brackets found")
            for b in bad:
                lines.append(f"  {b['bisect_status']}: {b['bisect_message']}")
        if self.written:
            lines.append("results: " + ", ".join(str(p) for p in self.written))
        return "\n".join(lines)


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


class SweepProgress:
    """A tqdm bar of the cases run (none unless enabled), with done/running/failed/skipped."""

    def __init__(self, name: str, total: int, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=name, unit="case", dynamic_ncols=True,
                            mininterval=0.5, file=sys.stderr)

    def update(self, n: int, total: int, done: int, running: int, failed: int,
               skipped: int) -> None:
        if self.bar is None:
            return
        if total != self.bar.total:
            self.bar.total = total
        self.bar.set_postfix_str(f"done={done} running={running} failed={failed} "
                                 f"skipped={skipped}", refresh=False)
        self.bar.update(n - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
