"""The packages' layout: sim_worlds in five rooms with no import loop and no private name crossing a
module, and the old flat module names failing with the new one."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ROOMS = ("plan", "build", "render", "drive", "tours")


def _imports(pkg: str):
    """(module, imported module, names, at module level) for every ``from ... import`` in ``pkg`` that
    runs (not those for annotations only)."""
    for p in sorted((ROOT / pkg).rglob("*.py")):
        mod = ".".join(p.relative_to(ROOT).with_suffix("").parts)
        package = mod if p.name == "__init__.py" else mod.rpartition(".")[0]
        if p.name == "__init__.py":
            mod = mod.removesuffix(".__init__")
            package = mod
        tree = ast.parse(p.read_text())
        top = {id(n) for n in tree.body}
        typing_only = {  # imports under `if TYPE_CHECKING:` are for annotations and never run
            id(n)
            for block in ast.walk(tree)
            if isinstance(block, ast.If) and getattr(block.test, "id", None) == "TYPE_CHECKING"
            for n in ast.walk(block)
        }
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module != "__future__" and id(node) not in typing_only:
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                yield mod, target, [a.name for a in node.names], id(node) in top


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 and parts[1] in ROOMS else None


def test_sim_worlds_has_its_rooms():
    assert all((ROOT / "sim_worlds" / r / "__init__.py").is_file() for r in ROOMS)
    flat = {p.stem for p in (ROOT / "sim_worlds").glob("*.py")}
    assert flat == {"__init__", "__main__", "errors"}


@pytest.mark.parametrize("pkg", ["sim_worlds", "hdloc", "envs"])
def test_no_private_name_crosses_a_module(pkg):
    crossing = [
        f"{mod} imports {n} from {target}"
        for mod, target, names, _ in _imports(pkg)
        for n in names
        if n.startswith("_") and target.startswith(pkg)
    ]
    assert crossing == []


def test_the_rooms_import_without_a_loop():
    """Room A uses room B when a module of A imports one of B (at any depth of a function): the graph
    has no cycle, so each room can be read knowing only the rooms below it."""
    uses: dict[str, set[str]] = {r: set() for r in ROOMS}
    for mod, target, _, _ in _imports("sim_worlds"):
        a, b = _room(mod), _room(target)
        if a and b and a != b:
            uses[a].add(b)
    seen, done = set(), []

    def visit(r, path):
        assert r not in path, f"an import loop between rooms: {' -> '.join([*path, r])}"
        if r in seen:
            return
        seen.add(r)
        for b in sorted(uses[r]):
            visit(b, [*path, r])
        done.append(r)

    for r in ROOMS:
        visit(r, [])
    assert uses["plan"] == set()  # the plans are numpy only: they use no other room


@pytest.mark.parametrize("old", ["tour", "truth", "world", "tourfiles", "camera"])
def test_an_old_module_name_says_where_it_went(old):
    import sim_worlds

    with pytest.raises(ModuleNotFoundError) as caught:
        importlib.import_module(f"sim_worlds.{old}")
    assert str(caught.value) == f"sim_worlds.{old} moved to sim_worlds.{sim_worlds.MOVED[old]}"


def test_hdloc_modules_import_without_a_loop():
    """No module of hdloc imports, at any depth, one that imports it back (the model, its training,
    its file format and the streaming recogniser among them)."""
    graph: dict[str, set[str]] = {}
    for mod, target, names, _ in _imports("hdloc"):
        graph.setdefault(mod, set())
        for t in [target, *(f"{target}.{n}" for n in names)]:
            where = ROOT / t.replace(".", "/")
            if (
                t.startswith("hdloc")
                and t != mod
                and (where.with_suffix(".py").is_file() or (where / "__init__.py").is_file())
            ):
                graph[mod].add(t)
    loops = []
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                loops.append(" -> ".join([*path[path.index(t) :], t]) if t in path else f"{m} -> {t}")
            elif t not in state:
                visit(t, [*path, t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert loops == []


def test_the_library_never_reaches_the_simulator():
    """Only the studies room and the command line may import sim_worlds, envs or the studies: the
    library below works on any RGB frames."""
    above = ("hdloc.studies", "hdloc.cli", "hdloc.__main__")
    reach = []
    for p in sorted((ROOT / "hdloc").rglob("*.py")):
        mod = ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        if mod.startswith(above):
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            reach += [f"{mod} imports {n}" for n in names if n.split(".")[0] in ("sim_worlds", "envs")]
    for mod, target, _, _ in _imports("hdloc"):
        if not mod.startswith(above) and target.startswith(above):
            reach.append(f"{mod} imports {target}")
    assert reach == []


@pytest.mark.parametrize("old", ["hdloc.experiment", "hdloc.sweep", "hdloc.sweep.cells", "hdloc.evaluation.report"])
def test_a_moved_hdloc_module_says_where_it_went(old):
    import hdloc

    with pytest.raises(ModuleNotFoundError) as caught:
        importlib.import_module(old)
    head = next(o for o in hdloc.MOVED_MODULES if old == o or old.startswith(o + "."))
    assert str(caught.value) == f"{head} moved to {hdloc.MOVED_MODULES[head]}"  # the parent is imported first


def test_no_test_folder_shadows_a_package():
    """A folder ``tests/sim_worlds/`` is a namespace package that ``conftest.py``'s path entry puts
    before the installed one: ``import sim_worlds`` then found the tests (a clean clone's CI failed)."""
    folders = {p.name for p in (ROOT / "tests").iterdir() if p.is_dir()}
    assert folders.isdisjoint({"hdloc", "sim_worlds", "envs", "benchmarks"})
