"""The import graph of the project follows its floors (docs/architecture.md).

Every import statement of every module (function-local ones included, those
under ``if TYPE_CHECKING:`` left out) is read with ``ast``, not executed:

- no circle among the project's modules;
- nothing imports a floor above its own: ``scenes`` < ``localmodel``, ``reference``
  (and ``glsl``) < lightcheck's core < ``lightcheck.report`` < ``lightcheck.cli`` and
  the pytest plugin; ``localmodel`` and ``reference`` never import each other;
- nothing outside ``tests/`` imports a module of ``tests/``.

The floors are read from folders (:data:`FLOORS`), floor 2 being four folders in order
(``lightcheck/plumbing`` < ``figures`` < ``store`` < ``runs``); ``testkit/`` (test support, not
installed) is above every installed floor.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

#: one worker parses every file (graph()), not each of xdist's
pytestmark = pytest.mark.xdist_group("test_architecture")

ROOT = Path(__file__).resolve().parent.parent

#: repository folder -> the installed package name (pyproject's package-dir); ``testkit`` is the
#: test support that is not installed (it may import lightcheck, never the other way round)
PACKAGES = {
    "lightcheck": "lightcheck",
    "scenes": "lightcheck.scenes",
    "localmodel": "lightcheck.localmodel",
    "reference": "lightcheck.reference",
    "glsl": "lightcheck.glsl",
    "testkit": "testkit",
}

#: The floors, by folder (docs/architecture.md, "The floors"): a module's floor is that of the
#: deepest folder here that holds it. Floor 2 is four folders, each above the one before.
FLOORS = {
    "scenes": 0,
    "localmodel": 1,
    "reference": 1,
    "glsl": 1,
    "lightcheck/plumbing": 2.0,
    "lightcheck/figures": 2.1,
    "lightcheck/store": 2.2,
    "lightcheck/runs": 2.3,
    "lightcheck/report": 3,
    "lightcheck/cli": 4,
    "lightcheck/lab": 4,
    "lightcheck/pytest_plugin": 4,
    "lightcheck": 4,  # its own files are the front doors: api, entry, __init__ (the API), __main__
    "testkit": 5,
}

#: the renderers: none of them may import another
RENDERERS = ("lightcheck.localmodel", "lightcheck.reference", "lightcheck.glsl")


def modules() -> dict[str, Path]:
    """Every module of the packages: dotted name -> file."""
    out = {}
    for folder, package in PACKAGES.items():
        base = ROOT / folder
        for path in sorted(base.rglob("*.py")):
            rel = path.relative_to(base).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([package, *parts])] = path
    return out


MODULES = modules()


def inside(name: str, *packages: str) -> bool:
    """``name`` is one of ``packages`` or a module below one."""
    return any(name == p or name.startswith(p + ".") for p in packages)


def renderer_of(name: str) -> str | None:
    return next((r for r in RENDERERS if inside(name, r)), None)


def folder_of(name: str, path: Path | None = None) -> str:
    """The deepest folder of :data:`FLOORS` that holds module ``name`` (at ``path``)."""
    path = (path or MODULES[name]).resolve()
    held = [f for f in FLOORS if (ROOT / f).resolve() in path.parents]
    assert held, f"{name} ({path}) is in no folder of FLOORS"
    return max(held, key=lambda f: len(Path(f).parts))


def floor(name: str, path: Path | None = None) -> float:
    """0 scenes, 1 the renderers, 2 lightcheck's comparing folders (plumbing < figures < store <
    runs), 3 the report, 4 the front doors (the CLI, the lab, the plugin, the Python API), 5 testkit."""
    if path is None and name not in MODULES:  # a module of a folder, not written yet
        package = next(p for p in sorted(PACKAGES.values(), key=len, reverse=True) if inside(name, p))
        folder = next(f for f, p in PACKAGES.items() if p == package)
        path = ROOT / folder / Path(*name.split(".")[len(package.split(".")) :]).with_suffix(".py")
    return FLOORS[folder_of(name, path)]


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                lines.update(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return lines


def imports_of(name: str, path: Path, known=MODULES) -> set[str]:
    """The project modules ``name`` (at ``path``) imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_lines(tree)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:  # ``import a.b.c`` -> the deepest known module
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


@functools.cache
def graph() -> dict[str, set[str]]:
    """Every module -> the project modules it imports: every file parsed once, when a test
    first asks (not at collection, which each xdist worker runs)."""
    return {name: imports_of(name, path) for name, path in MODULES.items()}


def test_the_walk_sees_the_packages():
    assert {
        "lightcheck.store.result",
        "lightcheck.cli",
        "lightcheck.scenes.schema",
        "lightcheck.localmodel.renderer",
        "lightcheck.reference.renderer",
    } <= set(MODULES)
    assert "lightcheck.store.result" in graph()["lightcheck.runs.compare"]
    assert (
        "lightcheck.scenes" in graph()["lightcheck.localmodel.renderer"]
        or "lightcheck.scenes.stage" in graph()["lightcheck.localmodel.renderer"]
    )


def test_no_import_circle():
    state: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(graph()[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt) :] + [nxt]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for name in sorted(graph()):
        if name not in state:
            visit(name, [name])


def test_nothing_imports_upward():
    upward = [
        f"{a} (floor {floor(a)}) imports {b} (floor {floor(b)})"
        for a, targets in graph().items()
        for b in targets
        if floor(b) > floor(a)
    ]
    assert not upward, "\n".join(upward)


def test_the_renderers_do_not_import_each_other():
    crossing = [
        f"{a} imports {b}"
        for a, targets in graph().items()
        for b in targets
        if renderer_of(a) and renderer_of(b) and renderer_of(a) != renderer_of(b)
    ]
    assert not crossing, "\n".join(crossing)


def test_nothing_outside_tests_imports_tests():
    test_modules = {p.stem for p in (ROOT / "tests").glob("*.py")} - {"conftest"}
    offenders = []
    files = [*MODULES.values(), *(ROOT / "scripts").glob("*.py"), *(ROOT / "benchmarks").glob("*.py")]
    for path in files:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and not node.level
                else []
            )
            offenders += [
                f"{path.relative_to(ROOT)} imports {n}"
                for n in names
                if n.split(".")[0] in test_modules | {"tests"}
            ]
        for node in ast.walk(tree):  # sys.path.insert(0, ".../tests") and the like
            if (
                isinstance(node, ast.Call)
                and ast.unparse(node.func).startswith("sys.path.")
                and "tests" in ast.unparse(node)
            ):
                offenders.append(f"{path.relative_to(ROOT)} puts tests/ on sys.path")
    assert not offenders, "\n".join(offenders)


def test_the_checker_catches_an_upward_import(tmp_path):
    """The walk is not vacuous: an upward import in a module is seen as one, between floors and
    between the folders of floor 2 (read from the folders, not from module names)."""
    fake = tmp_path / "bad.py"
    fake.write_text("from lightcheck.report import build\nfrom ..runs import compare\n")
    found = imports_of("lightcheck.store.bad", fake)
    assert {"lightcheck.report", "lightcheck.runs.compare"} <= found
    bad = ROOT / "lightcheck" / "store" / "bad.py"  # where the fake would live
    assert floor("lightcheck.report") > floor("lightcheck.store.bad", bad)
    assert floor("lightcheck.runs.compare") > floor("lightcheck.store.bad", bad)
    assert (
        floor("lightcheck.figures.metrics")
        < floor("lightcheck.store.result")
        < floor("lightcheck.runs.compare")
    )
    assert floor("lightcheck.glsl.renderer") == 1 and floor("testkit.glsl_agreement") > floor(
        "lightcheck.api"
    )


def test_every_folder_has_a_floor():
    """A new folder of lightcheck gets its floor here; a new module goes into a folder (the
    package's own files are the front doors)."""
    folders = {str(p.parent.relative_to(ROOT)) for p in (ROOT / "lightcheck").glob("*/__init__.py")}
    assert folders <= set(FLOORS), f"folders without a floor: {sorted(folders - set(FLOORS))}"
    own = {p.stem for p in (ROOT / "lightcheck").glob("*.py")}
    assert own == {"__init__", "__main__", "api", "entry"}, f"modules outside a folder: {sorted(own)}"


def test_the_public_aliases_are_the_modules():
    """``lightcheck.result`` ... (``lightcheck.MOVED``) are the modules of the folders, one object
    each; nothing of the packages, scripts or benchmarks imports them by the alias."""
    import importlib

    import lightcheck

    for name, folder in lightcheck.MOVED.items():
        assert f"lightcheck.{folder}.{name}" in MODULES and f"lightcheck.{name}" not in MODULES
        assert importlib.import_module(f"lightcheck.{name}") is importlib.import_module(
            f"lightcheck.{folder}.{name}"
        )
    assert importlib.import_module("lightcheck.ablate.switches") is importlib.import_module(
        "lightcheck.runs.ablate.switches"
    )
    aliases = {f"lightcheck.{n}" for n in lightcheck.MOVED}
    files = [
        *MODULES.items(),
        *((p.stem, p) for d in ("scripts", "benchmarks") for p in (ROOT / d).glob("*.py")),
    ]
    offenders = [
        f"{path.relative_to(ROOT)} imports {target} (use lightcheck.{lightcheck.MOVED[target.split('.')[1]]}"
        f".{target.split('.', 1)[1]})"
        for name, path in files
        for target in imports_of(name, path, known=MODULES.keys() | aliases)
        if inside(target, *aliases)
    ]
    assert not offenders, "\n".join(offenders)
