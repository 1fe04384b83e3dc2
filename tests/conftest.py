"""Shared fixtures: small, fast problems built from the examples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sheetfold import config
from sheetfold.forces import axial, bending

ROOT = Path(__file__).resolve().parents[1]

#: A coarse, soft-contact version of the paper's dynamic case: seconds, not minutes.
#: k_c = 10 k_a instead of 1000 k_a allows a 10x larger dt; the mechanics under test
#: (feeding, ledger, I/O) do not depend on it.
FAST = ["numerics.spacing_lc=0.125", "numerics.contact_stiffness_factor=10",
        "run.frames=12", "run.fed_length_lc=1.0"]


def fast_problem(*overrides: str):
    return config.load(ROOT / "examples" / "dynamic.toml", [*FAST, *overrides])


def unit_forces(k_a: float = 1.0, k_b: float = 1.0, c_a: float = 0.0, c_b: float = 0.0,
                paper: bool = False) -> tuple:
    """A model's segment and hinge forces in natural units (a0 = 1), no ground or gravity:
    the tuple of module constants the kernels take."""
    return (axial.Constants(a0=1.0, k_a=k_a, c_a=c_a),
            bending.Constants(a0=1.0, inv_a0=1.0, k_b=k_b, c_b=c_b,
                              paper_form=1.0 if paper else 0.0))


def bent_chain(n: int = 8, seed: int = 0, strain: float = 0.05) -> np.ndarray:
    """A randomly bent and stretched chain with spacing ~1 (turns up to ~40 deg)."""
    rng = np.random.default_rng(seed)
    turn = np.cumsum(rng.uniform(-0.7, 0.7, n - 1))
    length = 1.0 + rng.uniform(-strain, strain, n - 1)
    steps = np.column_stack([length * np.cos(turn), length * np.sin(turn)])
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
