"""Shared fixtures: small, fast problems built from the examples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sheetfold import config
from sheetfold import state as st

ROOT = Path(__file__).resolve().parents[1]

#: A coarse, soft-contact version of the paper's dynamic case: seconds, not minutes.
#: k_c = 10 k_a instead of 1000 k_a allows a 10x larger dt; the mechanics under test
#: (feeding, ledger, I/O) do not depend on it.
FAST = ["numerics.spacing_lc=0.125", "numerics.contact_stiffness_factor=10",
        "run.frames=12", "run.fed_length_lc=1.0"]


def fast_problem(*overrides: str):
    return config.load(ROOT / "examples" / "dynamic.toml", [*FAST, *overrides])


@pytest.fixture
def unit_params():
    """Kernel parameters in natural units (a0 = k_a = k_b = m = 1), no ground or gravity."""
    p = np.zeros(st.P_SIZE)
    p[st.P_A0] = 1.0
    p[st.P_KA] = 1.0
    p[st.P_KB] = 1.0
    p[st.P_MASS] = 1.0
    p[st.P_DT] = 1e-3
    p[st.P_TOUCH_GAP] = 1e9
    return p


def bent_chain(n: int = 8, seed: int = 0, strain: float = 0.05) -> np.ndarray:
    """A randomly bent and stretched chain with spacing ~1 (turns up to ~40 deg)."""
    rng = np.random.default_rng(seed)
    turn = np.cumsum(rng.uniform(-0.7, 0.7, n - 1))
    length = 1.0 + rng.uniform(-strain, strain, n - 1)
    steps = np.column_stack([length * np.cos(turn), length * np.sin(turn)])
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
