"""One concept in one place: the channel phasor and the article's Π live in readout.py only,
and no module imports another's private (``_name``) names.

The library's code (docstrings and comments left out) is searched for a second
copy: a numeric default of Π, a second definition of the margin, the skewed
sine channel sin(. + eps) or the (4.7) amplitudes 1 ± gamma/2 written out.  The
arbitrary-precision engine (exact_error: mpmath and SymPy forms of the same
channels, by design) is the one exception.
"""
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LIBRARY = sorted((ROOT / "hrg_symbolic").rglob("*.py")) + [
    p for d in ("derivations", "paper_check") for p in sorted((ROOT / d).glob("*.py"))]
HOME = ROOT / "hrg_symbolic" / "readout.py"
EXACT_ENGINE = ROOT / "hrg_symbolic" / "exact_error.py"

COPIES = {
    "a numeric default of the article's Pi": re.compile(r"\b(Pi|margin)\s*=\s*0?\.1\b"),
    "a definition of the switching margin": re.compile(r"^\s*\w*SWITCH_MARGIN\s*=", re.M),
    "the skewed sine channel sin(phi + eps)": re.compile(r"\bsin\([^()]*\+\s*[\w.]*\beps\b"),
    "the (4.7) amplitudes 1 +/- gamma/2": re.compile(r"\b1\s*[+-]\s*[\w.]*\bgamma\s*/\s*2\b"),
}


def code_only(path: Path) -> str:
    """The file's code with strings and comments blanked out (names and operators kept)."""
    out = []
    tokens = tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline)
    for tok in tokens:
        if tok.type in (tokenize.STRING, tokenize.COMMENT) or tok.type == getattr(tokenize, "FSTRING_MIDDLE", -1):
            out.append(" ")
        elif tok.type in (tokenize.NEWLINE, tokenize.NL):
            out.append("\n")
        else:
            out.append(tok.string + " ")
    text = re.sub(r"[ \t]+", " ", "".join(out))
    return re.sub(r" ?([().]) ?", r"\1", text)


def copies_in(path: Path):
    text = code_only(path)
    return [what for what, pattern in COPIES.items() if pattern.search(text)]


def test_the_search_finds_a_planted_copy(tmp_path):
    planted = tmp_path / "planted.py"
    planted.write_text('"""sin(2 theta + eps) in prose is fine."""\n'
                       "def f(x, g, Pi=0.1):\n    return (1 + g.gamma / 2) * np.sin(2 * x + p.eps)\n")
    assert sorted(copies_in(planted)) == sorted([
        "a numeric default of the article's Pi", "the skewed sine channel sin(phi + eps)",
        "the (4.7) amplitudes 1 +/- gamma/2"])
    prose = tmp_path / "prose.py"
    prose.write_text('"""As = A1 sin(2 theta + eps) + c1, Pi = 0.1, a1 = 1 + gamma / 2."""\n# Pi=0.1\n')
    assert copies_in(prose) == []


def test_readout_is_the_home():
    assert set(copies_in(HOME)) >= {"a definition of the switching margin",
                                    "the skewed sine channel sin(phi + eps)",
                                    "the (4.7) amplitudes 1 +/- gamma/2"}


@pytest.mark.parametrize("path", [p for p in LIBRARY if p not in (HOME, EXACT_ENGINE)],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_no_second_copy(path):
    assert copies_in(path) == [], f"{path.relative_to(ROOT)}: import it from hrg_symbolic.readout"


def private_imports(path: Path):
    """``from m import _name`` and ``m._name`` (m an imported module) in a module's code."""
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    found, modules = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                modules.add(alias.asname or alias.name)
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    found.append(f"from {'.' * node.level}{node.module or ''} import {alias.name}")
        elif isinstance(node, ast.Import):
            modules.update((a.asname or a.name).split(".")[0] for a in node.names)
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in modules and node.attr.startswith("_")
                and not node.attr.startswith("__")):
            found.append(f"{node.value.id}.{node.attr}")
    return found


def test_private_import_search_finds_both_forms(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("from .series import _expr, HarmonicTable\nfrom . import bench\n"
                 "x = bench._jsonable(1)\nclass A:\n    def f(self):\n        return self._x\n")
    assert private_imports(f) == ["from .series import _expr", "bench._jsonable"]


@pytest.mark.parametrize("path", LIBRARY, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_imports_a_private_name(path):
    assert private_imports(path) == []
