"""The adapters on the batched API: SB3's BatchedVecEnv steps as ArrayVecEnv does (over the same
ScriptedAgents envs), PPO trains through it; TorchRL's batched env follows the batch."""

from __future__ import annotations

import numpy as np
import pytest
from test_vector import ROOM

# the fire starts nearer the people: some burn (or get out) before the time limit, so a copy's
# exposed agents can all be gone while scripted ones still walk
NEAR_FIRE = {**ROOM, "fires": [{"name": "blaze", "center": [12, 5], "radius": 1.5, "spread_rate": 1.0}]}
ROOM_KW = {"scene": NEAR_FIRE, "n_groups": 2, "n_followers": 3, "max_cycles": 120}


def _policies(which):
    from antmarch.agents.policies import ACOLeader, ScriptedFollower

    if which == "leaders":
        return {"follower_*": ScriptedFollower()}
    if which == "followers":
        return {"leader_*": ACOLeader()}
    return None


def _scripted_env(which, **kw):
    from antmarch.agents.team import ScriptedAgents
    from antmarch.envs import evacuation_v0

    env = evacuation_v0.parallel_env(**ROOM_KW, **kw)
    return env if which == "everyone" else ScriptedAgents(env, _policies(which))


@pytest.mark.parametrize(
    ("which", "continuous"),
    [("everyone", True), ("leaders", True), ("followers", True), ("leaders", False)],
)
@pytest.mark.rl
def test_batched_vec_env_steps_as_the_native_vec_env_over_scripted_agents(which, continuous):
    from antmarch.agents.rl.vec_env import ArrayVecEnv, BatchedVecEnv

    scripted = None if which == "everyone" else (lambda: _policies(which))
    kw = {"continuous_actions": continuous}
    batched = BatchedVecEnv("evacuation_v0", 3, scripted=scripted, **ROOM_KW, **kw)
    native = ArrayVecEnv(lambda: _scripted_env(which, **kw), n_envs=3)
    assert batched.num_envs == native.num_envs and batched.exposed == native.exposed
    batched.seed(7)
    native.seed(7)
    np.testing.assert_array_equal(batched.reset(), native.reset())
    early = []  # copies reset because their last exposed agent went, scripted ones still walking
    reset_copy = batched.vector.reset_copy
    batched.vector.reset_copy = lambda i, seed=None: (early.append(i), reset_copy(i, seed))
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(150):
        if continuous:
            actions = rng.uniform(-1, 1, (native.num_envs, 2)).astype(np.float32)
        else:
            actions = rng.integers(0, 9, native.num_envs)
        obs_a, rew_a, done_a, info_a = batched.step(actions)
        obs_b, rew_b, done_b, info_b = native.step(actions)
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_array_equal(rew_a, rew_b)
        np.testing.assert_array_equal(done_a, done_b)
        assert rew_a.dtype == rew_b.dtype and obs_a.dtype == obs_b.dtype
        for a, b in zip(info_a, info_b):
            assert a.keys() == b.keys()
            if a:
                np.testing.assert_array_equal(a.pop("terminal_observation"), b.pop("terminal_observation"))
                assert a == b
        ends += int(done_a[:: batched.k].sum())  # copies whose episode ended
    assert ends >= 3, "too few episodes ended: the resets went untested"
    assert (len(early) >= 1) == (which != "everyone"), early
    batched.close()
    native.close()


@pytest.mark.rl
def test_ppo_trains_through_the_batched_vec_env_with_its_seed():
    from stable_baselines3 import PPO

    from antmarch.agents.policies import ScriptedFollower
    from antmarch.agents.rl.vec_env import BatchedVecEnv

    def run():
        vec = BatchedVecEnv(
            "evacuation_v0", 4, scripted=lambda: {"follower_*": ScriptedFollower()}, n_groups=1, n_followers=3
        )
        model = PPO("MlpPolicy", vec, seed=3, n_steps=32, batch_size=64, n_epochs=1, device="cpu")
        model.learn(total_timesteps=256)
        return model

    a, b = run(), run()
    assert a.num_timesteps >= 256
    for (k, v), w in zip(a.policy.state_dict().items(), b.policy.state_dict().values()):
        assert np.array_equal(v.numpy(), w.numpy()), k


@pytest.mark.rl
def test_batched_vec_env_refuses_bad_arguments_by_name():
    from antmarch.agents.rl.vec_env import BatchedVecEnv
    from antmarch.planners.errors import InputError

    with pytest.raises(InputError, match="scripted: expected a function"):
        BatchedVecEnv("evacuation_v0", 2, scripted={"follower_*": None})
    with pytest.raises(InputError, match="cover every agent"):
        BatchedVecEnv("evacuation_v0", 2, scripted=lambda: _policies("leaders") | _policies("followers"))


@pytest.mark.parametrize("continuous", [True, False])
@pytest.mark.rl("torch", "torchrl", "tensordict")
def test_torchrl_batched_env_follows_the_batch_across_resets(continuous):
    import torch
    from torchrl.envs.utils import check_env_specs

    from antmarch.agents.rl.torchrl_env import BatchedTorchEnv
    from antmarch.envs import vector

    kw = {**ROOM_KW, "max_cycles": 12, "continuous_actions": continuous}
    env = BatchedTorchEnv("evacuation_v0", 3, **kw)
    assert env.batch_size == torch.Size([3])
    check_env_specs(env, seed=0)
    env.set_seed(5)
    torch.manual_seed(0)
    out = env.rollout(30, break_when_any_done=False)  # random actions; done copies reset by TorchRL
    assert out.batch_size == torch.Size([3, 30])
    ref = vector.make("evacuation_v0", 3, **kw)
    obs, _ = ref.reset(seed=5)
    ends = 0
    for t in range(30):
        step = out[:, t]
        np.testing.assert_array_equal(step["agents", "observation"].numpy(), obs)
        np.testing.assert_array_equal(step["agents", "mask"].numpy(), ref.alive)
        obs, rewards, terms, truncs, alive = ref.step(step["agents", "action"].numpy())
        nxt = step["next"]
        np.testing.assert_allclose(nxt["agents", "reward"].numpy()[..., 0], rewards, rtol=1e-6)
        np.testing.assert_array_equal(nxt["agents", "terminated"].numpy()[..., 0], terms)
        np.testing.assert_array_equal(nxt["agents", "truncated"].numpy()[..., 0], truncs)
        np.testing.assert_array_equal(nxt["done"].numpy()[:, 0], ref.ended)
        want = np.where(ref.ended[:, None, None], ref.final_obs, obs)
        np.testing.assert_array_equal(nxt["agents", "observation"].numpy(), want)
        ends += int(ref.ended.sum())
    assert ends >= 3  # every copy went through at least one reset
    env.close()
