"""The antmarch package has no import circle, read from the source.

An edge A -> B means that importing A imports B: a module-level import (including those under
``if TYPE_CHECKING:``, in ``try`` blocks and in class bodies), never one inside a function, which
runs only when called. ``from P import x`` is an edge to ``P.x`` where that is a module of the
package, else to ``P``. The implicit import of a module's parent package is not an edge, so a
package ``__init__`` that re-exports its submodules is no circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def _modules() -> dict[str, Path]:
    """Module name -> source file, for every module installed under the antmarch namespace."""
    mapping = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    modules = {}
    for package, folder in mapping.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            modules[".".join([package, *parts])] = path
    return modules


def _module_level_imports(tree: ast.Module, functions: bool = False):
    """The Import and ImportFrom nodes that run when the module is imported (with ``functions``,
    also those inside functions)."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not functions:
            continue
        else:
            stack.extend(child for child in ast.iter_child_nodes(node) if isinstance(child, ast.stmt))
            # the handlers and branches of try/if/with are statements' children of other node types
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.ExceptHandler) or type(child).__name__ == "match_case":
                    stack.extend(child.body)


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The module of the package that importing ``name`` names: itself, or its nearest listed parent."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def import_graph(functions: bool = False) -> dict[str, set[str]]:
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in _module_level_imports(ast.parse(path.read_text(), filename=str(path)), functions):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                if node.level:
                    base = module.split(".")
                    if not is_package:
                        base = base[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    source = ".".join([*base, node.module] if node.module else base)
                else:
                    source = node.module
                for alias in node.names:
                    sub = f"{source}.{alias.name}"
                    targets.append(sub if sub in modules else source)
            for target in targets:
                resolved = _resolve(target, modules)
                if resolved is not None and resolved != module:
                    graph[module].add(resolved)
    return graph


def find_cycle(graph: dict[str, set[str]], within: set[str] | None = None) -> list[str] | None:
    """One import circle as [a, b, ..., a] among the modules ``within`` (default all), or None."""
    nodes = set(graph) if within is None else within
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for root in sorted(nodes):
        if root in state:
            continue
        path = [root]
        state[root] = 1
        iters = [iter(sorted(graph[root] & nodes))]
        while iters:
            nxt = next(iters[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                iters.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                iters.append(iter(sorted(graph[nxt] & nodes)))
    return None


def all_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One circle per strongly connected group of modules, so every tangle is reported at once."""
    reach = {m: _reachable(graph, m) for m in graph}
    seen: set[str] = set()
    cycles = []
    for m in sorted(graph):
        if m in seen or m not in reach[m]:
            continue
        group = {n for n in reach[m] if m in reach[n]}
        seen |= group
        cycles.append(find_cycle(graph, group))
    return cycles


def _reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    out: set[str] = set()
    stack = list(graph[start])
    while stack:
        n = stack.pop()
        if n not in out:
            out.add(n)
            stack.extend(graph[n])
    return out


def test_the_graph_sees_the_packages_modules_and_their_edges():
    """The graph is built from the real tree: the CLI reaches the envs, the envs reach the planners."""
    graph = import_graph()
    assert "antmarch.agents.replay.page" in graph and "antmarch.planners.aco2d" in graph
    assert any(t.startswith("antmarch.planners") for t in graph["antmarch.envs.evacuation.evacuation"])
    assert not any(
        t.startswith(("antmarch.envs", "antmarch.agents"))
        for m in graph
        for t in graph[m]
        if m.startswith("antmarch.planners")
    )


def test_find_cycle_reports_a_circle_and_only_a_circle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None
    two = {"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c", "a"}}
    assert all_cycles(two) == [["a", "b", "a"], ["c", "d", "c"]]


def test_type_checking_imports_are_edges_and_function_imports_are_not():
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    import antmarch.x\n"
        "try:\n    import antmarch.y\nexcept ImportError:\n    import antmarch.z\n"
        "def f():\n    import antmarch.w\n"
    )
    every = {a.name for node in _module_level_imports(tree, functions=True) for a in node.names}
    assert every == {"TYPE_CHECKING", "antmarch.x", "antmarch.y", "antmarch.z", "antmarch.w"}
    names = {
        a.name for node in _module_level_imports(tree) if isinstance(node, ast.Import) for a in node.names
    }
    assert names == {"antmarch.x", "antmarch.y", "antmarch.z"}


def test_no_import_circle():
    cycles = all_cycles(import_graph())
    assert not cycles, "import circles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_web3d_modules_import_one_way_even_inside_functions():
    """The replay page's modules (``web3d*``, or a ``replay`` package) form no circle even through a
    deferred import: the recorder writes through the page writer, which reads the record from a
    module that imports neither."""
    graph = import_graph(functions=True)
    sources = {m: p.read_text() for m, p in _modules().items()}
    web3d = {
        m
        for m in graph
        if m.rpartition(".")[2].startswith("web3d") or ".replay." in m or m.endswith(".replay")
    }
    (recorder,) = [m for m in web3d if "class ReplayRecorder(" in sources[m]]
    (writer,) = [m for m in web3d if "def write_replay_html(" in sources[m]]
    assert writer in graph[recorder], "the recorder writes the page through the writer"
    cycle = find_cycle(graph, web3d)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def _loaded_after(code: str) -> list[str]:
    """The antmarch modules loaded in a fresh interpreter after running ``code``."""
    import subprocess
    import sys

    out = subprocess.run(
        [
            sys.executable,
            "-c",
            code + "\nimport sys\nprint(' '.join(m for m in sys.modules if m.startswith('antmarch')))",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.split()


def test_planners_package_loads_its_submodules_on_first_use():
    """``import antmarch.planners`` loads no planner; a name loads the submodule that defines it alone."""
    assert sorted(_loaded_after("import antmarch.planners")) == ["antmarch", "antmarch.planners"]
    loaded = set(_loaded_after("from antmarch.planners import path_length"))
    assert "antmarch.planners.geometry" in loaded
    assert not loaded & {"antmarch.planners.aco2d", "antmarch.planners.aco3d", "antmarch.planners.dp3d"}
    # a submodule named as its export (link_points) loaded first does not replace the export
    code = (
        "import sys\n"
        "import antmarch.planners.link_points\n"
        "from antmarch.planners import link_points\n"
        "assert link_points is sys.modules['antmarch.planners.link_points'].link_points, link_points\n"
    )
    assert "antmarch.planners.link_points" in _loaded_after(code)


def test_every_planners_export_is_importable_as_before():
    """Each name of ``__all__`` is the object its submodule defines, the static (TYPE_CHECKING) imports
    list the same names from the same modules, and submodules stay reachable as attributes."""
    import importlib

    import antmarch.planners as planners

    source = Path(planners.__file__).read_text()
    static = {}
    for node in _module_level_imports(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module.startswith("antmarch.planners."):
            static.update({alias.name: node.module for alias in node.names})
    assert static == planners._EXPORTS
    assert sorted(planners.__all__) == sorted(planners._EXPORTS)
    for name in planners.__all__:
        assert getattr(planners, name) is getattr(importlib.import_module(planners._EXPORTS[name]), name), (
            name
        )
    assert planners.aco3d is importlib.import_module("antmarch.planners.aco3d")
    assert "solve_dp" in dir(planners)
    try:
        planners.no_such_planner  # noqa: B018
    except AttributeError as err:
        assert "no_such_planner" in str(err)
    else:
        raise AssertionError("an unknown name must raise AttributeError")
