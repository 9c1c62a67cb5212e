"""Property-based fuzzing of what users hand in to a running env: periodic corridors with obstacles
at their seams, reset options, measurement windows and actions (tests/test_fuzz.py fuzzes the
scenes, terrains, kwargs and planner parameters).

Each generated case must end in a working object or in a ``ValueError`` whose message starts
with the field it is about; any other exception, a case that runs past ``CASE_S`` seconds, or
an accepted input that builds a wrong world (an obstacle outside the bounds, an exit inside a
wall, a path through an obstacle, a length that is not the path's) fails. Under CI
(``CI=true``, see conftest.py) hypothesis is derandomised; the example counts of this file and
its companion add up to over 1000 cases, and each file runs in well under a minute.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import shapely
from _fuzz import FUZZ, ODD, outcome, time_limit
from _state_digest import state_digest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box
from test_invariants import min_image_pairs, with_images

from antmarch.envs import InputError, evacuation_v0, mountain_march_v0
from antmarch.envs.evacuation import options as evac_options_module
from antmarch.envs.scene import load_scene
from antmarch.planners.validation import is_number


# -- periodic seams with obstacles at random places at and near them (issue 25) --------------------
# Either the corridor is refused with a ValueError naming the field, or a short random rollout
# never has a body in an obstacle or two bodies overlapping, both measured by the nearest image
# across the seam.
@st.composite
def seam_case(draw):
    """A corridor, its periodic strip, and 1-4 boxes or triangles within 1.5 m of either seam."""
    width = draw(st.sampled_from([16.0, 22.0]))
    height = draw(st.sampled_from([4.0, 6.0]))
    inset = draw(st.sampled_from([0.0, 0.5, 1.0]))
    period = (inset, width - draw(st.sampled_from([0.0, 0.5, 1.0])))
    shapes = []
    for _ in range(draw(st.integers(1, 4))):
        seam = period[draw(st.integers(0, 1))]
        w = draw(st.floats(0.02, 1.5))
        h = draw(st.floats(0.02, 1.5))
        # inside the bounds (the scene's own check is fuzzed above): x within 1.5 m of the seam
        cx = min(max(seam + draw(st.floats(-1.5, 1.5)), w / 2 + 0.01), width - w / 2 - 0.01)
        cy = draw(st.floats(h / 2 + 0.01, height - h / 2 - 0.01))
        if draw(st.booleans()):
            shapes.append(box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2))
        else:
            shapes.append(Polygon([(cx, cy + h / 2), (cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2)]))
    obstacles = [[[float(x), float(y)] for x, y in list(p.exterior.coords)[:-1]] for p in shapes]
    return width, height, period, obstacles


def _seam_env(width, height, obstacles):
    scene = {
        "name": "fuzzed periodic corridor",
        "bounds": [0.0, 0.0, width, height],
        "obstacles": [{"polygon": p} for p in obstacles],
        "start": [width / 2, 0.3],
        "goal": [width / 2, height - 0.1],
        "exits": [{"name": "slot", "polygon": [[width / 2 - 0.2, height - 0.15], [width / 2 + 0.2, height - 0.15],
                                                [width / 2 + 0.2, height], [width / 2 - 0.2, height]]}],
    }  # fmt: skip
    return evacuation_v0.parallel_env(scene=scene, n_groups=4, n_followers=3, max_cycles=60)


@settings(max_examples=100, derandomize=True, **FUZZ)
@given(seam_case(), st.integers(0, 3))
def test_fuzz_periodic_seams_refuse_or_keep_bodies_out_of_obstacles_and_apart(case, seed):
    width, height, period, obstacles = case
    env = outcome(_seam_env, width, height, obstacles)
    if env is None:
        return
    options = {"periodic": list(period), "spawn_regions": [[[period[0], 0], [period[1], 0], [period[1], height],
                                                            [period[0], height]]]}  # fmt: skip
    if outcome(env.reset, seed=seed, options=options) is None:
        return
    u = env.unwrapped
    dyn = u.config.dynamics
    walls = with_images(obstacles, period)
    rng = np.random.default_rng(seed)
    heading = rng.uniform(0, 2 * np.pi, len(env.possible_agents))
    with time_limit():
        for step in range(40):
            pos = u.positions[u.live_indices]
            gap = shapely.distance(walls, shapely.points(pos))
            assert (gap >= dyn.radius - 1e-3).all(), (
                f"step {step}: a body {dyn.radius - gap.min():.4f} m in an obstacle"
            )
            closest, _ = min_image_pairs(pos, period)
            assert closest >= 2 * dyn.radius - dyn.max_overlap - 1e-3, (
                f"step {step}: closest pair {closest:.4f} m"
            )
            if not env.agents:
                break
            turn = rng.random(len(heading)) < 0.1
            heading[turn] = rng.uniform(0, 2 * np.pi, int(turn.sum()))
            h = heading[u.live_indices]
            env.step_arrays(np.column_stack([np.cos(h), np.sin(h)]))
    event("rolled out")


# ----------------------------------------------------------------- reset options, measurements, actions
# A case either works or raises one InputError whose message starts with the field at fault; a
# refused reset or step leaves the whole state of the env (see _state_digest) as it was.
def _fuzz_env(make, key):
    """One env per kind, reset to the same point mid-episode before each case."""
    env = _FUZZ_ENVS.get(key)
    if env is None:
        env = _FUZZ_ENVS[key] = make()
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(2):
        if env.unwrapped.config.continuous_actions:
            env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
        else:
            env.step({a: int(rng.integers(0, 9)) for a in env.agents})
    return env


_FUZZ_ENVS: dict = {}
# the fields a refused reset may name: the options, and the spawn argument whose lanes lay the columns
OPTION_FIELDS = {*evac_options_module.OPTION_KEYS, "options", "spawn"}
SQUARE = [[10.0, 150.0], [30.0, 150.0], [30.0, 170.0], [10.0, 170.0]]
EVAC_N = 6  # agents of the fuzzed evacuation: 2 groups of a leader and 2 followers
COLUMN = [[20.0 + 2.0 * i, 175.0] for i in range(EVAC_N)]
NUMBERS = st.one_of(
    st.sampled_from([0.0, 0.3, 0.55, 1.0, 2.0, 3.0, 10.0, 50.0, 105.0, 190.0, 1e5, 1e300, -5.0]),
    st.integers(-3, 300),
    st.sampled_from([np.float32(2.5), np.int64(3), np.float16(1.5)]),
)
WEIRD = st.one_of(ODD, NUMBERS, st.sampled_from([1j, np.bool_(True), np.array(2.0), b"1", object]))


@st.composite
def _points(draw, n):
    """n [x, y] points, good or spoiled: a column, an array of another dtype, odd entries."""
    pts = [list(p) for p in COLUMN[:n]] + [[40.0 + 2.0 * i, 175.0] for i in range(max(0, n - len(COLUMN)))]
    how = draw(st.sampled_from(["good", "entry", "dtype", "shape", "dict", "odd"]))
    if how == "entry" and pts:
        pts[draw(st.integers(0, len(pts) - 1))][draw(st.integers(0, 1))] = draw(WEIRD)
    elif how == "dtype":
        dtype = draw(
            st.sampled_from([np.float16, np.float32, np.int32, np.bool_, np.complex128, np.str_, object])
        )
        return np.array(pts).astype(dtype)
    elif how == "shape":
        return draw(st.sampled_from([pts[:-1], [p + [0.0] for p in pts], [x for p in pts for x in p], [pts]]))
    elif how == "dict":
        names = [f"leader_{g}" if i == 0 else f"follower_{g}_{i - 1}" for g in range(2) for i in range(3)]
        out = dict(zip(names, pts))
        if draw(st.booleans()):
            out[draw(st.sampled_from(["leader_9", 3, None]))] = [1.0, 1.0]
        return out
    elif how == "odd":
        return draw(WEIRD)
    return pts


@st.composite
def evac_options(draw):
    # one option, sometimes with another (or a key that is none), so each option's own checks are reached
    keys = [draw(st.sampled_from(evac_options_module.OPTION_KEYS))]
    if keys[0] == "min_separation" and draw(st.integers(0, 3)):
        keys.append("spawn_regions")
    keys += draw(
        st.lists(st.sampled_from([*evac_options_module.OPTION_KEYS, "options", "bogus", 7, None]), max_size=1)
    )
    out: dict = {}
    for key in keys:
        if key == "positions":
            out[key] = draw(_points(EVAC_N))
        elif key == "spawn_regions":
            out[key] = draw(
                st.one_of(st.just([SQUARE]), st.lists(_points(draw(st.integers(0, 5))), max_size=2), WEIRD)
            )
        elif key in ("min_separation", "follower_spacing"):
            out[key] = draw(st.one_of(NUMBERS, WEIRD, st.tuples(NUMBERS, NUMBERS)))
        elif key == "closed_exits":
            out[key] = draw(st.one_of(st.lists(st.sampled_from(["M", "N", "X", 1, True]), max_size=2), WEIRD))
        elif key == "fires":
            fire = {"center": [110.0, 189.0], "radius": draw(st.one_of(st.just(9.0), WEIRD))}
            fire["spread_rate"] = draw(st.one_of(st.just(0.1), WEIRD))
            out[key] = draw(st.sampled_from([[fire], [], [fire, fire], fire]))
        elif key == "periodic":
            out[key] = draw(
                st.one_of(st.lists(NUMBERS, min_size=2, max_size=2), st.lists(WEIRD, max_size=3), WEIRD)
            )
        elif key == "inflow":
            spec = {
                "region": draw(st.one_of(st.just(SQUARE), WEIRD)),
                "rate": draw(st.one_of(NUMBERS, WEIRD)),
            }
            if draw(st.booleans()):
                spec["min_separation"] = draw(st.one_of(NUMBERS, WEIRD))
            out[key] = draw(st.one_of(st.just(spec), WEIRD))
        else:
            out[key] = draw(WEIRD)
    return out


def _numbers_only(value) -> bool:
    """Whether every leaf of ``value`` is a real number (no bool, string or complex number, no int
    past the float range): what an accepted position must have been."""
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "fiu"
    if isinstance(value, dict):
        value = list(value.values())
    if isinstance(value, (list, tuple)):
        return all(map(_numbers_only, value))
    return is_number(value) or (isinstance(value, float) and not math.isfinite(value))


def _refused_or_works(env, call, fields, *args, **kwargs):
    """``call(*args, **kwargs)`` on ``env``: its result, or None after an InputError whose message
    starts with one of ``fields`` (a refusal that left the state of the env as it was)."""
    before = state_digest(env)
    with time_limit():
        try:
            out = call(*args, **kwargs)
        except InputError as exc:
            head = re.split(r"[:\[. ]", str(exc), maxsplit=1)[0]
            assert head in fields, f"an InputError naming no field of {sorted(map(str, fields))}: {exc}"
            assert state_digest(env) == before, f"the refusal changed the env: {exc}"
            event(f"refused: {head}")
            return None
    event("accepted")
    return out


@pytest.mark.slow  # 150 resets of the station: seconds
@settings(max_examples=150, **FUZZ)
@given(evac_options())
def test_fuzz_evacuation_reset_options(options):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2), "evacuation")
    fields = OPTION_FIELDS | {"inflow", "positions", "fires"}
    if _refused_or_works(env, env.reset, fields, seed=3, options=options) is None:
        return
    assert _numbers_only(options.get("positions", [])), "accepted positions that are not numbers"
    u = env.unwrapped
    walking = u.status == 0
    pos = u.positions[walking]
    if len(pos) > 1 and "inflow" not in options:  # a waiting body stands at its source
        gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1)) + np.eye(len(pos)) * 1e9
        assert gaps.min() >= 2 * u.config.dynamics.radius - 1e-9
    with time_limit():
        obs, *_ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert all(np.isfinite(o).all() for o in obs.values())


@settings(max_examples=60, **FUZZ)
@given(_points(EVAC_N))
def test_fuzz_evacuation_reset_positions(positions):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2), "evacuation")
    if _refused_or_works(env, env.reset, {"positions"}, seed=3, options={"positions": positions}) is None:
        return
    assert _numbers_only(positions), f"accepted positions that are not numbers: {positions!r}"
    given = positions.values() if isinstance(positions, dict) else positions
    np.testing.assert_array_equal(env.unwrapped.positions, np.asarray(list(given), dtype=np.float64))


@settings(max_examples=40, **FUZZ)
@given(st.one_of(st.none(), evac_options(), WEIRD))
def test_fuzz_march_reset_options(options):
    env = _fuzz_env(
        lambda: mountain_march_v0.parallel_env(n_groups=1, n_followers=2, terrain="generated:7:81"), "march"
    )
    out = _refused_or_works(env, env.reset, {"options"}, seed=3, options=options)
    # the march takes no options: only None, {} and PettingZoo's placeholder key go through
    assert (out is not None) == (
        options is None or (isinstance(options, dict) and set(options) <= {"options"})
    )


MEASURED = {
    **load_scene("station").to_dict(),
    "measure": [
        {"name": "door", "line": [[150.0, 80.0], [150.0, 100.0]]},
        {"name": "hall", "polygon": [[130.0, 80.0], [155.0, 80.0], [155.0, 100.0], [130.0, 100.0]]},
    ],
}


# what a window's seconds are not, drawn often: bools, an int past the float range, a string, NaN
SECONDS_GONE_WRONG = st.sampled_from([True, np.bool_(False), 10**400, "1", float("nan"), 1j])


@settings(max_examples=60, **FUZZ)
@given(
    t_from=st.one_of(st.none(), NUMBERS, SECONDS_GONE_WRONG, WEIRD),
    t_to=st.one_of(st.none(), NUMBERS, SECONDS_GONE_WRONG, WEIRD),
    line=st.one_of(st.sampled_from(["door", "hall", "", "DOOR"]), WEIRD),
    area=st.one_of(st.sampled_from(["hall", "door"]), WEIRD),
)
def test_fuzz_measurement_specs(t_from, t_to, line, area):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(scene=MEASURED, n_groups=2, n_followers=2), "measured")
    u = env.unwrapped
    summary = _refused_or_works(env, u.measurements, {"t_from", "t_to"}, t_from=t_from, t_to=t_to)
    if summary is not None:
        assert all(t is None or is_number(t) for t in (t_from, t_to)), "accepted a window that is not seconds"
        assert set(summary["lines"]) == {"door"} and set(summary["areas"]) == {"hall"}
        assert summary["areas"]["hall"]["steps"] >= 0
    crossings = _refused_or_works(env, u.crossings, {"line"}, line)
    assert (crossings is not None) == (line == "door")
    series = _refused_or_works(env, u.area_series, {"area"}, area)
    assert (series is not None) == (area == "hall")


ACTION_VALUES = st.one_of(
    st.tuples(st.floats(-1, 1, width=16), st.floats(-1, 1, width=16)).map(lambda v: np.array(v, np.float16)),
    st.tuples(st.floats(-1, 1, width=32), st.floats(-1, 1, width=32)).map(lambda v: np.array(v, np.float32)),
    st.tuples(st.floats(-1, 1), st.floats(-1, 1)).map(list),
    st.tuples(st.integers(-1, 1), st.integers(-1, 1)).map(lambda v: np.array(v)),
    st.sampled_from(
        [
            [True, False],
            np.array([True, False]),
            (np.bool_(True), 0.5),
            [float("nan"), 0.0],
            np.array([np.inf, 0.0]),
            np.float32(0.5),
            np.array(0.5),
            np.array(3),
            np.zeros(3),
            np.zeros((2, 1)),
            [0.5],
            [[0.1, 0.2]],
            [2.0, 0.0],
            ["0.1", "0.2"],
            [1j, 0.0],
            None,
            0,
            True,
            4,
            np.int64(8),
            9,
            -1,
            1.0,
            np.bool_(False),
        ]
    ),
)


@st.composite
def action_dicts(draw, agents):
    acts = {a: draw(ACTION_VALUES) for a in agents}
    how = draw(st.sampled_from(["as is", "as is", "missing", "unknown"]))
    if how == "missing" and acts:
        del acts[draw(st.sampled_from(sorted(acts)))]
    elif how == "unknown":
        acts[draw(st.sampled_from(["leader_9", "sniper_0", 3, None]))] = np.zeros(2, np.float32)
    return acts


def _valid(value, continuous: bool) -> bool:
    """Whether an action is valid for the space, by the rules of the docstring."""
    if continuous:
        if isinstance(value, (list, tuple)):
            if any(
                isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)) for v in value
            ):
                return False
        arr = np.asarray(value)
        return arr.shape == (2,) and arr.dtype.kind in "fiu" and bool((np.abs(arr) <= 1).all())
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iu":
        value = value.item()  # a 0-d integer array is an integer, as for gymnasium's Discrete
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        return False
    return 0 <= int(value) <= 8


@pytest.mark.slow  # 150 envs stepped with fuzzed actions: seconds
@settings(max_examples=150, **FUZZ)
@given(continuous=st.booleans(), data=st.data())
def test_fuzz_actions(continuous, data):
    env = _fuzz_env(
        lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2, continuous_actions=continuous),
        f"actions {continuous}",
    )
    agents = list(env.agents)
    acts = data.draw(action_dicts(agents))
    fields = {"actions", "action"}
    out = _refused_or_works(env, env.step, fields, acts)
    good = set(acts) == set(agents) and all(_valid(acts[a], continuous) for a in agents)
    assert (out is not None) == good, acts
    if out is None:
        return
    assert list(out[0]) == agents and all(np.isfinite(o).all() for o in out[0].values())


@settings(max_examples=50, **FUZZ)
@given(
    dtype=st.sampled_from(
        [np.float16, np.float32, np.float64, np.int8, np.int64, np.bool_, np.complex64, object]
    ),
    shape=st.sampled_from(["rows", "flat", "one more", "0-d"]),
    spoil=st.sampled_from([None, np.nan, np.inf, 2.0, -1.0]),
)
def test_fuzz_step_arrays(dtype, shape, spoil):
    env = _fuzz_env(lambda: evacuation_v0.parallel_env(n_groups=2, n_followers=2), "step arrays")
    n = len(env.agents)
    arr = np.random.default_rng(0).uniform(-1, 1, (n, 2))
    if spoil is not None:
        arr[n - 1, 1] = spoil
    arr = {"rows": arr, "flat": arr.ravel(), "one more": np.vstack([arr, arr[:1]]), "0-d": arr[0, 0]}[shape]
    with np.errstate(invalid="ignore"):
        arr = arr.astype(dtype)
    out = _refused_or_works(env, env.unwrapped.step_arrays, {"actions", "action"}, arr)
    good = shape == "rows" and np.dtype(dtype).kind in "fiu" and bool((np.abs(arr.astype(float)) <= 1).all())
    assert (out is not None) == good
