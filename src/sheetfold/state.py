"""The particle system as the compiled kernels see it.

A :class:`State` is a named tuple of a few arrays (numba passes it as one argument):

* ``pos``, ``vel``  (capacity, 2)  positions and velocities; rows ``[:n]`` are live
* ``flags``         (capacity,)    per-particle bits: held x / held y / landed / fed
* ``work``          (WORK_ROWS, capacity)  scratch rows, one contiguous array per quantity
  (segment unit vector, 1/length, tension, element shears, resultant force; see the kernel)
* ``acc``           (ACC_SIZE,)    time, fed length and the running energy ledger
* ``counts``        (COUNT_SIZE,)  integer counters: n, steps, touchdowns, ...
* ``events``        (E, 2)         touchdown log: time, particle index

and the constants are packed in one float array ``p`` whose slots are named below.  A
held component keeps the velocity it has (fixed: 0; prescribed path: set it between
calls); the integrators never change it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# -- flags ------------------------------------------------------------------------------
HELD_X = np.uint8(1)
HELD_Y = np.uint8(2)
LANDED = np.uint8(4)
FED = np.uint8(8)  # held by the feed (moves with it, released when pushed below it)

# -- p: constant parameters ----------------------------------------------------------------
(P_A0, P_KA, P_CA, P_KB, P_CB, P_KC, P_CN, P_MU_F, P_MASS, P_G, P_DT, P_LAMBDA,
 P_FRICTION_MODEL, P_BENDING_PAPER, P_GROUND, P_FEED, P_FEED_X, P_FEED_Y, P_V0,
 P_RAMP_TIME, P_INSERT_MATCHED, P_FEED_HELD, P_TOUCH_GAP, P_GX, P_SLEEP_SPEED,
 P_SLEEP_MARGIN, P_SLEEP_EVERY) = range(27)
P_SIZE = 27  # P_G: downward gravity (-y), P_GX: gravity along +x (tilted ground, tests)
# P_SLEEP_*: sleeping (integrators/sleeping.py); P_SLEEP_SPEED = 0 turns it off

# -- acc: running floating-point state ---------------------------------------------------------
(A_TIME, A_FED, A_D_AXIAL, A_D_BENDING, A_D_CONTACT, A_D_FRICTION, A_D_NUMERICAL,
 A_W_BOUNDARY, A_E_INSERTED, A_MAX_ANGLE, A_D_SLEEPING) = range(11)
ACC_SIZE = 11

#: Ledger entries (name -> acc slot) written to the trajectory and the summary.
LEDGER = {
    "dissipated_axial_damping": A_D_AXIAL,
    "dissipated_bending_damping": A_D_BENDING,
    "dissipated_contact_damping": A_D_CONTACT,
    "dissipated_friction": A_D_FRICTION,
    "dissipated_numerical_damping": A_D_NUMERICAL,
    "dissipated_sleeping": A_D_SLEEPING,  # kinetic energy of the particles put to sleep
    "work_boundary": A_W_BOUNDARY,
    "energy_inserted": A_E_INSERTED,
}

# -- counts ----------------------------------------------------------------------------
C_N, C_STEPS, C_INSERTED, C_TOUCHDOWNS, C_TOP_LANDED, C_ASLEEP = range(6)
COUNT_SIZE = 6  # C_ASLEEP: particles 0 .. C_ASLEEP-1 are asleep (frozen)

WORK_ROWS = 8

# -- kernel status -----------------------------------------------------------------------
OK = 0
FULL = 1  # no room for the next particle: grow the arrays and call again


class State(NamedTuple):
    pos: np.ndarray
    vel: np.ndarray
    flags: np.ndarray
    work: np.ndarray
    acc: np.ndarray
    counts: np.ndarray
    events: np.ndarray

    @property
    def n(self) -> int:
        return int(self.counts[C_N])

    @property
    def time(self) -> float:
        return float(self.acc[A_TIME])

    @classmethod
    def allocate(cls, positions: np.ndarray, velocities: np.ndarray, flags: np.ndarray,
                 capacity: int | None = None, max_events: int = 4096) -> "State":
        n = len(positions)
        capacity = max(capacity or n, n)
        pos = np.zeros((capacity, 2))
        vel = np.zeros((capacity, 2))
        fl = np.zeros(capacity, dtype=np.uint8)
        pos[:n], vel[:n], fl[:n] = positions, velocities, flags
        counts = np.zeros(COUNT_SIZE, dtype=np.int64)
        counts[C_N] = n
        counts[C_TOP_LANDED] = -1
        return cls(pos, vel, fl, np.zeros((WORK_ROWS, capacity)), np.zeros(ACC_SIZE), counts,
                   np.zeros((max_events, 2)))

    def grown(self, capacity: int) -> "State":
        """A copy with room for ``capacity`` particles."""
        n = self.n
        new = State.allocate(self.pos[:n], self.vel[:n], self.flags[:n], capacity,
                             len(self.events))
        new.acc[:] = self.acc
        new.counts[:] = self.counts
        new.events[:] = self.events
        return new

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Everything needed to restart exactly (checkpoints)."""
        n = self.n
        return {"pos": self.pos[:n].copy(), "vel": self.vel[:n].copy(),
                "flags": self.flags[:n].copy(), "acc": self.acc.copy(),
                "counts": self.counts.copy(), "events": self.events.copy(),
                "capacity": np.array(len(self.pos))}

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> "State":
        s = cls.allocate(a["pos"], a["vel"], a["flags"], int(a["capacity"]), len(a["events"]))
        s.acc[:len(a["acc"])] = a["acc"]  # older checkpoints: no sleeping slots
        s.counts[:len(a["counts"])] = a["counts"]
        s.events[:] = a["events"]
        return s
