"""The sweep files' error: a ParameterError (exit 2) that names the key, its value and what
it must be."""

from __future__ import annotations

from ..params import ParameterError


class SweepError(ParameterError):
    """A bad sweep file: names the key, its value and what it must be."""
