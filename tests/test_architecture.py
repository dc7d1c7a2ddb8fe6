"""The import graph of the project follows its floors (docs/architecture.md).

Every import statement of every module (function-local ones included, those
under ``if TYPE_CHECKING:`` left out) is read with ``ast``, not executed:

- no circle among the project's modules;
- nothing imports a floor above its own: ``scenes`` < ``localmodel``, ``reference``
  (and ``glsl``) < lightcheck's core < ``lightcheck.report`` < ``lightcheck.cli`` and
  the pytest plugin; ``localmodel`` and ``reference`` never import each other;
- nothing outside ``tests/`` imports a module of ``tests/``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: repository folder -> the installed package name (pyproject's package-dir)
PACKAGES = {
    "lightcheck": "lightcheck",
    "scenes": "lightcheck.scenes",
    "localmodel": "lightcheck.localmodel",
    "reference": "lightcheck.reference",
    "glsl": "lightcheck.glsl",
}

#: the renderers: none of them may import another
RENDERERS = ("lightcheck.localmodel", "lightcheck.reference", "lightcheck.glsl")


def modules() -> dict[str, Path]:
    """Every module of the installed packages: dotted name -> file."""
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


def floor(name: str) -> int:
    """0 scenes, 1 the renderers, 2 lightcheck's core, 3 the report, 4 the front doors: the CLI, its
    entry points, the lab, the plugin and the Python API."""
    if inside(name, "lightcheck.scenes"):
        return 0
    if renderer_of(name):
        return 1
    if (
        inside(
            name,
            "lightcheck.cli",
            "lightcheck.lab",
            "lightcheck.pytest_plugin",
            "lightcheck.entry",
            "lightcheck.__main__",
            "lightcheck.api",
        )
        or name == "lightcheck"
    ):
        return 4  # the package itself exposes the API (lightcheck.load ...)
    if inside(name, "lightcheck.report"):
        return 3
    return 2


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


GRAPH = {name: imports_of(name, path) for name, path in MODULES.items()}


def test_the_walk_sees_the_packages():
    assert {
        "lightcheck.result",
        "lightcheck.cli",
        "lightcheck.scenes.schema",
        "lightcheck.localmodel.renderer",
        "lightcheck.reference.renderer",
    } <= set(MODULES)
    assert "lightcheck.result" in GRAPH["lightcheck.compare"]
    assert (
        "lightcheck.scenes" in GRAPH["lightcheck.localmodel.renderer"]
        or "lightcheck.scenes.stage" in GRAPH["lightcheck.localmodel.renderer"]
    )


def test_no_import_circle():
    state: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(node, stack):
        state[node] = 1
        for nxt in sorted(GRAPH[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt) :] + [nxt]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for name in sorted(GRAPH):
        if name not in state:
            visit(name, [name])


def test_nothing_imports_upward():
    upward = [
        f"{a} (floor {floor(a)}) imports {b} (floor {floor(b)})"
        for a, targets in GRAPH.items()
        for b in targets
        if floor(b) > floor(a)
    ]
    assert not upward, "\n".join(upward)


def test_the_renderers_do_not_import_each_other():
    crossing = [
        f"{a} imports {b}"
        for a, targets in GRAPH.items()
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
        if "sys.path" in path.read_text(encoding="utf-8") and '"tests"' in path.read_text(encoding="utf-8"):
            offenders.append(f"{path.relative_to(ROOT)} puts tests/ on sys.path")
    assert not offenders, "\n".join(offenders)


def test_the_checker_catches_an_upward_import(tmp_path):
    """The walk is not vacuous: an upward import in a module is seen as one."""
    fake = tmp_path / "bad.py"
    fake.write_text("from lightcheck.report import build\nfrom .. import result\n")
    found = imports_of("lightcheck.localmodel.bad", fake)
    assert "lightcheck.report" in found and floor("lightcheck.report") > floor("lightcheck.localmodel.bad")
    assert floor("lightcheck.glsl_agreement") == 2 and floor("lightcheck.glsl.renderer") == 1
