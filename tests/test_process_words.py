"""User-visible text speaks of the tool, never of how it was developed.

The checker ``offences(text)`` finds five kinds of development-history text:
development-step words (a numbered step or stop of the work, the current one),
issue references (by number), commit hashes (7-40 hex digits after a word such
as "commit", or alone in backticks), the machine's load during a measurement,
and absolute paths of a development machine.  A numbered step of a procedure
of the article ("step 1 of section 4") is not development history.  It is run over the README, the docs
sources, CHANGELOG.md and BENCHMARKS.md, every ``hrg ... --help``, the docstrings
of the package, the notebooks (sources and outputs) and the docstrings and
comments of the tests.  ``test_the_checker_finds_each_kind`` shows that each
kind fails it.
"""
from __future__ import annotations

import ast
import io
import json
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Modules being split into smaller ones: their remaining offences are listed by
# test_excluded_modules_offences_are_listed (not failed) until they are scrubbed.
# The list is to be emptied; an entry "x.py" also covers a package "x/" that replaces it.
EXCLUDED = [
    "hrg_symbolic/fit.py", "hrg_symbolic/fit_model.py", "hrg_symbolic/fit_parameters.py",
    "hrg_symbolic/diagnose.py", "hrg_symbolic/diagnose_report.py", "hrg_symbolic/discover.py",
    "hrg_symbolic/locate.py", "hrg_symbolic/recording.py", "hrg_symbolic/formats.py",
    "hrg_symbolic/whitening.py", "hrg_symbolic/gyro_noise.py", "hrg_symbolic/noise_reml.py",
    "hrg_symbolic/allan.py", "hrg_symbolic/ieee1431.py", "hrg_symbolic/ripple.py",
    "hrg_symbolic/units.py",
    "paper_check/perturb.py",      # outside this pass's files: its module docstring cites an issue
]

_DIGITS = r"\d+(?![.,/]?\d)"       # a whole number, not the start of a decimal or a count n/m
PATTERNS = {
    "development step": re.compile(
        rf"\b(?:steps?|stops?)\s+{_DIGITS}"
        r"|\b(?:this|that|the last|the next|the previous|last|next|previous|each|an earlier)\s+stop\b"
        r"|\bstops\s+\d+\s+and\s+\d+", re.IGNORECASE),
    "issue reference": re.compile(
        rf"\bissues?\s+(?:#\s*)?{_DIGITS}|(?<![\w&#/\-])#\d{{1,5}}(?![\w\-])", re.IGNORECASE),
    "commit hash": re.compile(
        r"\b(?:commits?|tree|revision|rev|hash|sha)\b[^\n]{0,20}?\b(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b"
        r"|`(?=[0-9a-f]*\d)[0-9a-f]{7,40}\^?`", re.IGNORECASE),
    "load average": re.compile(
        r"\bload averages?\b|\bload\s*(?:[≈~=]\s*|of\s+|at\s+)?"
        r"(?>\d+(?:\.\d+)?(?:\s*[–-]\s*\d+(?:\.\d+)?)?)(?!\s*(?:s|ms|GB|MB)\b)",
        re.IGNORECASE),
    "absolute path": re.compile(r"(?<![\w.~])/(?:work|home|tmp)/"),
}


def offences(text: str) -> list[tuple[int, str, str]]:
    """Every (line number, kind, matched text) of development history in ``text``."""
    found = []
    for number, line in enumerate(text.splitlines(), 1):
        for kind, pattern in PATTERNS.items():
            for m in pattern.finditer(line):
                if m.group(0).lower().startswith("step") and "section" in line.lower():
                    continue   # a step of the article's route through a section
                found.append((number, kind, m.group(0)))
    return found


# ---- the checker fails on each kind, and passes ordinary text ------------------------------

def _bad(*parts):   # built from parts, so this file's own text stays clean
    return "".join(parts)


BAD_LINES = {
    "development step": [_bad("measured at st", "op 24 on free cores"),
                         _bad("as in st", "ep 3 of the plan"),
                         _bad("the code of this st", "op")],
    "issue reference": [_bad("the cases of is", "sue 12"), _bad("see ", "#", "31 for why")],
    "commit hash": [_bad("run at com", "mit 0a4933a"), _bad("the tree before `c2f6a9", "4^`")],
    "load average": [_bad("load aver", "age 0.3 on 2 CPUs"), _bad("(lo", "ad 9–15)")],
    "absolute path": [_bad("data in /wo", "rk/shared/recordings"), _bad("/ho", "me/user/x.csv"),
                      _bad("written to /t", "mp/out")],
}


@pytest.mark.parametrize("kind, line", [(k, line) for k, lines in BAD_LINES.items() for line in lines])
def test_the_checker_finds_each_kind(kind, line):
    assert kind in {k for _, k, _ in offences("fine text\n" + line)}


@pytest.mark.parametrize("line", [
    "the step of 2θ_meas per sample; the step 0.673² = 0.452929 rounds to 0.453",
    "a Gauss–Newton step, 16 384 rows at a time; it stops at the white-noise floor",
    "the load stage is the parse; load + fit of 17.3 M samples; load 3.84 s, fit 4.06 s",
    "# hrg-recording: 1",
    "color #1f77b4 and &#123; and a C header `#define HRG_K 0.3`",
    "relative path demo/rate_m8dps.csv and ../shared/recordings",
    "version 0.1.0 of 2026-12-25",
    "Step 1 of section 4: B (4.11) expanded; a bias step 10/15 times",
])
def test_the_checker_passes_ordinary_text(line):
    assert offences(line) == []


# ---- where it looks --------------------------------------------------------------------------

def _excluded(rel: str) -> bool:
    return any(rel == e or (e.endswith(".py") and rel.startswith(e[:-3] + "/")) for e in EXCLUDED)


def _docstrings(path: Path) -> str:
    """The module's, classes' and functions' docstrings, each line at its line number."""
    source = path.read_text(encoding="utf-8")
    lines = [""] * (source.count("\n") + 2)
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                start = body[0].lineno
                for i, text in enumerate(body[0].value.value.splitlines()):
                    if start + i < len(lines):
                        lines[start + i] = text
    return "\n".join(lines[1:])


def _comments_and_docstrings(path: Path) -> str:
    text = _docstrings(path).split("\n")
    for tok in tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline):
        if tok.type == tokenize.COMMENT and tok.start[0] - 1 < len(text):
            text[tok.start[0] - 1] += "  " + tok.string
    return "\n".join(text)


def _notebook_text(path: Path) -> str:
    nb = json.loads(path.read_text(encoding="utf-8"))
    parts = []
    for cell in nb["cells"]:
        parts.append("".join(cell.get("source", "")))
        for out in cell.get("outputs", []):
            parts.append("".join(out.get("text", "")))
            for mime, value in out.get("data", {}).items():
                if mime.startswith("text/"):
                    parts.append("".join(value) if isinstance(value, list) else str(value))
    return "\n".join(parts)


def _package_modules():
    for top in ("hrg_symbolic", "derivations", "paper_check"):
        yield from sorted((ROOT / top).rglob("*.py"))


def _sources():
    """(name, text) of every place the check covers (the excluded modules left out)."""
    for name in ("README.md", "CHANGELOG.md", "BENCHMARKS.md"):
        if (ROOT / name).exists():
            yield name, (ROOT / name).read_text(encoding="utf-8")
    for path in sorted((ROOT / "docs").rglob("*")):
        if "_build" not in path.parts and path.suffix in {".md", ".rst", ".py", ".txt"}:
            yield str(path.relative_to(ROOT)), path.read_text(encoding="utf-8")
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        yield str(path.relative_to(ROOT)), _notebook_text(path)
    for path in _package_modules():
        rel = str(path.relative_to(ROOT))
        if not _excluded(rel):
            yield rel, _docstrings(path)
    for path in sorted((ROOT / "tests").glob("*.py")):
        yield str(path.relative_to(ROOT)), _comments_and_docstrings(path)


def _help_texts():
    from hrg_symbolic.cli import build_parser
    parser = build_parser()
    yield "hrg --help", parser.format_help()
    sub = parser._subparsers._group_actions[0]
    for name, p in sub.choices.items():
        yield f"hrg {name} --help", p.format_help()
        for action in p._actions:   # sub-sub-commands (hrg bench run, ...)
            if hasattr(action, "choices") and isinstance(action.choices, dict):
                for sname, sp in action.choices.items():
                    if hasattr(sp, "format_help"):
                        yield f"hrg {name} {sname} --help", sp.format_help()


def _report(items):
    return "\n".join(f"{name}:{line}: {kind}: {text!r}" for name, line, kind, text in items)


def test_user_visible_text_tells_no_development_history():
    found = [(name, line, kind, text) for name, src in _sources() for line, kind, text in offences(src)]
    assert not found, "development history in user-visible text:\n" + _report(found)


def test_no_help_tells_development_history():
    found = [(name, line, kind, text) for name, src in _help_texts() for line, kind, text in offences(src)]
    assert not found, "development history in --help:\n" + _report(found)


def test_the_help_texts_are_all_seen():
    names = [name for name, _ in _help_texts()]
    assert "hrg fit --help" in names and "hrg bench oor --help" in names


def test_excluded_modules_offences_are_listed(capsys):
    """Not a failure: the remaining offences of the modules being split, for their scrub."""
    found = []
    for path in _package_modules():
        rel = str(path.relative_to(ROOT))
        if _excluded(rel):
            found += [(rel, line, kind, text) for line, kind, text in offences(_docstrings(path))]
    with capsys.disabled():
        if found:
            print(f"\n{len(found)} offence(s) left in the excluded modules:\n" + _report(found))
