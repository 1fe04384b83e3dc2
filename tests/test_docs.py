"""The documentation points at things that exist, inside the repository, and says what the
code does.

**Which paths are checked.**  Every file scanned (README.md, REPRODUCTION.md, docs/**/*.md) is
searched for

1. tokens that start with a top-level folder of the repository (``src/``, ``docs/``,
   ``examples/``, ``bench/``, ``results/``, ``tests/``, ``scripts/``, ``.ci/``): resolved against
   the repository root;
2. tokens that start with ``sheetfold/`` (the package): resolved against ``src/``;
3. backticked module paths ending in ``.py`` (``forces/axial.py``, ``validation/elastica.py``):
   resolved against ``src/sheetfold/``;
4. relative markdown links ``[text](target)``: resolved against the document's folder;
5. tokens that start with ``../``, outside fenced code blocks: resolved against the
   document's folder (inside a code block such a path is relative to the example file or the
   command's folder, not to the document).

Each must exist and lie inside the repository.

**What is excepted, by rule.**  Paths a command generates are not files of the repository:
anything under ``runs/`` (every command's default output; it is git-ignored) and anything under
a placeholder folder (``DIR/``, ``OUT/``) is not scanned, because neither prefix is a repository
folder.  A path with a placeholder part (``<id>``, ``{name}``, an all-capitals word such as
``NAME``) is checked up to its last literal folder; a glob (``results/*.json``) must match at
least one file.  Links with a scheme (``https:``) or only an anchor are not paths.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from sheetfold.params import OPTION_CHOICES

ROOT = Path(__file__).resolve().parents[1]
TOP = ("src", "docs", "examples", "bench", "results", "tests", "scripts", ".ci")

_START = r"(?<![\w./\-])"
_PATH_CHARS = r"[\w./*<>{}\-]*"
RULES = [
    # (pattern, base folder of the match: "root", "src", "package" or "doc")
    (re.compile(_START + r"((?:" + "|".join(re.escape(t) for t in TOP) + r")/" + _PATH_CHARS + ")"),
     "root"),
    (re.compile(_START + r"(sheetfold/" + _PATH_CHARS + ")"), "src"),
    (re.compile(r"`((?!(?:" + "|".join(re.escape(t) for t in TOP) + r"|sheetfold)/)"
                r"[\w/\-]+/[\w\-]+\.py)`"), "package"),
    (re.compile(r"\]\((?![a-zA-Z][\w+.-]*:)([^)#\s]+)(?:#[^)]*)?\)"), "doc"),
    (re.compile(_START + r"((?:\.\./)+" + _PATH_CHARS + ")"), "doc"),
]
PLACEHOLDER = re.compile(r"<[^>]*>|\{[^}]*\}|\b[A-Z][A-Z_]+\b")


def doc_files() -> list[Path]:
    return [ROOT / "README.md", ROOT / "REPRODUCTION.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _problem(path: str, base: Path, root: Path) -> str | None:
    """Why ``path`` (as written, relative to ``base``) is broken, or None."""
    path = path.rstrip(".,;:")
    parts = path.split("/")
    # a placeholder part: check the literal folders before it
    for i, part in enumerate(parts):
        if PLACEHOLDER.search(part):
            parts = parts[:i]
            break
    target = (base / "/".join(parts)).resolve()
    if not target.is_relative_to(root.resolve()):
        return "points outside the repository"
    if any(c in "".join(parts) for c in "*?["):
        if not list(base.glob("/".join(parts))):
            return "matches no file"
        return None
    if not target.exists():
        return "does not exist"
    return None


def broken_paths(doc: Path, root: Path = ROOT) -> list[str]:
    """``'FILE:LINE: PATH (why)'`` for every path in ``doc`` that breaks the rules above."""
    bases = {"root": root, "src": root / "src", "package": root / "src" / "sheetfold",
             "doc": doc.parent}
    out = []
    fenced = False
    for n, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        for pattern, base in RULES:
            if fenced and pattern is RULES[-1][0]:
                continue
            for m in pattern.finditer(line):
                why = _problem(m.group(1), bases[base], root)
                if why:
                    out.append(f"{doc.relative_to(root)}:{n}: {m.group(1)} ({why})")
    return out


@pytest.mark.parametrize("doc", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_path_a_doc_mentions_exists(doc):
    assert broken_paths(doc) == []


def test_the_path_check_finds_broken_paths(tmp_path):
    # the rules themselves, on a made-up repository: each broken kind is reported, the
    # excepted kinds are not
    (tmp_path / "docs").mkdir()
    (tmp_path / "src" / "sheetfold" / "forces").mkdir(parents=True)
    (tmp_path / "src" / "sheetfold" / "forces" / "axial.py").write_text("")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "a.json").write_text("{}")
    doc = tmp_path / "docs" / "x.md"
    doc.write_text("\n".join([
        "fine: `src/sheetfold/forces/axial.py`, `forces/axial.py`, sheetfold/forces/,",
        "fine: results/*.json, results/NAME.png, runs/anything, DIR/cases/<id>/, [a](../results/a.json)",
        "fine: [web](https://example.org/x), [anchor](#top)",
        "broken: src/sheetfold/gone.py, `forces/gone.py`, examples/none.toml,",
        "broken: [b](missing.png), ../../shared/reference/NOTES.md, bench/*.csv",
        "```toml",
        'base = "../elsewhere.toml"  # relative to the example file: not checked',
        "```",
    ]))
    found = broken_paths(doc, tmp_path)
    assert found == [
        "docs/x.md:4: src/sheetfold/gone.py (does not exist)",
        "docs/x.md:4: examples/none.toml (does not exist)",
        "docs/x.md:4: forces/gone.py (does not exist)",
        "docs/x.md:5: bench/*.csv (matches no file)",
        "docs/x.md:5: missing.png (does not exist)",
        "docs/x.md:5: ../../shared/reference/NOTES.md (points outside the repository)",
    ]


# -- every reference points inside the repository -----------------------------------------

#: Files still naming the old out-of-repository reading notes; studies/reproduce.py is being
#: split in another branch, so its two comments are changed when that lands (see the report).
PENDING_NOTES_REFERENCES: set[str] = set()


def test_no_reference_to_the_out_of_repository_notes():
    # NOTES.md lived in ../shared/reference/, which a user of the package does not have; the
    # project's own account is docs/paper-notes.md
    assert (ROOT / "docs" / "paper-notes.md").is_file()
    offenders = []
    for folder in ("docs", "examples", "src", "tests", "scripts", "bench"):
        for path in sorted((ROOT / folder).rglob("*")):
            if not path.is_file() or path.suffix not in {".md", ".py", ".toml", ".sh"}:
                continue
            rel = str(path.relative_to(ROOT))
            if rel == "tests/test_docs.py" or rel in PENDING_NOTES_REFERENCES:
                continue
            text = path.read_text(encoding="utf-8")
            if "NOTES.md" in text or "shared/reference" in text:
                offenders.append(rel)
    for name in ("README.md", "REPRODUCTION.md"):
        text = (ROOT / name).read_text(encoding="utf-8")
        if "NOTES.md" in text or "shared/reference" in text:
            offenders.append(name)
    assert offenders == []


# -- stale texts ---------------------------------------------------------------------------

def _marked_defaults(text: str) -> dict[str, list[str]]:
    """Values docs/model.md marks as a default (`` `value` (default ``), each credited to the
    option key (`` `feed_boundary` ``) mentioned last before it."""
    keys = re.compile(r"`(" + "|".join(OPTION_CHOICES) + r")`")
    out: dict[str, list[str]] = {k: [] for k in OPTION_CHOICES}
    for m in re.finditer(r"`(\w+)`\s+\((?:the )?default", text):
        before = list(keys.finditer(text, 0, m.start()))
        if before:
            out[before[-1].group(1)].append(m.group(1))
    return out


def test_model_md_marks_each_options_real_default():
    marked = _marked_defaults((ROOT / "docs" / "model.md").read_text(encoding="utf-8"))
    assert marked == {k: [v[2]] for k, v in OPTION_CHOICES.items()}


def test_reproduce_help_names_the_studies_method():
    from sheetfold.studies import reproduce

    parser = argparse.ArgumentParser()
    reproduce.register(parser.add_subparsers())
    sub = parser._subparsers._group_actions[0].choices["reproduce"]
    method = next(a for a in sub._actions if "--method" in a.option_strings)
    assert reproduce.STUDY_METHOD in method.help
    assert "fast" not in method.help
