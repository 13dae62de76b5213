"""The package's layering: the import-linter contracts of pyproject.toml, and no import cycles.

Both count every import, function-local ones included (a function-local import is still a
dependency, and a cycle through one is still a cycle). Each check is also run on a small package
built here that breaks it, so a check that could not fail would show.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

import mlrt_design

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(mlrt_design.__file__).resolve().parent  # the package the suite tests
CONTRACTS = (
    "layers: cli > report > calibration | robustness | export > measured > sim > design > dynamics > magnetics > "
    "config | study",
    "plotting is a leaf: it imports no domain package",
    "the base helpers import no layer and no figure",
)


def _lint(config: Path, capsys) -> tuple[int, str]:
    """Run import-linter on `config` (without its cache): (exit code, output)."""
    from importlinter.cli import lint_imports

    code = lint_imports(config_filename=str(config), no_cache=True, no_logo=True)
    out = capsys.readouterr().out
    return code, " ".join(out.split())  # rich wraps long contract names: compare word by word


def test_the_import_contracts_are_kept(capsys):
    """On the package the suite imports (import-linter finds it as `import mlrt_design` does)."""
    pytest.importorskip("importlinter")
    code, out = _lint(ROOT / "pyproject.toml", capsys)
    assert code == 0, out
    for name in CONTRACTS:
        assert f"{name} KEPT" in out
    assert "3 kept, 0 broken" in out


def _write_package(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))


def test_a_function_local_import_breaks_a_contract(tmp_path, capsys, monkeypatch):
    pytest.importorskip("importlinter")
    _write_package(
        tmp_path,
        {
            "leafpkg/__init__.py": "",
            "leafpkg/sim/__init__.py": "VALUE = 1\n",
            "leafpkg/plotting/__init__.py": "",
            "leafpkg/plotting/figure.py": """
                def draw():
                    from leafpkg.sim import VALUE

                    return VALUE
            """,
            "setup.cfg": """
                [importlinter]
                root_package = leafpkg

                [importlinter:contract:leaf]
                name = plotting imports no domain package
                type = forbidden
                source_modules = leafpkg.plotting
                forbidden_modules = leafpkg.sim
            """,
        },
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    code, out = _lint(tmp_path / "setup.cfg", capsys)
    assert code == 1
    assert "plotting imports no domain package BROKEN" in out
    assert "leafpkg.plotting.figure -> leafpkg.sim" in out


# -- import cycles between modules ---------------------------------------------------------------
def _modules(package: Path) -> dict[str, Path]:
    """Dotted name → file of every module of `package` (a package's own name for its __init__)."""
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(package.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _base(node: ast.ImportFrom, here: str, is_package: bool) -> str:
    """The module a ``from … import`` statement in module `here` imports from (relative resolved)."""
    if not node.level:
        return node.module or ""
    anchor = here.split(".") if is_package else here.split(".")[:-1]
    anchor = anchor[: len(anchor) - (node.level - 1)]
    return ".".join([*anchor, node.module] if node.module else anchor)


def _statements(tree: ast.AST):
    """Every statement of `tree` at any depth (an import is a statement: expressions are skipped)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            todo.extend(getattr(node, field, ()))


def _imported(tree: ast.AST, here: str) -> list[tuple[str, str | None]]:
    """(module, name or None) of every import in module `here`, at any depth."""
    out = []
    for node in _statements(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            out += [(_base(node, here, False), a.name) for a in node.names]
    return out


def import_graph(package: Path) -> dict[str, set[str]]:
    """Module → the modules it imports, function-local imports included.

    ``from pkg import name`` is an edge to the submodule ``pkg.name`` when there is one, else to
    the module that defines `name` when pkg's ``__init__`` re-exports it; a package's own
    ``__init__`` adds no edges of its own, so re-exports do not make cycles.
    """
    modules = _modules(package)
    packages = {m for m, p in modules.items() if p.name == "__init__.py"}
    trees = {m: ast.parse(p.read_text(encoding="utf-8")) for m, p in modules.items()}
    reexports = {  # package → {name: (module, name there)} of its module-level `from … import`s
        pkg: {
            a.asname or a.name: (_base(node, pkg, True), a.name)
            for node in trees[pkg].body
            if isinstance(node, ast.ImportFrom)
            for a in node.names
        }
        for pkg in packages
    }

    def resolve(module: str, name: str | None, seen=()) -> str | None:
        if name is not None and f"{module}.{name}" in modules:
            return resolve(f"{module}.{name}", None)
        if module in packages:
            if name is None or name not in reexports[module] or (module, name) in seen:
                return None
            source, original = reexports[module][name]
            return resolve(source, original, (*seen, (module, name)))
        return module if module in modules else None

    graph = {}
    for m in modules:
        if m in packages:
            continue
        targets = {resolve(mod, name) for mod, name in _imported(trees[m], m)}
        graph[m] = {t for t in targets if t is not None and t != m}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, successors = work[-1]
            for w in successors:
                if w not in graph:
                    continue
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def test_no_import_cycles_between_the_modules():
    graph = import_graph(PACKAGE)
    assert len(graph) > 100  # every module was read
    # the edges the checker must see: a function-local import and one through a re-export
    assert "mlrt_design.plotting.simulation" in graph["mlrt_design.sim.results"]
    assert (
        "mlrt_design.design.checks" in graph["mlrt_design.robustness.sweep"]
    )  # `from design import run_checks`
    found = cycles(graph)
    assert found == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_the_cycle_check_sees_a_cycle_through_function_local_imports(tmp_path):
    _write_package(
        tmp_path,
        {
            "cyc/__init__.py": "from cyc.a import f\n",
            "cyc/a.py": "def f():\n    from cyc.b import g\n\n    return g()\n",
            "cyc/b.py": "def g():\n    from cyc import f\n\n    return f\n",
            "cyc/c.py": "from cyc import a\n",
        },
    )
    graph = import_graph(tmp_path / "cyc")
    assert graph == {"cyc.a": {"cyc.b"}, "cyc.b": {"cyc.a"}, "cyc.c": {"cyc.a"}}
    assert cycles(graph) == [["cyc.a", "cyc.b"]]
