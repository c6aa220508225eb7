"""The layering rules of docs/architecture.md, checked on the source.

- No import cycle among fswlog's modules (``fswlog/`` and ``cli/``, installed as
  ``fswlog.cli``), counting imports inside functions too: a function-level import is
  for a heavy optional dependency, never to dodge a cycle.
- The library never imports click; only the command layer does.
- Tests mirror modules: ``fswlog/<pkg>/<mod>.py`` has ``tests/<pkg>/test_<mod>.py`` and
  ``cli/<cmd>.py`` has ``tests/cli/test_<cmd>.py``.
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.helpers import REPO

PACKAGES = {"fswlog": REPO / "fswlog", "fswlog.cli": REPO / "cli"}


def _modules() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for pkg, root in PACKAGES.items():
        for path in sorted(root.rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join([pkg, *parts])] = path
    return found


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[str]]:
    """module → the fswlog modules it imports (anywhere in the file)."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for mod, path in modules.items():
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text(), filename=str(path))
        typing_only = _type_checking_nodes(tree)
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if id(node) in typing_only:
                    continue
                base = _resolve(mod, is_package, node)
                targets = [f"{base}.{a.name}" for a in node.names] + [base]
            for t in targets:
                # the longest known module that the name refers to
                while t and t not in modules:
                    t = t.rpartition(".")[0]
                if t and t != mod and not mod.startswith(t + "."):
                    graph[mod].add(t)
    return graph


def _type_checking_nodes(tree: ast.Module) -> set[int]:
    """ids of the nodes inside ``if TYPE_CHECKING:`` blocks (imports for annotations)."""
    inside: set[int] = set()
    for node in ast.walk(tree):
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
                and node.test.id == "TYPE_CHECKING"):
            inside.update(id(child) for child in ast.walk(node))
    return inside


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_function_level_imports():
    graph = import_graph()
    assert "fswlog.dataset" in graph["fswlog"]  # fswlog.read imports it inside read()


def test_no_import_cycle():
    assert _cycles(import_graph()) == []


def test_a_cycle_would_be_found():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_library_never_imports_click():
    for mod, path in _modules().items():
        if mod.startswith("fswlog.cli"):
            continue
        tree = ast.parse(path.read_text())
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
                 for a in n.names}
        names |= {(n.module or "").split(".")[0] for n in ast.walk(tree)
                  if isinstance(n, ast.ImportFrom) and n.level == 0}
        assert "click" not in names, mod


#: cli/ modules that are not commands.
NOT_COMMANDS = {"__init__", "_common", "main"}


def missing_test_files() -> list[str]:
    """The mirrored test files that do not exist, relative to the repository."""
    want = []
    for path in sorted((REPO / "fswlog").rglob("*.py")):
        rel = path.relative_to(REPO / "fswlog")
        if rel.name != "__init__.py":
            want.append(Path("tests", *rel.parts[:-1], f"test_{rel.name}"))
    want += [Path("tests", "cli", f"test_{p.name}") for p in sorted((REPO / "cli").glob("*.py"))
             if p.stem not in NOT_COMMANDS]
    return [str(t) for t in want if not (REPO / t).is_file()]


def test_every_module_and_command_has_its_test_file():
    assert missing_test_files() == []


def test_a_missing_test_file_would_be_found(tmp_path, monkeypatch):
    import tests.test_architecture as me

    for d in ("fswlog/mcap", "cli", "tests/mcap"):
        (tmp_path / d).mkdir(parents=True)
    for f in ("fswlog/__init__.py", "fswlog/a.py", "fswlog/mcap/__init__.py",
              "fswlog/mcap/b.py", "cli/__init__.py", "cli/_common.py", "cli/main.py",
              "cli/c.py", "tests/mcap/test_b.py"):
        (tmp_path / f).write_text("")
    monkeypatch.setattr(me, "REPO", tmp_path)
    assert missing_test_files() == ["tests/test_a.py", "tests/cli/test_c.py"]
