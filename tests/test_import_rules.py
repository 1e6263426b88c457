"""The project's import graph runs one way (docs/architecture.md): a test that fails when an
import, at module level or inside a function, breaks a rule."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NUMERICS = ("worker.sph", "worker.models")
#: backend packages below the HTTP layer: the worker may import them
SERVICE_CORE = ("backend.settings", "backend.db", "backend.crud", "backend.ingest",
                "backend.specs", "backend.queue", "backend.auth", "backend.backup")


def _within(module: str, packages: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in packages)


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.extend((node.lineno, f"{node.module}.{a.name}") for a in node.names)
        elif isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
    return [(line, name) for line, name in out if name.split(".")[0] in ("backend", "worker")]


def _module(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def _forbidden(importer: str, imported: str) -> str | None:
    """Why ``importer`` may not import ``imported`` (None when it may)."""
    if _within(importer, ("worker.models",)) and not _within(imported, ("worker.models",)):
        return "worker.models is pure numerics: it imports nothing of the project outside itself"
    if _within(importer, ("worker.sph",)) and not _within(imported, NUMERICS):
        return "worker.sph is pure numerics: it imports only itself and worker.models (its fits)"
    if _within(imported, NUMERICS):
        return None
    if _within(importer, ("worker",)):
        if not _within(imported, ("worker",) + SERVICE_CORE):
            return "the worker imports the database layer and the numerics, never the API"
        return None
    if _within(importer, SERVICE_CORE):
        if _within(imported, ("backend.api", "backend.main", "worker")):
            return "the service core (settings, db, crud, ingest, specs, queue) is below the API " \
                   "and submits to the worker by task name only (backend.queue)"
        return None
    if _within(importer, ("backend",)) and _within(imported, ("worker",)):
        return "the backend submits tasks by name (backend.queue), never imports the worker"
    return None


def violations() -> list[str]:
    found = []
    for path in sorted([*ROOT.glob("backend/**/*.py"), *ROOT.glob("worker/**/*.py")]):
        importer = _module(path)
        for line, imported in _imports(path):
            why = _forbidden(importer, imported)
            if why:
                found.append(f"{path.relative_to(ROOT)}:{line} imports {imported}: {why}")
    return found


def test_imports_follow_the_layers() -> None:
    assert violations() == []


@pytest.mark.parametrize(("importer", "imported"), [
    ("worker.sph.integrator", "backend.settings"),
    ("worker.models.fitting", "worker.sph.config"),
    ("worker.sph.postprocess", "backend.specs.fits"),
    ("worker.tasks", "backend.api.schemas.fits"),
    ("backend.crud.jobs", "worker.celery_app"),
    ("backend.api.routes.health", "worker.tasks"),
    ("backend.specs.simulations", "backend.api.schemas.common"),
])
def test_the_rules_catch_a_wrong_import(importer: str, imported: str) -> None:
    assert _forbidden(importer, imported)


@pytest.mark.parametrize(("importer", "imported"), [
    ("worker.sph.integrator", "worker.sph.kernel"),
    ("worker.sph.postprocess", "worker.models.fitting"),
    ("worker.tasks", "backend.crud.jobs"),
    ("worker.tasks", "worker.models"),
    ("backend.api.routes.fits", "worker.models"),
    ("backend.specs.simulations", "worker.sph.config"),
    ("backend.api.routes.health", "backend.queue"),
])
def test_the_rules_allow_the_layers(importer: str, imported: str) -> None:
    assert _forbidden(importer, imported) is None


def _package_graph(package: str) -> dict[str, set[str]]:
    """Module -> modules of ``package`` it imports (``from pkg import mod`` counts as mod)."""
    folder = ROOT / package.replace(".", "/")
    modules = {_module(p) for p in folder.glob("**/*.py")}
    graph: dict[str, set[str]] = {}
    for path in folder.glob("**/*.py"):
        targets = set()
        for _line, name in _imports(path):
            while name and name not in modules:
                name = name.rpartition(".")[0]
            if name and name != package:
                targets.add(name)
        graph[_module(path)] = targets - {_module(path)}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


@pytest.mark.parametrize("package", ["worker.models", "worker.sph"])
def test_no_import_cycles_inside_the_numerics(package: str) -> None:
    """Package ``__init__`` re-exports aside, modules import each other one way (no lazy
    imports to dodge a circle)."""
    graph = {m: {t for t in ts if t != package} for m, ts in _package_graph(package).items()
             if m != package}
    assert _cycle(graph) is None


def test_conditions_is_a_leaf() -> None:
    assert _package_graph("worker.models")["worker.models.conditions"] == set()
