"""Imported by the local fork server: load sheetfold and its compiled kernels once, so every
case process forked from it starts warm (numba's on-disk cache is read once, not per case)."""

from . import runner

runner.warm()
