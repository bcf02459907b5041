"""The layers of the package as a test: the import graph of ``hrg_symbolic`` (imports at
module level and inside functions, read with ``ast``) has no cycle and none of the
forbidden edges between the data-side packages."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "hrg_symbolic"

# (importer prefix, imported prefix, reason): an edge from a module under the first to one
# under the second is forbidden
FORBIDDEN = [
    ("hrg_symbolic.noise", "hrg_symbolic.fit", "noise never imports fit"),
    ("hrg_symbolic.noise", "hrg_symbolic.diagnose", "noise never imports diagnose"),
    ("hrg_symbolic.fit", "hrg_symbolic.diagnose", "fit never imports diagnose"),
    ("hrg_symbolic.recording", "hrg_symbolic.fit", "recordings never import fit"),
    ("hrg_symbolic.recording", "hrg_symbolic.diagnose", "recordings never import diagnose"),
]
# report, plot and document modules are leaves: they take a result and never drive the pipeline
LEAVES = ["hrg_symbolic.diagnose.report", "hrg_symbolic.diagnose.plots", "hrg_symbolic.diagnose.document",
          "hrg_symbolic.fit.report", "hrg_symbolic.plots"]
PIPELINE = "hrg_symbolic.diagnose.pipeline"
RULES = "hrg_symbolic.diagnose.rules"


def module_name(path: Path, root: Path = PACKAGE) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(node: ast.ImportFrom, current: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = current.split(".") if is_package else current.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the package modules it imports (at any depth of its code)."""
    files = {module_name(p, root): p for p in root.rglob("*.py")}
    top = root.name
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                candidates = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(node, name, is_package)
                # ``from x import y`` names module x.y if that is a module, else module x
                candidates = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in files else base
                              for alias in node.names]
            else:
                continue
            for candidate in candidates:
                parts = candidate.split(".")
                while parts and ".".join(parts) not in files:
                    parts.pop()
                if parts and parts[0] == top and ".".join(parts) != name:
                    targets.add(".".join(parts))
                    # importing a.b.c runs the package a.b's __init__ first: an edge to it
                    # too, unless it is the importer's own package (already running)
                    for k in range(2, len(parts)):
                        parent = ".".join(parts[:k])
                        if parent in files and not (name + ".").startswith(parent + "."):
                            targets.add(parent)
        if is_package and "pkgutil.iter_modules" in path.read_text():
            # a plug-in registry that imports every module of its folder at import
            targets |= {m for m in files if m.startswith(name + ".") and "." not in m[len(name) + 1:]}
        graph[name] = targets
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


def _under(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def forbidden_edges(graph: dict[str, set[str]]) -> list[str]:
    found = []
    for source, targets in sorted(graph.items()):
        for target in sorted(targets):
            for importer, imported, reason in FORBIDDEN:
                if _under(source, importer) and _under(target, imported):
                    found.append(f"{source} -> {target}: {reason}")
            if any(_under(source, leaf) for leaf in LEAVES) and _under(target, PIPELINE):
                found.append(f"{source} -> {target}: reports and plots never import the pipeline")
            if source == RULES:
                found.append(f"{source} -> {target}: the rules import nothing from the package")
    return found


def test_checker_finds_a_planted_cycle():
    graph = {"p.a": {"p.b"}, "p.b": {"p.c"}, "p.c": {"p.a"}, "p.d": {"p.a"}}
    assert find_cycles(graph) == [["p.a", "p.b", "p.c"]]
    assert find_cycles({"p.a": {"p.b"}, "p.b": set()}) == []


def _package(root, files):
    """A synthetic package ``pkg`` under root: {relative path: source}; its import graph."""
    for rel, text in {"__init__.py": "", **files}.items():
        path = root / "pkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return import_graph(root / "pkg")


def test_checker_reads_function_level_and_relative_imports(tmp_path):
    graph = _package(tmp_path, {"sub/__init__.py": "from .leaf import f\n",
                                "sub/leaf.py": "def f():\n    from ..top import g\n    return g\n",
                                "top.py": "from .sub import f\n\ndef g():\n    return f\n"})
    assert graph["pkg.sub.leaf"] == {"pkg.top"}
    assert graph["pkg.top"] == {"pkg.sub"}
    assert find_cycles(graph) == [["pkg.sub", "pkg.sub.leaf", "pkg.top"]]


def test_checker_sees_the_package_init_an_import_runs(tmp_path):
    """``from .sub.leaf import f`` runs pkg/sub/__init__.py first: a cycle through it counts."""
    graph = _package(tmp_path, {"sub/__init__.py": "from .leaf import f\nfrom ..plugin import p\n",
                                "sub/leaf.py": "def f():\n    return 1\n",
                                "plugin.py": "from .sub.leaf import f\n\np = f\n"})
    assert graph["pkg.plugin"] == {"pkg.sub.leaf", "pkg.sub"}
    assert find_cycles(graph) == [["pkg.plugin", "pkg.sub"]]


def test_checker_sees_a_plugin_registry(tmp_path):
    """A package __init__ that imports its folder's modules by ``pkgutil.iter_modules``."""
    graph = _package(tmp_path, {
        "plugins/__init__.py": "import pkgutil\n\nNAMES = [m.name for m in pkgutil.iter_modules(__path__)]\n",
        "plugins/one.py": "from ..core.model import f\n",
        "core/__init__.py": "from .model import f\nfrom .run import run\n",
        "core/model.py": "def f():\n    return 1\n",
        "core/run.py": "from ..plugins import NAMES\n\ndef run():\n    return NAMES\n"})
    assert graph["pkg.plugins"] == {"pkg.plugins.one"}          # no import statement says so
    assert find_cycles(graph) == [["pkg.core", "pkg.core.run", "pkg.plugins", "pkg.plugins.one"]]


def test_checker_flags_forbidden_edges():
    graph = {"hrg_symbolic.noise.reml": {"hrg_symbolic.fit.model"},
             "hrg_symbolic.diagnose.report": {"hrg_symbolic.diagnose.pipeline"},
             "hrg_symbolic.diagnose.rules": {"hrg_symbolic.units"}}
    assert len(forbidden_edges(graph)) == 3


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_no_import_cycles(graph):
    assert find_cycles(graph) == []


def test_no_forbidden_edges(graph):
    assert forbidden_edges(graph) == []
