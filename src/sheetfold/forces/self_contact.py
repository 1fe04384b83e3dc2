"""Self-contact: layers of the sheet that touch push apart, with friction between them (a
pair module; issue #11, docs/ground.md "Self-contact").

The sheet's midline is a polyline of segments a0 ~ 40 h long, so spheres round the
particles would leave holes; the contact is segment-to-segment instead.  In 2-D it is
enough to test every particle p against every segment (j, j+1) that does not contain it
(two non-crossing segments are closest at an endpoint of one of them): where their
distance d is below the contact distance D (``self_contact_thickness``, default h: two
midlines of sheets of thickness h touch at d = h), a penalty spring-dashpot acts along the
normal n from the segment's closest point q = (1 - t) r_j + t r_j+1 to p:

    f_n = max(k (D - d) - c v_n, 0),      v_n = n . (v_p - v_q)

plus regularised Coulomb friction along the tangent, f_t = -clip(c_t v_t, +-mu f_n).  The
force F on p is -F on q, shared by the segment's ends as (1 - t) and t: momentum is
conserved exactly, and F lies on the line pq, so there is no torque.  The spring is the
gradient of sum 0.5 k (D - d)^2 (the stored energy ``self_contact``); the dashpot's and
friction's powers are ledger entries.  Of neighbouring segments that touch a particle only
the closest counts (:func:`_counted`): the penalty does not double over a vertex.

Stiffness and time step.  The force is an explicit kick in every method.  Semi-implicit
Euler on a mode of stiffness K and damping C is stable while K dt^2 + 2 C dt <= 4 m.  A
particle in a stack touches at most two segments (above and below) and is the end of
segments touched by about two particles; each contact adds k (1 + (1 - t) + t) = 2 k to its
row of the stiffness, so (Gershgorin) K <= 4 k, C <= 4 c.  The implicit methods accept
dt up to 1/4 of the explicit bending kicks' limit dt_b = 2 sqrt(m / K_b), K_b = 16 k_b /
a0^3 (``timestep.RULES``), where 4 m / dt^2 = 16 K_b: so k = 4 K_b = 64 k_b / a0^3 is the
stiffest penalty stable at every dt any method accepts, and it is ours (the reference
method's dt is far smaller; it also takes the term into its stability limit through
:func:`modes`).  Its penetration under the weight m g of one layer on another is
m g / (2 k) (both layers' particles push: tested), ~1e-3 h for the paper's sheet.  The
dashpot is c = 2 zeta sqrt(k m / 2) (m / 2: a particle against a segment end of the same
mass), zeta = ``self_contact_damping_ratio`` <= 1, stable at the default dt of the fast
methods (4 k dt^2 + 8 c dt = (1/4 + 2.8 zeta) m there).  Friction's regulariser is
c_t = sqrt(k m / 2): below |v_t| = mu f_n / c_t (~1e-3 mu m/s for the paper's sheet) the
layers creep instead of sticking.

Broad phase: a neighbour (Verlet) list (:mod:`.pair_list`) of the pairs within
D + skin, kept over a kernel call's steps and rebuilt (a spatial hash, O(N) for a sheet of
bounded local density) only when a particle may have moved by half the skin or a
particle was fed; its pairs are evaluated in the order of an all-pairs search
(:func:`all_pairs_forces`), so the forces are the same bit for bit whenever it was built.
The kernels reach it through :func:`list_kept` (inline: the reference's step keeps it
without a call while its displacement bound allows), :func:`update_list`,
:func:`list_empty` and :func:`listed_forces` (:func:`listed_split_forces` for the fast
methods, which book the dashpot's and friction's parts themselves); :func:`forces` and
:func:`energy` build one of their own for the pairs within D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from ..keys import key
from . import pair_list
from .pair_list import closest as _closest

ACTS_ON = "pair"
#: the kernels keep a neighbour list for it (update_list, listed_forces)
LISTED = True
STORED = "self_contact"
LEDGER = ("dissipated_self_contact_damping", "dissipated_self_friction")
DISSIPATIVE = True

#: the largest self_contact_damping_ratio (explicit stability at the fast methods' dt)
MAX_DAMPING_RATIO = 1.0


@dataclass(frozen=True, kw_only=True)
class SelfContactKeys:
    """The ``[sheet]`` keys of self-contact (a base of :class:`sheetfold.params.Sheet`)."""

    self_contact: bool = key(False, "-", "layers of the sheet that touch push apart "
                             "(docs/ground.md; paper: false, folds pass through each other)")
    #: None: the sheet's thickness h
    self_contact_thickness: float | None = key(None, "m", "self-contact: distance of two "
                                               "midlines in contact; default: thickness h")
    self_friction: float = key(0.0, "-", "self-contact: Coulomb coefficient between layers")
    self_contact_damping_ratio: float = key(0.5, "-", "self-contact: normal damping ratio "
                                            f"(0 to {MAX_DAMPING_RATIO:g}; 0 bounces)")


def check(sheet: Any) -> None:
    """Refuse bad self-contact keys (ParameterError naming the key)."""
    from ..params import ParameterError, _non_negative, _positive

    if not isinstance(sheet.self_contact, bool):
        raise ParameterError("sheet.self_contact", sheet.self_contact, "true or false")
    if sheet.self_contact_thickness is not None:
        object.__setattr__(sheet, "self_contact_thickness", _positive(
            "sheet.self_contact_thickness", sheet.self_contact_thickness))
    object.__setattr__(sheet, "self_friction",
                       _non_negative("sheet.self_friction", sheet.self_friction))
    zeta = _non_negative("sheet.self_contact_damping_ratio", sheet.self_contact_damping_ratio)
    if zeta > MAX_DAMPING_RATIO:
        raise ParameterError("sheet.self_contact_damping_ratio", zeta,
                             f"<= {MAX_DAMPING_RATIO:g}", "the explicit contact kick's "
                             "stability at the fast methods' time step")
    object.__setattr__(sheet, "self_contact_damping_ratio", zeta)


def distance(sheet: Any) -> float:
    """The contact distance D [m]: self_contact_thickness, or h."""
    t = sheet.self_contact_thickness
    return sheet.thickness if t is None else t


class Constants(NamedTuple):
    k: float  #: penalty stiffness [N/m]
    c: float  #: normal dashpot [N s/m]
    c_t: float  #: friction's regulariser [N s/m]
    mu: float  #: Coulomb coefficient between layers
    d: float  #: contact distance D [m]


def constants(setup) -> Constants | None:
    sheet = setup.sheet
    if not getattr(sheet, "self_contact", False):
        return None
    a0 = setup.spacing
    m = sheet.density * sheet.area * a0
    k = stiffness(sheet.bending_stiffness, a0)
    c = 2.0 * sheet.self_contact_damping_ratio * math.sqrt(0.5 * k * m)
    return Constants(k, c, math.sqrt(0.5 * k * m), sheet.self_friction, distance(sheet))


def stiffness(bending_stiffness: float, spacing: float) -> float:
    """k = 4 K_b = 64 k_b / a0^3 (the module's docstring: stable at every accepted dt)."""
    return 64.0 * bending_stiffness / spacing**3


def modes(k: Constants, setup) -> list[tuple[str, str, float, float]]:
    # Gershgorin bound of a particle in a stack (module docstring); the reference method's
    # dt is a fraction of the stiffest mode's limit, so it takes this in (conservatively:
    # the tangential regulariser added to the normal dashpot)
    return [("across", "anywhere", 4.0 * k.k, 4.0 * (k.c + k.c_t))]


def kick_dt_limit(k: Constants | None, mass: float) -> float:
    """The largest dt at which the explicit contact kick is stable (inf without
    self-contact): semi-implicit Euler on the normal mode (4 k, 4 c) and, with friction,
    on the tangential one (0, 4 c_t), which act along orthogonal directions.  The fast
    methods' step rule (``timestep.BendingBound``) does not see the pair modes; it takes
    this bound from ``Derived.dt_self_contact`` (docs/ground.md "Self-contact")."""
    from ..model import stability_limit  # here: the model imports this module

    if k is None:
        return math.inf
    limit = stability_limit(mass, 4.0 * k.k, 4.0 * k.c)
    if k.mu > 0.0:  # without friction c_t acts on nothing (|f_t| <= mu f_n = 0)
        limit = min(limit, stability_limit(mass, 0.0, 4.0 * k.c_t))
    return limit


@njit(cache=True, error_model="numpy", inline="always")
def _distance2(pos, p, j, n):
    """Squared distance of particle p to segment j; inf if j is no segment or holds p."""
    if j < 0 or j + 1 >= n or j == p or j == p - 1:
        return np.inf
    return _closest(pos, p, j)[3]


@njit(cache=True, error_model="numpy", inline="always")
def _counted(pos, p, j, n, d2):
    """Whether the contact of p with segment j (at distance sqrt(d2)) counts: only the
    closest of neighbouring segments does (the first of equals), so that a particle over
    a vertex of a layer, or over the slight hollow between two of its segments, has one
    contact with it, not two.  The stored energy stays continuous: where the closest
    segment changes, the two are equally far."""
    return _distance2(pos, p, j - 1, n) > d2 and _distance2(pos, p, j + 1, n) >= d2


@njit(cache=True, error_model="numpy")
def _evaluate(k, pos, vel, lo, n, fx, fy, start, seg, who, apply, parts):
    """The listed pairs (particle p of ``who``, segment seg[start[p]:start[p+1]]) in
    order, p then j ascending: those of an all-pairs search, in its order
    (:func:`all_pairs_forces`); only the particles with pairs are visited (``who``).
    With ``apply``, each counted contact's force is added to fx, fy (rows lo .. n-1), and
    its dashpot and friction parts to ``parts`` (:func:`split_forces`; nothing where it
    has no rows); else only the stored energy is summed.  Returns (stored energy, dashpot, friction power)."""
    out = np.zeros(3)  # stored, dashpot, friction
    d2max = k.d * k.d
    d2far = d2max * (1.0 + FAR_MARGIN)
    for p in who:
        for i in range(start[p], start[p + 1]):
            j = seg[i]
            if (p >= lo or j + 1 >= lo) and _box_distance2(pos, p, j) < d2far:
                _pair(k, pos, vel, p, j, n, lo, fx, fy, apply, d2max, out, parts)
    return out[0], out[1], out[2]


#: :func:`_box_distance2` passes a pair :func:`_pair` might count with this margin over D^2
#: (its round-off: ~1e-16 (L_max / D)^2, 1e-13 for the paper's sheet)
FAR_MARGIN = 1e-6


@njit(cache=True, error_model="numpy", inline="always")
def _box_distance2(pos, p, j):
    """The squared distance of p to the bounding box of segment (j, j+1): a lower bound of
    its distance to the segment, without a division (most listed pairs are beyond D)."""
    ax, bx = pos[j, 0], pos[j + 1, 0]
    ay, by = pos[j, 1], pos[j + 1, 1]
    dx = max(min(ax, bx) - pos[p, 0], pos[p, 0] - max(ax, bx), 0.0)
    dy = max(min(ay, by) - pos[p, 1], pos[p, 1] - max(ay, by), 0.0)
    return dx * dx + dy * dy


@njit(cache=True, error_model="numpy")
def all_pairs_forces(k, pos, vel, lo, n, fx, fy):
    """:func:`forces` by an all-pairs search, every (p, j) in order (O(N^2): the
    definition the neighbour list is tested against)."""
    out = np.zeros(3)
    if n < 4:
        return 0.0, 0.0
    d2max = k.d * k.d
    for p in range(n):
        for j in range(n - 1):
            if j != p and j != p - 1 and (p >= lo or j + 1 >= lo):
                _pair(k, pos, vel, p, j, n, lo, fx, fy, True, d2max, out, pos[:0])
    return out[1], out[2]


@njit(cache=True, error_model="numpy", inline="always")
def _pair(k, pos, vel, p, j, n, lo, fx, fy, apply, d2max, out, parts):
    """The contact of p with segment j, if there is one and it counts: added to ``out``."""
    t, rx, ry, d2 = _closest(pos, p, j)
    if d2 < d2max and d2 > 0.0 and _counted(pos, p, j, n, d2):
        e, a, b = _contact(k, vel, p, j, t, rx, ry, d2, lo, fx, fy, apply, parts)
        out[0] += e
        out[1] += a
        out[2] += b


@njit(cache=True, error_model="numpy", inline="always")
def _contact(k, vel, p, j, t, rx, ry, d2, lo, fx, fy, apply, parts):
    """One contact's force (onto p, and minus it onto the segment's ends as 1 - t, t),
    its dashpot and friction parts likewise into ``parts`` where it has rows; returns
    (spring energy, dashpot power, friction power dissipated)."""
    d = math.sqrt(d2)
    nx, ny = rx / d, ry / d
    overlap = k.d - d
    spring = k.k * overlap
    if not apply:
        return 0.5 * spring * overlap, 0.0, 0.0
    vx = vel[p, 0] - ((1.0 - t) * vel[j, 0] + t * vel[j + 1, 0])
    vy = vel[p, 1] - ((1.0 - t) * vel[j, 1] + t * vel[j + 1, 1])
    v_n = vx * nx + vy * ny
    v_t = -vx * ny + vy * nx  # along (-n_y, n_x)
    f_n = max(spring - k.c * v_n, 0.0)  # the layers never pull
    bound = k.mu * f_n
    f_t = min(max(-k.c_t * v_t, -bound), bound)
    gx = f_n * nx - f_t * ny
    gy = f_n * ny + f_t * nx
    # the dashpot's part (f_n - spring) n and friction's f_t (-n_y, n_x), where asked for
    _share(fx, fy, parts, p, j, t, lo, gx, gy, (f_n - spring) * nx, (f_n - spring) * ny,
           -f_t * ny, f_t * nx)
    # the powers the dashpot part (f_n - spring) and friction take out
    return 0.5 * spring * overlap, -(f_n - spring) * v_n, -f_t * v_t


@njit(cache=True, error_model="numpy", inline="always")
def _share(fx, fy, parts, p, j, t, lo, gx, gy, dx, dy, rx, ry):
    """A contact's force g onto p, and -g onto the segment (j, j+1) as 1 - t and t (rows
    lo .. only); its parts d (dashpot) and r (friction) likewise into ``parts`` where it
    has rows (indexed in place: with a view of a column per contact the stacked fast run
    with friction, bench/stacking_table.py, took 159 CPU seconds, in place 135)."""
    split = parts.shape[0] > 0
    if p >= lo:
        fx[p] += gx
        fy[p] += gy
        if split:
            _add_parts(parts, p, 1.0, dx, dy, rx, ry)
    if j >= lo:
        fx[j] -= (1.0 - t) * gx
        fy[j] -= (1.0 - t) * gy
        if split:
            _add_parts(parts, j, -(1.0 - t), dx, dy, rx, ry)
    if j + 1 >= lo:
        fx[j + 1] -= t * gx
        fy[j + 1] -= t * gy
        if split:
            _add_parts(parts, j + 1, -t, dx, dy, rx, ry)


@njit(cache=True, error_model="numpy", inline="always")
def _add_parts(parts, i, w, dx, dy, rx, ry):
    parts[i, 0] += w * dx
    parts[i, 1] += w * dy
    parts[i, 2] += w * rx
    parts[i, 3] += w * ry


@njit(cache=True, error_model="numpy")
def forces(k, pos, vel, lo, n, fx, fy):
    """Contact forces on particles lo .. n-1 (every particle is an obstacle, asleep or
    not), on the pairs within D now; returns the ledger powers (dashpot, friction)."""
    if n < 4:
        return 0.0, 0.0
    start, seg, who = pair_list.fresh(pos, n, k.d)
    return _evaluate(k, pos, vel, lo, n, fx, fy, start, seg, who, True, pos[:0])[1:]


@njit(cache=True, error_model="numpy")
def update_list(k, pairs, pos, n, moved=np.inf):
    """The pair hook's neighbour list (:mod:`.pair_list`) brought up to date for ``pos``;
    ``moved``: a bound on every particle's displacement since the last call, or inf."""
    if n < 4:
        return pairs
    return pair_list.update(pairs, pos, n, k.d, moved)


@njit(cache=True, error_model="numpy", inline="always")
def list_kept(pairs, n, moved):
    """Whether the list needs no :func:`update_list` after a step that moved every
    particle by at most ``moved`` (``pair_list.kept``: inline, a kernel's step tests it)."""
    return n < 4 or pair_list.kept(pairs, n, moved)


@njit(cache=True, error_model="numpy", inline="always")
def list_empty(pairs, n):
    """Whether the list, up to date, holds no pair: :func:`listed_forces` would add
    nothing and return zero powers, so a kernel's step need not call it."""
    return n < 4 or pairs.ints[2] == 0


@njit(cache=True, error_model="numpy")
def listed_forces(k, pairs, pos, vel, lo, n, fx, fy):
    """The pair hook: :func:`forces` on the pairs of ``pairs`` (:func:`update_list` made
    it hold every pair within D), bit for bit :func:`forces`."""
    if n < 4:
        return 0.0, 0.0
    return _evaluate(k, pos, vel, lo, n, fx, fy, pairs.start, pairs.seg,
                     pairs.who[:pairs.ints[4]], True, pos[:0])[1:]  # no parts: pos[:0]


@njit(cache=True, error_model="numpy")
def listed_split_forces(k, pairs, pos, vel, lo, n, fx, fy, parts):
    """:func:`listed_forces` (the same forces, bit for bit), each contact's dashpot and
    friction parts also added to ``parts`` (capacity, 4: dashpot x, y, friction x, y),
    for an integrator that books each part's work at the velocities its kick gives (the
    energy a kick changes is exactly J . (v- + v+) / 2: docs/ground.md "Self-contact")."""
    if n < 4:
        return
    _evaluate(k, pos, vel, lo, n, fx, fy, pairs.start, pairs.seg, pairs.who[:pairs.ints[4]],
              True, parts)


@njit(cache=True, error_model="numpy")
def energy(k, pos, n):
    if n < 4:
        return 0.0
    empty = np.zeros(0)
    start, seg, who = pair_list.fresh(pos, n, k.d)
    return _evaluate(k, pos, pos, 0, n, empty, empty, start, seg, who, False, pos[:0])[0]


# -- what a run reports -------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def _crosses(pos, a, b):
    """Whether segments (a, a+1) and (b, b+1) cross (a proper intersection)."""
    d1 = _side(pos, b, a)
    d2 = _side(pos, b, a + 1)
    d3 = _side(pos, a, b)
    d4 = _side(pos, a, b + 1)
    return d1 * d2 < 0.0 and d3 * d4 < 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _side(pos, j, p):
    """Which side of segment (j, j+1) particle p lies on (the sign of the cross product)."""
    ex, ey = pos[j + 1, 0] - pos[j, 0], pos[j + 1, 1] - pos[j, 1]
    return ex * (pos[p, 1] - pos[j, 1]) - ey * (pos[p, 0] - pos[j, 0])


@njit(cache=True, error_model="numpy")
def gaps(k, pos, n):
    """(smallest distance between non-adjacent segments, pairs of segments that cross),
    over the pairs (p, j) the spatial hash finds on cells of 2 L_max + D (all within
    L_max + D, and every crossing pair: their lower ends are within 2 L_max; inf if
    there are none)."""
    smallest = np.inf
    crossings = 0
    if n < 4:
        return smallest, crossings
    head, nxt, cells = pair_list.grid(pos, n, 2.0 * pair_list.longest(pos, n) + k.d)
    size = head.shape[0]
    for p in range(n):
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                cx = cells[p, 0] + ox
                cy = cells[p, 1] + oy
                j = head[pair_list.bucket(cx, cy, size)]
                while j >= 0:
                    if cells[j, 0] == cx and cells[j, 1] == cy and j + 1 < n \
                            and j != p and j != p - 1:
                        smallest = min(smallest, math.sqrt(_closest(pos, p, j)[3]))
                        if p + 1 < n and j >= p + 2 and _crosses(pos, p, j):
                            crossings += 1
                    j = nxt[j]
    return smallest, crossings


def track(stats: dict, k: Constants | None, pos: np.ndarray, n: int) -> None:
    """Keep ``stats["min_self_gap"]`` (m; None while no two non-adjacent segments came
    within a few segment lengths) and ``stats["self_crossings"]`` (segment pairs seen
    crossing, summed over the checks) up to date with this state; nothing without
    self-contact.  A run calls it between kernel calls (about every 0.2 s of wall time)."""
    if k is None:
        return
    smallest, crossings = gaps(k, pos, n)
    old = stats.get("min_self_gap")
    if math.isfinite(smallest) and (old is None or smallest < old):
        old = float(smallest)
    stats["min_self_gap"] = old
    stats["self_crossings"] = stats.get("self_crossings", 0) + int(crossings)
