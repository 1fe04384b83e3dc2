"""Penalty ground contact (Eq. 6) with optional normal damping, and Coulomb friction.

The ground is the plane y = 0.  A particle below it feels ``k_c (-y)`` upwards plus a
normal dashpot ``-c_n v_y`` (``contact_damping_ratio``; the paper has none), the sum
clamped at zero so the ground never pulls.

Friction acts along x with bound ``mu_f f_n``:

* ``stick`` (default): the tangential force that would bring the particle's tangential
  velocity to zero in this step is applied if it is within the bound (exact static
  friction: no creep); otherwise the bound, against the trial sliding direction.  It is a
  closed-form per-particle implicit update, so it needs the other forces on the particle
  and is called from the integrator's update loop.
* ``kinetic`` (paper-literal reading of |f_f| <= mu_f |f_c|): ``-mu_f f_n sign(v_t)``.
"""

from __future__ import annotations

from numba import njit

STICK = 0
KINETIC = 1


@njit(cache=True, error_model="numpy", inline="always")
def normal_force(y, vy, k_c, c_n):
    """Normal force on a particle at height y; returns (f_n, its dashpot part).

    The dashpot part f_d does work ``f_d v dt``; the integrator evaluates it with the
    step's mean velocity so the ledger stays exact for this stiff term.  Selects, no
    branches: the integrators' particle loops vectorise.
    """
    spring = -k_c * y
    total = spring - c_n * vy
    f_n = total if total > 0.0 else 0.0
    if y >= 0.0:  # off the ground (a select too)
        return 0.0, 0.0
    return f_n, f_n - spring


@njit(cache=True, error_model="numpy", inline="always")
def friction_force(f_n, v_trial, mass, dt, mu_f, model):
    """Tangential friction force given f_n and the trial velocity without friction.

    ``v_trial`` is the tangential velocity the particle would have at the end of the step
    with every other force applied.  Every case is evaluated and one selected (no
    branches: the integrators' particle loops vectorise).
    """
    bound = mu_f * f_n
    needed = -mass * v_trial / dt  # the force that stops the particle in this step
    slide = -bound if v_trial > 0.0 else (bound if v_trial < 0.0 else 0.0)
    stick = model == STICK and abs(needed) <= bound
    force = needed if stick else slide
    return 0.0 if (f_n <= 0.0 or mu_f <= 0.0) else force


@njit(cache=True, error_model="numpy")
def energy(pos, n, k_c):
    total = 0.0
    for i in range(n):
        y = pos[i, 1]
        if y < 0.0:
            total += 0.5 * k_c * y * y
    return total
