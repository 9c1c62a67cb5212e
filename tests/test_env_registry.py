"""Every env module is listed, exports the three PettingZoo entry points, and builds."""

from __future__ import annotations

import re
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
