"""What a study is (:class:`Study`) and what its function gets (:class:`Context`).

A study is a function of its settings: ``defaults``, changed by the ``quick`` preset and by
``--set`` overrides (:func:`resolve_settings`).  Its ``run`` gets a :class:`Context` and
returns the numbers of its JSON; it asks for simulations through :meth:`Context.run_cases`
(the case cache, :mod:`.cases`), so it never runs a case that another study or an earlier run
finished.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

from ..params import ParameterError
from . import cases

#: a ``--set`` override: (study name or None for every study, setting, value)
Override = tuple[Optional[str], str, Any]


@dataclass
class Study:
    """One study: its name, what of the paper it reproduces, its settings and functions.

    ``run`` computes the study's JSON from a :class:`Context` (in a dry run it only asks
    for its cases and returns ``{}``); ``plot`` draws the figure from that JSON alone.
    """

    name: str
    title: str
    figures: str
    defaults: dict[str, Any]
    quick: dict[str, Any]
    run: Callable[["Context"], dict[str, Any]]
    plot: Callable[[dict[str, Any], Path], None]


def resolve_settings(study: Study, preset: str, overrides: list[Override]) -> dict[str, Any]:
    """The study's settings: its defaults, the preset's changes, then the overrides (those
    of ``STUDY.KEY`` must name one of its settings; plain ``KEY`` ones apply where known)."""
    s = json.loads(json.dumps(study.defaults))
    if preset == "quick":
        s.update(json.loads(json.dumps(study.quick)))
    for target, key, value in overrides:
        if target is not None and target != study.name:
            continue
        if key in s:
            s[key] = value
        elif target == study.name:
            raise ParameterError(f"--set {target}.{key}", value,
                                 f"a setting of {study.name}: " + ", ".join(s))
    return s


@dataclass
class Context:
    """What a study function gets: its settings and where to run and write."""

    study: Study
    settings: dict[str, Any]
    out: Path
    cache: Path
    workers: int = 1
    progress: bool = True
    overrides: list[Override] = field(default_factory=list)
    preset: str = "full"
    ids: dict[str, str] = field(default_factory=dict)  #: case id -> ran / skipped / failed
    dry: bool = False
    planned: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    owner: dict[str, str] = field(default_factory=dict)  #: case id -> first study to ask for it

    def log(self, msg: str) -> None:
        if self.progress:
            print(f"[{self.study.name}] {msg}", file=sys.stderr)

    def for_study(self, name: str) -> "Context":
        """The context another study would run in (same preset, overrides, cache); the
        bookkeeping (``ids``, ``planned``, ``owner``) is shared with this one."""
        from .registry import STUDIES  # the registry imports the studies, which import this

        study = STUDIES[name]
        return Context(study, resolve_settings(study, self.preset, self.overrides), self.out,
                       self.cache, self.workers, self.progress, self.overrides, self.preset,
                       self.ids, self.dry, self.planned, self.owner)

    def run_cases(self, part: str, base: dict[str, Any], assigns: list[dict[str, Any]]
                  ) -> list[cases.Case]:
        """One case per ``assigns`` entry over ``base`` from the case cache
        (:func:`.cases.run_cases`), in the same order."""
        return cases.run_cases(self, part, base, assigns)
