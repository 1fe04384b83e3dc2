"""The energy budget: what is stored, what was dissipated, what came in.

    stored(t) - stored(0) = work_boundary + energy_inserted - sum(dissipated_*)

``residual`` is the left side minus the right; it is the integration error of the
conservative forces (O(dt) for semi-implicit Euler) plus, with ``bending_form = "paper"``,
the work of the non-conservative part of Eq. 3.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import state as st
from .forces import axial, bending, contact, gravity

STORED = ("kinetic", "gravitational", "axial", "bending", "contact")


@njit(cache=True, error_model="numpy")
def _kinetic(vel, n, mass):
    total = 0.0
    for i in range(n):
        total += 0.5 * mass * (vel[i, 0] ** 2 + vel[i, 1] ** 2)
    return total


def stored(s: st.State, p: np.ndarray) -> dict[str, float]:
    n = s.n
    return {
        "kinetic": _kinetic(s.vel, n, p[st.P_MASS]),
        "gravitational": gravity.energy(s.pos, n, p[st.P_MASS], p[st.P_GX], p[st.P_G]),
        "axial": axial.energy(s.pos, n, p[st.P_A0], p[st.P_KA]),
        "bending": bending.energy(s.pos, n, p[st.P_A0], p[st.P_KB]),
        "contact": contact.energy(s.pos, n, p[st.P_KC]) if p[st.P_GROUND] > 0 else 0.0,
    }


def ledger(s: st.State) -> dict[str, float]:
    return {name: float(s.acc[slot]) for name, slot in st.LEDGER.items()}


def budget(s: st.State, p: np.ndarray, stored0: float) -> dict[str, float]:
    """Stored terms, ledger, totals and the closure residual at the state's time."""
    out = stored(s, p)
    out.update(ledger(s))
    out["stored_total"] = sum(out[k] for k in STORED)
    out["dissipated_total"] = sum(v for k, v in out.items() if k.startswith("dissipated_"))
    out["input_total"] = out["work_boundary"] + out["energy_inserted"]
    out["residual"] = (out["stored_total"] - stored0) - (out["input_total"]
                                                         - out["dissipated_total"])
    return out
