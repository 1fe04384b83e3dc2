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
missed while every |u_i - U| <= skin / 2.  U is the middle of the displacements' bounding
box, |u_i - U| <= half its diagonal: a sheet that moves as a whole (the hanging part at
the feed speed over a pile at rest) counts half.  The skin is SKIN times the longest
segment at the build.  A kernel call starts with a list not built (``ints[0] = 0``), so
that nothing of a list outlives the call: the checkpoint holds none, and a belt that cuts
the sheet between calls (the particles' indices shift) needs no care.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

#: the skin over the longest segment (bench/self_contact.py, docs/ground.md)
SKIN = 0.5
#: the rebuild's margin against round-off in the criterion (of the skin; the positions'
#: round-off is ~1e-16 m, the skin ~1e-3 m)
MARGIN = 1e-6


class PairList(NamedTuple):
    ints: np.ndarray  #: [built (0/1), particles at the build, pairs listed, builds so far]
    reals: np.ndarray  #: [skin, radius R, the skin over the longest segment (SKIN)]
    ref: np.ndarray  #: (capacity, 2): the positions at the build (rows 0 .. n-1 written)
    start: np.ndarray  #: (capacity + 1,): p's segments are seg[start[p]:start[p+1]]
    seg: np.ndarray  #: (m,) the segments, ascending for each particle


def allocate(capacity: int) -> PairList:
    """An empty list (not built) for a state of ``capacity`` particles."""
    return PairList(np.zeros(4, np.int64), np.array([0.0, 0.0, SKIN]), np.empty((capacity, 2)),
                    np.empty(capacity + 1, np.int64), np.empty(8 * capacity + 16, np.int64))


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
def closest(pos, p, j):
    """Closest point of segment (j, j+1) to particle p: (t, rx, ry, d^2), r = p - q."""
    ax, ay = pos[j, 0], pos[j, 1]
    ex, ey = pos[j + 1, 0] - ax, pos[j + 1, 1] - ay
    px, py = pos[p, 0] - ax, pos[p, 1] - ay
    t = (px * ex + py * ey) / (ex * ex + ey * ey)
    t = min(max(t, 0.0), 1.0)
    rx, ry = px - t * ex, py - t * ey
    return t, rx, ry, rx * rx + ry * ry


# -- the build -----------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def build(pos, n, radius, start, seg):
    """The pairs within ``radius`` into ``start`` (rows 0 .. n) and ``seg`` (as many as
    fit); returns how many there are (more than ``len(seg)``: call again with room).  A
    segment is found from its lower end in the 3 x 3 cells of side L_max + radius round p."""
    head, nxt, cells = grid(pos, n, longest(pos, n) + radius)
    size = head.shape[0]
    r2 = radius * radius
    row = np.empty(16, np.int64)
    count = 0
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
                            and j != p and j != p - 1 and closest(pos, p, j)[3] < r2:
                        if m == row.shape[0]:
                            row = np.concatenate((row, np.empty(m, np.int64)))
                        row[m] = j
                        m += 1
                    j = nxt[j]
        _sort(row, m)
        for i in range(m):
            if count < seg.shape[0]:
                seg[count] = row[i]
            count += 1
    start[n] = count
    return count


@njit(cache=True, error_model="numpy", inline="always")
def _sort(row, m):
    """Insertion sort of row[:m] (a particle's few segments)."""
    for a in range(1, m):
        v = row[a]
        b = a - 1
        while b >= 0 and row[b] > v:
            row[b + 1] = row[b]
            b -= 1
        row[b + 1] = v


@njit(cache=True, error_model="numpy")
def fresh(pos, n, radius):
    """The pairs within ``radius`` now, as (start, seg) of their own."""
    start = np.empty(n + 1, np.int64)
    seg = np.empty(8 * n + 16, np.int64)
    count = build(pos, n, radius, start, seg)
    if count > seg.shape[0]:
        seg = np.empty(count, np.int64)
        build(pos, n, radius, start, seg)
    return start, seg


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


@njit(cache=True, error_model="numpy")
def update(pairs, pos, n, d):
    """The list for contact distance ``d`` at ``pos``: as it is while it holds every pair
    within d, else rebuilt (a new one where the pairs outgrow its room)."""
    ints, reals = pairs.ints, pairs.reals
    if ints[0] == 1 and ints[1] == n and \
            spread(pos, pairs.ref, n) <= 0.5 * reals[0] * (1.0 - MARGIN):
        return pairs
    skin = reals[2] * longest(pos, n)
    radius = d + skin
    count = build(pos, n, radius, pairs.start, pairs.seg)
    if count > pairs.seg.shape[0]:
        pairs = PairList(ints, reals, pairs.ref, pairs.start, np.empty(2 * count, np.int64))
        build(pos, n, radius, pairs.start, pairs.seg)
    pairs.ref[:n] = pos[:n]
    ints[0] = 1
    ints[1] = n
    ints[2] = count
    ints[3] += 1  # a diagnostic (bench/self_contact.py counts the builds)
    reals[0] = skin
    reals[1] = radius
    return pairs
