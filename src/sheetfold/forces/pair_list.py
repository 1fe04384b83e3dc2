"""A neighbour (Verlet) list of (particle, segment) pairs, kept over the steps of a kernel
call, for a pair module that acts on the pairs closer than a contact distance D
(self-contact; docs/ground.md "Self-contact").

The list holds every pair (p, j), segment j = (j, j+1) not holding p, whose distance was
below the radius R = D + skin at its build, particle by particle with the segments in
ascending order: a module that evaluates the listed pairs in that order adds its forces
in the order of an all-pairs search (p, then j, ascending), so its result, bit for bit,
does not depend on when the list was built (a run resumed from a checkpoint, which builds
a new one, stays that of the run not interrupted).

It is rebuilt when the chain's length changed (a fed particle) or when the particles may
have moved so that a pair now within D was not within R.  The criterion is rigorous: with
u_i the displacements since the build and any common vector U, the distance of p to the
segment (j, j+1) changed by at most |u_p - U| + max(|u_j - U|, |u_j+1 - U|) (the
segment's points move by convex combinations of its ends' displacements), so no pair is
missed while every |u_i - U| <= skin / 2.  The list keeps a bound b >= max_i |u_i - U|
(``reals[3]``) for one U, so that most steps need no pass over the particles:

* the pass (:func:`spread`): U the middle of the displacements' bounding box, |u_i - U|
  <= half its diagonal (a sheet that moves as a whole, the hanging part at the feed speed
  over a pile at rest, counts half); b is that, at 0 after a build;
* a step that moved every particle by at most ``moved`` (the caller's bound, e.g. the
  reference's ``max_i |v_i| dt``: its positions change by exactly v dt) keeps that U and
  adds ``moved`` to b (the triangle inequality), plus the positions' round-off in that
  step (each coordinate's update is rounded to 2^-53 of its size, at most the size at
  the build plus the total of the bounds since: ``reals[4]``, ``reals[5]``); the pass
  runs only where b would exceed skin / 2.  A caller that cannot bound the step (the
  fast methods: their positions come from the stage) passes inf: the pass at every call.

The skin is SKIN times the longest segment at the build.  A kernel call starts with a list
not built (``ints[0] = 0``), so that nothing of a list outlives the call: the checkpoint
holds none, and a belt that cuts the sheet between calls (the particles' indices shift)
needs no care.  The build also lists the particles that have pairs (``who``): the
evaluation's cost is that of the pairs, not of the chain (a few of a pile's particles,
at every ~1e-7 s step of the reference method).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

#: the skin over the longest segment (bench/self_contact.py, docs/ground.md)
SKIN = 0.5
#: the reference method's skin, of SKIN: its ~1e-7 s steps move a particle ~1e-7 m, so a
#: skin of 0.05 segments (0.2 mm for the paper's sheet) lasts thousands of steps, and
#: lists fewer of a pile's pairs that are not in contact (docs/ground.md "Self-contact")
REFERENCE_SKIN = 0.1
#: the rebuild's margin against round-off in the criterion (of the skin; the positions'
#: round-off is ~1e-16 m, the skin ~1e-3 m)
MARGIN = 1e-6


class PairList(NamedTuple):
    #: [built (0/1), particles at the build, pairs listed, builds so far, particles with
    #: pairs, passes over the displacements so far]
    ints: np.ndarray
    #: [skin, radius R, the skin over the longest segment (SKIN), the bound b of the
    #: displacements, the largest coordinate at the build, the bounds' total since]
    reals: np.ndarray
    ref: np.ndarray  #: (capacity, 2): the positions at the build (rows 0 .. n-1 written)
    start: np.ndarray  #: (capacity + 1,): p's segments are seg[start[p]:start[p+1]]
    seg: np.ndarray  #: (m,) the segments, ascending for each particle
    who: np.ndarray  #: (capacity,): the particles with segments listed, ascending


def allocate(capacity: int, skin: float | None = None) -> PairList:
    """An empty list (not built) for a state of ``capacity`` particles; ``skin``: over
    the longest segment (None: SKIN)."""
    skin = SKIN if skin is None else skin
    return PairList(np.zeros(6, np.int64), np.array([0.0, 0.0, skin, 0.0, 0.0, 0.0]),
                    np.empty((capacity, 2)), np.empty(capacity + 1, np.int64),
                    np.empty(8 * capacity + 16, np.int64), np.empty(capacity, np.int64))


# -- the spatial hash (the build's broad phase) ------------------------------------------

@njit(cache=True, error_model="numpy")
def grid(pos, n, cell):
    """A spatial hash of particles 0 .. n-1: bucket heads, next links, each one's cell."""
    size = 16
    while size < 2 * n:
        size *= 2
    head = np.full(size, -1, np.int64)
    nxt = np.empty(n, np.int64)
    cells = np.empty((n, 2), np.int64)
    for i in range(n):
        cx = np.int64(math.floor(pos[i, 0] / cell))
        cy = np.int64(math.floor(pos[i, 1] / cell))
        cells[i, 0] = cx
        cells[i, 1] = cy
        h = bucket(cx, cy, size)
        nxt[i] = head[h]
        head[h] = i
    return head, nxt, cells


@njit(cache=True, error_model="numpy", inline="always")
def bucket(cx, cy, size):
    return ((cx * np.int64(73856093)) ^ (cy * np.int64(19349663))) & (size - 1)


@njit(cache=True, error_model="numpy")
def longest(pos, n):
    """The longest segment of particles 0 .. n-1."""
    most = 0.0
    for j in range(n - 1):
        dx = pos[j + 1, 0] - pos[j, 0]
        dy = pos[j + 1, 1] - pos[j, 1]
        most = max(most, dx * dx + dy * dy)
    return math.sqrt(most)


@njit(cache=True, error_model="numpy", inline="always")
def closest_point(ax, ay, bx, by, qx, qy):
    """Closest point of segment a-b to the point q: (t, rx, ry, d^2), r = q - (a + t (b - a)).
    Scalars, so that a loop over candidate pairs counts no array references (numba's
    count of an inlined helper's array argument is not pruned across branches:
    bench/refcount_sites.py)."""
    ex, ey = bx - ax, by - ay
    px, py = qx - ax, qy - ay
    t = (px * ex + py * ey) / (ex * ex + ey * ey)
    t = min(max(t, 0.0), 1.0)
    rx, ry = px - t * ex, py - t * ey
    return t, rx, ry, rx * rx + ry * ry


@njit(cache=True, error_model="numpy", inline="always")
def closest(pos, p, j):
    """Closest point of segment (j, j+1) to particle p: (t, rx, ry, d^2), r = p - q."""
    return closest_point(pos[j, 0], pos[j, 1], pos[j + 1, 0], pos[j + 1, 1], pos[p, 0], pos[p, 1])


# -- the build -----------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def build(pos, n, radius, start, seg, who):
    """The pairs within ``radius`` into ``start`` (rows 0 .. n) and ``seg`` (as many as
    fit), the particles that have any into ``who``; returns (how many pairs there are:
    more than ``len(seg)``, call again with room; how many particles have any).  A
    segment is found from its lower end in the 3 x 3 cells of side L_max + radius round p."""
    head, nxt, cells = grid(pos, n, longest(pos, n) + radius)
    size = head.shape[0]
    r2 = radius * radius
    # room for every segment (a particle has at most n - 1): a row that grew by
    # reassignment inside the loops would be reference-counted on every pass through them
    row = np.empty(max(n, 1), np.int64)
    count = 0
    having = 0
    for p in range(n):
        start[p] = count
        m = 0
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                cx = cells[p, 0] + ox
                cy = cells[p, 1] + oy
                j = head[bucket(cx, cy, size)]
                while j >= 0:
                    if cells[j, 0] == cx and cells[j, 1] == cy and j + 1 < n \
                            and j != p and j != p - 1 and closest_point(
                                pos[j, 0], pos[j, 1], pos[j + 1, 0], pos[j + 1, 1],
                                pos[p, 0], pos[p, 1])[3] < r2:
                        row[m] = j
                        m += 1
                    j = nxt[j]
        # insertion sort of row[:m] (a particle's few segments), written out here: as an
        # inlined helper taking ``row`` it cost a reference count per particle
        for a in range(1, m):
            v = row[a]
            b = a - 1
            while b >= 0 and row[b] > v:
                row[b + 1] = row[b]
                b -= 1
            row[b + 1] = v
        if m > 0:
            who[having] = p
            having += 1
        for i in range(m):
            if count < seg.shape[0]:
                seg[count] = row[i]
            count += 1
    start[n] = count
    return count, having


@njit(cache=True, error_model="numpy")
def fresh(pos, n, radius):
    """The pairs within ``radius`` now, as (start, seg, who[:having]) of their own."""
    start = np.empty(n + 1, np.int64)
    seg = np.empty(8 * n + 16, np.int64)
    who = np.empty(n, np.int64)
    count, having = build(pos, n, radius, start, seg, who)
    if count > seg.shape[0]:
        seg = np.empty(count, np.int64)
        build(pos, n, radius, start, seg, who)
    return start, seg, who[:having]


@njit(cache=True, error_model="numpy")
def spread(pos, ref, n):
    """Half the diagonal of the bounding box of the displacements pos - ref (rows < n):
    the largest |u_i - U| is at most that (the module's docstring)."""
    lo_x = hi_x = pos[0, 0] - ref[0, 0]
    lo_y = hi_y = pos[0, 1] - ref[0, 1]
    for i in range(1, n):
        ux = pos[i, 0] - ref[i, 0]
        uy = pos[i, 1] - ref[i, 1]
        lo_x = min(lo_x, ux)
        hi_x = max(hi_x, ux)
        lo_y = min(lo_y, uy)
        hi_y = max(hi_y, uy)
    return 0.5 * math.sqrt((hi_x - lo_x) ** 2 + (hi_y - lo_y) ** 2)


#: the positions' round-off per coordinate and update, of the coordinate's size (a bound:
#: the update x + v dt is one rounding, two without a fused multiply-add, whose second is
#: of v dt and so within MARGIN of ``moved``)
ROUND_OFF = 2.0 ** -53


@njit(cache=True, error_model="numpy", inline="always")
def kept(pairs, n, moved):
    """Whether the list holds every pair within its d after a step that moved every
    particle by at most ``moved``, known without a pass (the module's docstring): the
    step's bound is booked.  Inline (a kernel's step calls it; only where it is False
    need the kernel call :func:`update`).  A False leaves the bound unknown (inf) until
    the pass or a build: a later call for the same step may give ``moved`` 0."""
    ints, reals = pairs.ints, pairs.reals
    if ints[0] != 1 or ints[1] != n:
        return False
    # the round-off of both coordinates, each at most the largest at the build plus the
    # displacement since, which is at most the total of the bounds (reals[5])
    reals[5] += moved
    step = moved + math.sqrt(2.0) * ROUND_OFF * (reals[4] + reals[5])
    reals[5] += step - moved
    if reals[3] + step <= 0.5 * reals[0] * (1.0 - MARGIN):
        reals[3] += step
        return True
    reals[3] = np.inf
    return False


@njit(cache=True, error_model="numpy")
def update(pairs, pos, n, d, moved=np.inf):
    """The list for contact distance ``d`` at ``pos``: as it is while it holds every pair
    within d, else rebuilt (a new one where the pairs outgrow its room).  ``moved``: a
    bound on every particle's displacement since the last call, or inf (the module's
    docstring: the list then makes its pass over the displacements)."""
    ints, reals = pairs.ints, pairs.reals
    if kept(pairs, n, moved):
        return pairs
    if ints[0] == 1 and ints[1] == n:
        ints[5] += 1  # a diagnostic, as the builds
        b = spread(pos, pairs.ref, n)
        if b <= 0.5 * reals[0] * (1.0 - MARGIN):
            reals[3] = b
            return pairs
    skin = reals[2] * longest(pos, n)
    radius = d + skin
    count, having = build(pos, n, radius, pairs.start, pairs.seg, pairs.who)
    if count > pairs.seg.shape[0]:
        pairs = PairList(ints, reals, pairs.ref, pairs.start, np.empty(2 * count, np.int64),
                         pairs.who)
        build(pos, n, radius, pairs.start, pairs.seg, pairs.who)
    pairs.ref[:n] = pos[:n]
    ints[0] = 1
    ints[1] = n
    ints[2] = count
    ints[3] += 1  # a diagnostic (bench/self_contact.py counts the builds)
    ints[4] = having
    reals[0] = skin
    reals[1] = radius
    reals[3] = 0.0
    reals[4] = largest(pos, n)
    reals[5] = 0.0
    return pairs



@njit(cache=True, error_model="numpy")
def largest(pos, n):
    """The largest |coordinate| of particles 0 .. n-1."""
    most = 0.0
    for i in range(n):
        most = max(most, abs(pos[i, 0]), abs(pos[i, 1]))
    return most
