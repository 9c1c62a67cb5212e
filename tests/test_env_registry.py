"""Every env module is listed, exports the three PettingZoo entry points, and builds; the env registry."""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest
from pettingzoo import ParallelEnv
from pettingzoo.utils.env import AECEnv

import antmarch.envs as envs

ENVS_DIR = Path(__file__).resolve().parents[1] / "envs"


def test_every_versioned_env_module_is_listed():
    on_disk = sorted(p.stem for p in ENVS_DIR.glob("*.py") if re.fullmatch(r".+_v\d+", p.stem))
    assert on_disk, "no versioned env modules found"
    assert sorted(envs.ENV_MODULES) == on_disk


@pytest.mark.parametrize("name", envs.ENV_MODULES)
def test_env_module_exports_the_entry_points(name):
    module = getattr(envs, name)
    assert {"env", "parallel_env", "raw_env"} <= set(module.__all__)
    parallel = module.parallel_env()
    assert isinstance(parallel, ParallelEnv)
    observations, infos = parallel.reset(seed=0)
    assert set(observations) == set(parallel.agents) == set(infos)
    assert any(a.startswith("leader_") for a in parallel.agents)
    parallel.close()
    aec = module.env()
    assert isinstance(aec, AECEnv)
    aec.close()
    assert module.__doc__ and "Version History" in module.__doc__


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no_such_env_v0"):
        _ = envs.no_such_env_v0


# -- the registry ---------------------------------------------------------------------------------
ROOT = ENVS_DIR.parent


@pytest.mark.parametrize("name", envs.env_names())
def test_each_builtin_env_declares_one_spec_that_resolves(name):
    from antmarch.envs.registry import load_attr

    spec = envs.get_spec(name)
    module = importlib.import_module(spec.module)
    assert module.SPEC is spec and spec.name == name
    assert module.__name__.rpartition(".")[2] in envs.ENV_MODULES
    view_cls = load_attr(spec.view)
    task_cls = load_attr(spec.task)
    env = spec.parallel_env(n_followers=1, max_cycles=3)
    env.reset(seed=0)
    view = env.unwrapped.view()
    assert type(view) is view_cls and view.success_flag == spec.outcome
    from antmarch.envs.common.planning import task_of

    assert type(task_of(view)) is task_cls
    assert spec.bench is not None and spec.bench.layout(100)["n_groups"] >= 1
    env.close()


def test_an_unknown_env_is_refused_naming_it_and_the_known_ones():
    with pytest.raises(envs.InputError, match=r"unknown env 'moon'.*evacuation.*mountain-march"):
        envs.get_spec("moon")


def test_the_env_options_go_to_their_env_and_are_refused_by_another():
    import argparse

    from antmarch.agents.evaluation.scenarios import add_env_options, env_kwargs_from_args

    p = argparse.ArgumentParser()
    p.add_argument("--env", default="evacuation")
    add_env_options(p)
    kw = env_kwargs_from_args(p.parse_args(["--scene", "station-spreading", "--fire-spread", "0.5"]))
    assert kw["scene"]["name"] == "station-spreading" and kw["fire_spread_rate"] == 0.5
    kw = env_kwargs_from_args(p.parse_args(["--env", "mountain-march", "--terrain", "paper-snipers"]))
    assert kw["terrain"] == "paper" and len(kw["snipers"]) == 2
    assert env_kwargs_from_args(p.parse_args(["--env", "mountain-march", "--no-snipers"]))["snipers"] == []
    with pytest.raises(envs.InputError, match="--terrain: only for --env mountain-march"):
        env_kwargs_from_args(p.parse_args(["--terrain", "paper"]))
    with pytest.raises(envs.InputError, match="--scene: only for --env evacuation"):
        env_kwargs_from_args(p.parse_args(["--env", "mountain-march", "--scene", "station"]))


_ROLLOUT = """
import sys
from antmarch.agents.evaluation.compare import make_team
from antmarch.envs import get_spec

env = get_spec(sys.argv[1]).parallel_env(n_groups=1, n_followers=2, max_cycles=4)
team = make_team("aco")
obs, _ = env.reset(seed=0)
team.reset(env, seed=0)
steps = 0
while env.agents:
    obs, *_ = env.step(team.actions(obs, env.agents))
    steps += 1
assert steps == 4, steps
print(" ".join(m for m in sys.modules if m.startswith("antmarch")))
"""


@pytest.mark.parametrize(
    ("name", "other"), [("evacuation", "mountain_march"), ("mountain-march", "evacuation")]
)
def test_a_rollout_of_one_env_loads_nothing_of_the_other(name, other):
    done = subprocess.run([sys.executable, "-c", _ROLLOUT, name], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    loaded = done.stdout.split()
    assert f"antmarch.envs.{name.replace('-', '_')}_v0" in loaded
    assert not [m for m in loaded if m.startswith(f"antmarch.envs.{other}")]


def _module_imports(path: Path) -> set[str]:
    """What ``path`` imports when it is imported: top-level imports, and those under ``if`` (type-only
    ones included) and ``try``; imports inside functions are left out."""
    found: set[str] = set()

    def visit(stmts) -> None:
        for n in stmts:
            if isinstance(n, ast.Import):
                found.update(a.name for a in n.names)
            elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
                found.add(n.module)
                found.update(f"{n.module}.{a.name}" for a in n.names)
            elif isinstance(n, ast.If):
                visit(n.body)
                visit(n.orelse)
            elif isinstance(n, ast.Try):
                visit(n.body)

    visit(ast.parse(path.read_text()).body)
    return found


def test_no_import_circles_type_only_imports_included():
    modules = {}
    for folder, package in (
        ("planners", "antmarch.planners"),
        ("envs", "antmarch.envs"),
        ("agents", "antmarch.agents"),
    ):
        for path in (ROOT / folder).rglob("*.py"):
            parts = [p for p in path.relative_to(ROOT / folder).with_suffix("").parts if p != "__init__"]
            modules[".".join([package, *parts])] = path
    graph = {m: (_module_imports(p) & modules.keys()) - {m} for m, p in modules.items()}
    state: dict[str, int] = {}
    circles = []

    def walk(m: str, path: list[str]) -> None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                circles.append(" -> ".join([*path[path.index(n) :], n]))
            elif n not in state:
                walk(n, [*path, n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            walk(m, [m])
    assert not circles, circles
