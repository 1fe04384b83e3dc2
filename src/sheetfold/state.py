"""The particle system as the compiled kernels see it, and its versioned checkpoint form.

A :class:`State` is a named tuple of a few arrays (numba passes it as one argument):

* ``pos``, ``vel``  (capacity, 2)  positions and velocities; rows ``[:n]`` are live
* ``flags``         (capacity,)    per-particle bits: held x / held y / landed / fed
* ``work``          (WORK_ROWS, capacity)  scratch rows, one contiguous array per quantity
* ``acc``           (ACC_FIXED + ledger,)  time, fed length, the integrators' own ledger
  entries, then the force modules' ledger entries in model order (:mod:`sheetfold.model`)
* ``counts``        (COUNT_SIZE,)  integer counters: n, steps, touchdowns, ...
* ``events``        (E, 2)         touchdown log: time, particle index (global: counting the
  particles removed from the front, ``counts[C_REMOVED]``)
* ``history``       (H, capacity)  internal variables of the modules that keep history
  (rheologies), one row per variable; H = 0 for today's modules
* ``controller``    (K,)           an integrator's controller state (adaptive steps)

The integrators' constants (spacing, mass, dt, damping, feed, sleeping) come in one
:class:`Constants` named tuple; each force module brings its own (:mod:`sheetfold.forces`).
A held component keeps the velocity it has (fixed: 0; prescribed path: set it between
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
# the implicit methods' stage: the particle's sliding friction pointed along +x / -x in the
# last step (its next step's first guess, kept in the state so that results do not depend
# on where a kernel call starts, and resume bit-identically)
SLID_PLUS_X = np.uint8(16)
SLID_MINUS_X = np.uint8(32)


class Constants:
    """What the integrators themselves need (the forces' constants are their modules').

    ``Constants(a0=..., mass=..., ...)`` returns one numpy record with these named fields
    (all float64); the kernels read ``c.dt``, ``c.mass``, ... .  A record, not a tuple of
    registers: the kernels then load a constant where they use it, and the compiler's
    fast-math freedom (a division by a hoisted constant turned into a multiplication by its
    reciprocal) is used exactly as with the flat parameter array of earlier versions, so
    their results are bit for bit the same.
    """

    FIELDS = (
        ("a0", "rest spacing [m]"),
        ("mass", "particle mass [kg]"),
        ("dt", "time step [s]"),
        ("lam", "numerical damping per step (Eq. 8)"),
        ("feeding", "1: a feed inserts particles (0: a general chain)"),
        ("feed_x", "where a new particle is inserted [m]"),
        ("feed_y", ""),
        ("v0", "feed speed [m/s]"),
        ("ramp_time", "duration of the start-up speed ramp [s]"),
        ("insert_matched", "1: a new segment as long as the one below it"),
        ("feed_held", "particles held by the feed (1 pinned, 2 clamped)"),
        ("touch_gap", "particles beyond the highest landed one that make a new touchdown"),
        ("sleep_speed", "sleeping: at rest below this speed [m/s]; 0 = off"),
        ("sleep_margin", "sleeping: particles of the stuck run kept awake"),
        ("sleep_every", "sleeping: steps between placements of the boundary"),
        ("sleep_reach", "sleeping: no awake particle this near the frozen sheet (self-contact: "
                        "D + a0) [m]; 0 = no self-contact"),
        ("belt_speed", "the ground moves along +x at this speed, ramped with the feed [m/s]"),
        ("feed_sin", "feed direction (sin a, -cos a), a from the vertical towards +x"),
        ("feed_cos", ""),
        ("carriage_speed", "the feed point moves along +x at this speed, ramped [m/s]"),
        ("carriage_amplitude", "... and swings by this amplitude along x [m]"),
        ("carriage_omega", "... at this angular frequency [1/s]"),
    )
    DTYPE = np.dtype([(name, np.float64) for name, _ in FIELDS])
    #: fields a caller may leave out: no self-contact, a still ground, a still feed pointing
    #: down
    DEFAULTS = {"sleep_reach": 0.0, "belt_speed": 0.0, "feed_sin": 0.0, "feed_cos": 1.0,
                "carriage_speed": 0.0, "carriage_amplitude": 0.0, "carriage_omega": 0.0}

    def __new__(cls, **values: float) -> np.record:  # type: ignore[misc]
        values = {**cls.DEFAULTS, **values}
        missing = {name for name, _ in cls.FIELDS} - set(values)
        unknown = set(values) - {name for name, _ in cls.FIELDS}
        if missing or unknown:
            raise TypeError(f"Constants: missing {sorted(missing)}, unknown {sorted(unknown)}")
        record = np.zeros(1, dtype=cls.DTYPE).view(np.recarray)
        for name, value in values.items():
            record[name] = value
        return record[0]

    @classmethod
    def chain(cls, a0: float, mass: float, dt: float, lam: float,
              belt_speed: float = 0.0) -> np.record:
        """A general chain: no feed, no touchdown log, no sleeping; the ground moves at
        ``belt_speed`` along x from t = 0 (no ramp)."""
        return cls(a0=a0, mass=mass, dt=dt, lam=lam, feeding=0.0, feed_x=0.0, feed_y=0.0,
                   v0=0.0, ramp_time=0.0, insert_matched=0.0, feed_held=0.0, touch_gap=1e9,
                   sleep_speed=0.0, sleep_margin=0.0, sleep_every=0.0, belt_speed=belt_speed)


# -- acc: running floating-point state ---------------------------------------------------------
(A_TIME, A_FED, A_MAX_ANGLE, A_D_NUMERICAL, A_W_BOUNDARY, A_E_INSERTED,
 A_D_SLEEPING, A_E_REMOVED) = range(8)
ACC_FIXED = 8  # the force modules' ledger entries follow

#: The integrators' own ledger entries (name -> acc slot); the modules' come from the model.
INTEGRATOR_LEDGER = {
    "dissipated_numerical_damping": A_D_NUMERICAL,
    "dissipated_sleeping": A_D_SLEEPING,  # kinetic energy of the particles put to sleep
    "work_boundary": A_W_BOUNDARY,
    "energy_inserted": A_E_INSERTED,
    "energy_removed": A_E_REMOVED,  # stored energy of the sheet a belt carried off
}

# -- counts ----------------------------------------------------------------------------
C_N, C_STEPS, C_INSERTED, C_TOUCHDOWNS, C_TOP_LANDED, C_ASLEEP, C_REMOVED = range(7)
COUNT_SIZE = 7  # C_ASLEEP: particles 0 .. C_ASLEEP-1 are asleep (frozen)

WORK_ROWS = 8

# -- kernel status -----------------------------------------------------------------------
OK = 0
FULL = 1  # no room for the next particle: grow the arrays and call again

#: Version of :meth:`State.to_arrays`; :meth:`State.from_arrays` reads every earlier one.
FORMAT_VERSION = 3  # 3: the acc slot energy_removed
#: Format 1's acc layout (before the force modules had ledger entries of their own).
_V1_ACC = ("time", "fed", "dissipated_axial_damping", "dissipated_bending_damping",
           "dissipated_contact_damping", "dissipated_friction", "dissipated_numerical_damping",
           "work_boundary", "energy_inserted", "max_angle", "dissipated_sleeping")
_FIXED_NAMES = {"time": A_TIME, "fed": A_FED, "max_angle": A_MAX_ANGLE, **INTEGRATOR_LEDGER}


class State(NamedTuple):
    pos: np.ndarray
    vel: np.ndarray
    flags: np.ndarray
    work: np.ndarray
    acc: np.ndarray
    counts: np.ndarray
    events: np.ndarray
    history: np.ndarray
    controller: np.ndarray

    @property
    def n(self) -> int:
        return int(self.counts[C_N])

    @property
    def time(self) -> float:
        return float(self.acc[A_TIME])

    @classmethod
    def allocate(cls, positions: np.ndarray, velocities: np.ndarray, flags: np.ndarray,
                 capacity: int | None = None, max_events: int = 4096, ledger_size: int = 0,
                 history_rows: int = 0, controller_size: int = 0) -> "State":
        n = len(positions)
        capacity = max(capacity or n, n)
        pos = np.zeros((capacity, 2))
        vel = np.zeros((capacity, 2))
        fl = np.zeros(capacity, dtype=np.uint8)
        pos[:n], vel[:n], fl[:n] = positions, velocities, flags
        counts = np.zeros(COUNT_SIZE, dtype=np.int64)
        counts[C_N] = n
        counts[C_TOP_LANDED] = -1
        return cls(pos, vel, fl, np.zeros((WORK_ROWS, capacity)), np.zeros(ACC_FIXED + ledger_size),
                   counts, np.zeros((max_events, 2)), np.zeros((history_rows, capacity)),
                   np.zeros(controller_size))

    def _like(self, n: int, capacity: int) -> "State":
        return State.allocate(self.pos[:n], self.vel[:n], self.flags[:n], capacity,
                              len(self.events), len(self.acc) - ACC_FIXED, len(self.history),
                              len(self.controller))

    def grown(self, capacity: int) -> "State":
        """A copy with room for ``capacity`` particles."""
        n = self.n
        new = self._like(n, capacity)
        new.acc[:] = self.acc
        new.counts[:] = self.counts
        new.events[:] = self.events
        new.history[:, :n] = self.history[:, :n]
        new.controller[:] = self.controller
        return new

    def remove_front(self, count: int) -> None:
        """Take particles ``0 .. count-1`` out of the computation (in place).

        Particle indices shift down by ``count``; ``counts[C_REMOVED]`` keeps the total, so
        that the touchdown log's global indices still name the same particles.  The caller
        books what the removed sheet takes away (its energy) and keeps the new first particles
        as the end it needs (held, for a belt that carries the laid sheet away).
        """
        n = self.n
        if not 0 <= count < n - 1:
            raise ValueError(f"can remove 0 .. {n - 2} of {n} particles, not {count}")
        for rows in (self.pos, self.vel, self.flags):
            rows[:n - count] = rows[count:n].copy()
        self.history[:, :n - count] = self.history[:, count:n].copy()
        self.counts[C_N] = n - count
        self.counts[C_REMOVED] += count
        self.counts[C_ASLEEP] = max(0, int(self.counts[C_ASLEEP]) - count)
        self.counts[C_TOP_LANDED] = max(-1, int(self.counts[C_TOP_LANDED]) - count)

    def to_arrays(self, ledger_names: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
        """Everything needed to restart exactly (checkpoints), with the format version and
        the names of the modules' ledger entries (so that a later model can map them)."""
        n = self.n
        return {"format_version": np.array(FORMAT_VERSION),
                "pos": self.pos[:n].copy(), "vel": self.vel[:n].copy(),
                "flags": self.flags[:n].copy(), "acc": self.acc.copy(),
                "ledger_names": np.array(list(ledger_names), dtype=str),
                "counts": self.counts.copy(), "events": self.events.copy(),
                "history": self.history[:, :n].copy(), "controller": self.controller.copy(),
                "capacity": np.array(len(self.pos))}

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray], ledger_names: tuple[str, ...] = (),
                    history_rows: int = 0, controller_size: int = 0) -> "State":
        """The state of :meth:`to_arrays` (any format version) for a model with these ledger
        entries, history rows and controller size."""
        version = int(a["format_version"]) if "format_version" in a else 1
        if version > FORMAT_VERSION:
            raise ValueError(f"checkpoint format {version} is newer than this sheetfold's "
                             f"({FORMAT_VERSION}): upgrade sheetfold to resume it")
        s = cls.allocate(a["pos"], a["vel"], a["flags"], int(a["capacity"]), len(a["events"]),
                         len(ledger_names), history_rows, controller_size)
        slots = {**_FIXED_NAMES,
                 **{name: ACC_FIXED + j for j, name in enumerate(ledger_names)}}
        if "ledger_names" not in a:  # format 1: the old fixed acc layout, fewer slots
            saved = dict(zip(_V1_ACC, a["acc"]))
        else:
            # the fixed part is what precedes the named entries (7 slots before format 3)
            size = len(a["acc"]) - len(a["ledger_names"])
            names = [*sorted(_FIXED_NAMES, key=_FIXED_NAMES.get)[:size],
                     *map(str, a["ledger_names"])]
            fixed = np.array(a["acc"][:size])
            saved = dict(zip(names, [*fixed, *a["acc"][size:]]))
        for name, value in saved.items():
            if name in slots:
                s.acc[slots[name]] = value
            elif value != 0.0:
                raise ValueError(f"the checkpoint's ledger has {name!r}, which this model "
                                 "does not book: resume it with the configuration it was made with")
        counts = np.asarray(a["counts"])
        s.counts[:len(counts)] = counts
        s.events[:] = a["events"]
        if "history" in a:
            s.history[:, :s.n] = a["history"]
            s.controller[:] = a["controller"]
        return s
