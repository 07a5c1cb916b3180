"""The package's import graph: no cycle between modules and no import from a higher layer.

The layer order is written once, in :data:`stabtools.LAYERS`; this test walks every module's ``import`` and
``from ... import`` statements (including those inside functions, which are still dependencies) with ``ast``.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

import stabtools

ROOT = pathlib.Path(stabtools.__file__).parent


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for p in ROOT.rglob("*.py"):
        parts = ("stabtools",) + p.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


MODULES = _modules()


#: The one sanctioned upward edge: a result's ``plot`` method may import ``stabtools.plotting`` inside its body
#: (python-control's ``TimeResponseData.plot`` → ``time_response_plot``; xarray's ``.plot`` accessor).  The
#: drawing code stays in ``plotting``, which consumes results; nothing is imported until ``.plot()`` is called.
DISPLAY_METHODS = ("plot",)
DISPLAY_LAYER = "stabtools.plotting"


def _display_imports(tree) -> set[int]:
    """ids of the import nodes inside a ``plot`` method that import from :data:`DISPLAY_LAYER`."""
    out = set()
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef) and fn.name in DISPLAY_METHODS:
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and not node.level and (
                        node.module == DISPLAY_LAYER or (node.module or "").startswith(DISPLAY_LAYER + ".")):
                    out.add(id(node))
    return out


def _imports(name: str, source: str, is_pkg: bool = False) -> set[str]:
    """Modules of stabtools that ``name`` imports (``from pkg import mod`` counts as importing ``pkg.mod``).

    Imports of ``stabtools.plotting`` inside a ``plot`` method are the sanctioned display edge
    (:data:`DISPLAY_METHODS`) and are not counted.
    """
    found = set()
    tree = ast.parse(source)
    display = _display_imports(tree)
    for node in ast.walk(tree):
        if id(node) in display:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in MODULES and t != name}
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    """Every module's stabtools imports (parsed once per module run, not at collection on every xdist worker)."""
    return {name: _imports(name, path.read_text(), path.name == "__init__.py") for name, path in MODULES.items()}


def _layer(name: str) -> int | None:
    parts = name.split(".")
    if len(parts) < 2:
        return None  # the top-level package re-exports every layer (lazily)
    return stabtools.LAYERS.index(parts[1]) if parts[1] in stabtools.LAYERS else -1


def test_every_subpackage_is_a_layer():
    packages = {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert packages == set(stabtools.LAYERS)


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _layer(n) is not None))
def test_no_upward_import(name, graph):
    mine = _layer(name)
    upward = sorted(d for d in graph[name] if _layer(d) is not None and _layer(d) > mine)
    assert not upward, f"{name} (layer {stabtools.LAYERS[mine]}) imports higher layers: {upward}"


def test_no_import_cycle(graph):
    # Tarjan-free check: depth-first search for a back edge, ignoring the top-level package and
    # sub-package __init__ files (they only re-export).
    inits = {n for n, p in MODULES.items() if p.name == "__init__.py"}
    graph = {n: {d for d in deps if d not in inits} for n, deps in graph.items() if n not in inits}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph[n]):
            if state.get(d) == 1:
                cycle = stack[stack.index(d):] + [d]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)


def test_the_checker_sees_an_upward_and_a_relative_import():
    # The walker itself must be able to fail: a synthetic linear-layer module importing the report layer
    # (absolute) and a sibling (relative) is seen with both edges, and the first one is upward.
    src = "from stabtools.report.build import build_report\n\ndef f():\n    from .ring import Ring\n"
    deps = _imports("stabtools.linear.fake", src)
    assert deps == {"stabtools.report.build", "stabtools.linear.ring"}
    assert _layer("stabtools.report.build") > _layer("stabtools.linear.fake")


def test_only_plot_methods_may_import_plotting():
    # The display exception is narrow: a plot method's function-local import of stabtools.plotting is not an
    # edge; the same import at module level or in any other function still is.
    ok = "class R:\n    def plot(self, ax=None):\n        from stabtools.plotting.linear import f\n"
    assert _imports("stabtools.linear.ring", ok) == set()
    for bad in ("from stabtools.plotting.linear import f\n",
                "def draw():\n    from stabtools.plotting.linear import f\n",
                "class R:\n    def plot(self):\n        from stabtools.report.html import f\n"):
        assert _imports("stabtools.linear.ring", bad), bad
