"""The studies, by name, in the order ``sheetfold reproduce --all`` runs them (and the tables
list them): each study module's ``STUDY``.  A new study is a module with a ``STUDY`` and a
line here (docs/studies.md)."""

from __future__ import annotations

from . import convergence, dynamic, geometry, phase, pinned_feed, quasistatic, \
    quasistatic_limit, speed_sweep, validation, viscosity
from .study import Study

STUDIES: dict[str, Study] = {m.STUDY.name: m.STUDY for m in (
    validation, quasistatic, quasistatic_limit, dynamic, speed_sweep,
    phase,  # before geometry, which reads its cases
    geometry, convergence, viscosity, pinned_feed)}
ORDER = list(STUDIES)
