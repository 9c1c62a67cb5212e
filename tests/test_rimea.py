"""The RiMEA suite (RiMEA guideline 3.0 for tests 1-15; test 16's one-dimensional ring as RiMEA
4.x describes it), the tests the 2D scene format allows, and a bottleneck flow test, on
evacuation_v0 with the crowd walking down the exit distance field (or, in 10 and 11, to the
exit it is given or chooses: antmarch.envs.crowd.routing).

Not here, because a scene is one level without stairs: RiMEA 2 and 3 (walking up and down a
staircase), 8 (a three-storey building), 13 and 14 (stairs). The scenes are built in
antmarch.envs.evacuation.validation, shared with examples/rimea.py and ``antmarch bench --crowd``.

Each test runs for both operational models (``dynamics={"model": ...}``). Where a model misses
a criterion the test says so: ``xfail(strict=True)`` with the measured figures (RiMEA 12 for
the social force model, 16 against Seyfried's single-file line for both),
so it fails the day the model starts to pass. RiMEA 4 checks each model against what it
claims: the speed model within 0.10 m/s of Weidmann from 0.5 to 4 P/m², the social force model
within 0.35 m/s up to 2 P/m².
"""

from __future__ import annotations

import numpy as np
import pytest

from antmarch.envs import evacuation_v0
from antmarch.envs.evacuation import validation as crowd

pytestmark = pytest.mark.crowd
MODELS = ["social_force", "speed"]


@pytest.mark.parametrize("model", MODELS)
def test_rimea_1_forty_metres_of_corridor_in_26_to_34_s(model):
    # RiMEA 1: a person at 1.33 m/s walks 40 m of a 2 m corridor in 26-34 s.
    t = crowd.run_rimea1(40.0, model=model)
    assert 26.0 <= t <= 34.0, t
    # and the time is the walk, not a constant: 20 m take about half
    assert crowd.run_rimea1(20.0, model=model) == pytest.approx(t / 2, rel=0.05)


@pytest.mark.slow
def test_rimea_4_speed_falls_with_density_near_weidmann():
    # RiMEA 4: the speed at held densities follows the empirical fundamental diagram. The
    # guideline leaves the tolerance to the user; for the social force model the mean speed must
    # fall as the density rises and stay within 0.35 m/s of Weidmann's curve from 0.5 to 2 P/m².
    rows = crowd.run_fundamental_diagram(densities=(0.5, 1.0, 2.0))
    dens = np.array([r["density"] for r in rows])
    speed = np.array([r["speed"] for r in rows])
    assert np.allclose(dens, [0.5, 1.0, 2.0], atol=0.05), dens  # the areas held the density
    assert np.all(np.diff(speed) < 0), speed
    assert np.all(np.abs(speed - crowd.weidmann_speed(dens)) <= 0.35), (speed, crowd.weidmann_speed(dens))


@pytest.mark.slow
def test_rimea_4_the_speed_model_within_a_tenth_of_weidmann_up_to_4_per_square_metre():
    # RiMEA 4 for the speed model: the velocity along the walking direction (signed) at held
    # densities from 0.5 to 4 P/m² within 0.10 m/s of Weidmann's curve, and never rising with
    # the density.
    sets = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
    rows = crowd.run_fundamental_diagram(densities=sets, model="speed")
    dens = np.array([r["density"] for r in rows])
    v = np.array([r["velocity"] for r in rows])
    assert np.allclose(dens, sets, atol=0.05), dens
    assert np.all(np.diff(v) <= 1e-9), v
    assert np.all(np.abs(v - crowd.weidmann_speed(dens)) <= 0.10), (v, crowd.weidmann_speed(dens))


@pytest.mark.parametrize("model", MODELS)
def test_rimea_6_twenty_people_round_a_corner_and_none_through_its_wall(model):
    # RiMEA 6: 20 people walk round a left corner of a 2 m corridor (12 m, then 12 m north)
    # and must pass it without walking through the walls.
    r = crowd.run_corner("rimea6", max_cycles=600, model=model)
    assert r["evacuated"] == 20
    assert r["closest"] >= r["radius"] - 1e-9, r
    assert r["closest"] < 0.5  # they did cut the corner close, so the wall was tested


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("length", [4.0, 0.5])
def test_bottleneck_specific_flow_in_seyfrieds_range(length, model):
    # A 1 m wide bottleneck: Seyfried et al. (2009) measured 1.6-1.9 P/(m s); design guides use
    # 1.3-1.6. The flow through a line in the bottleneck while the crowd stands before it must
    # lie in 1.3-1.9, for a 4 m long corridor and for a 0.5 m deep door.
    r = crowd.run_bottleneck(width=1.0, length=length, n=150, seed=0, model=model)
    assert r["crossed"] == 150
    assert 1.3 <= r["specific_flow"] <= 1.9, r


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_rimea_9_closing_two_of_four_exits_about_doubles_the_time(model):
    # RiMEA 9 (RiMEA 3.0): 1000 people leave a 30 m x 20 m room by four 1 m doors; with two of
    # them closed the evacuation takes about twice as long (taken as 1.7-2.3 times).
    people = crowd.rimea9_people(1000, seed=0)
    a = crowd.run_rimea9(people, model=model)
    b = crowd.run_rimea9(people, closed=("L1", "L2"), model=model)
    assert a["evacuated"] == b["evacuated"] == 1000
    assert 1.7 <= b["time"] / a["time"] <= 2.3, (a["time"], b["time"])
    assert b["doors"]["L1"] == b["doors"]["L2"] == 0
    assert b["doors"]["R1"] + b["doors"]["R2"] == 1000
    # with all four open, each takes a fair share (the people are spread evenly)
    assert min(a["doors"].values()) >= 200, a["doors"]


@pytest.mark.parametrize(
    "model",
    [
        pytest.param(
            "social_force",
            marks=pytest.mark.xfail(
                strict=True,
                reason="the social force model queues before the exit too: above 2 P/m² for 12 % of "
                "the run, at most 2.50 P/m²; its exit door passes 1.35 P/s of the corridor's 1.49",
            ),
        ),
        "speed",
    ],
)
def test_rimea_12_a_queue_forms_before_the_corridor_only(model):
    # RiMEA 12: 150 people in room 1 leave through a corridor (1 m x 5 m) into room 2, whose exit
    # is as wide: the corridor meters the flow, so the crowd queues before it and not before the
    # exit. Taken as: before the corridor the density is above 2 P/m² for most of the run; before
    # the exit it never reaches 2 P/m². (RiMEA itself asks this to be documented rather than
    # passed, as long as the data cannot say whether a jam forms at room 2's exit.)
    r = crowd.run_rimea12(model=model)
    assert r["evacuated"] == 150
    first, second = r["first"], r["second"]
    assert (first > 2.0).mean() > 0.5, (first > 2.0).mean()
    assert second.max() < 2.0, (second.max(), (second > 2.0).mean())
    assert second.max() > 0.0  # the people did pass through it


@pytest.mark.parametrize("model", MODELS)
def test_rimea_12_the_exit_passes_no_more_than_the_corridor_brings(model):
    # The flow criterion of JuPedSim's RiMEA 12 test: the flow out of the exit is at most the
    # flow out of the corridor (within 0.05 P/s); a model whose exit passed more would have
    # let the corridor hold a jam of its own. Both flows are forward (east) and near a 1 m
    # bottleneck's 1.3-1.9 P/s.
    r = crowd.run_rimea12(model=model)
    assert 1.3 <= r["corridor_flow"] <= 1.9, r["corridor_flow"]
    assert 0.0 < r["exit_flow"] <= r["corridor_flow"] + 0.05, (r["exit_flow"], r["corridor_flow"])


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_rimea_15_five_hundred_people_round_a_corner(model):
    # RiMEA 15: a large crowd (500 people, 2 P/m² over a 25 m x 10 m start area) walks round a
    # left corner into a 4 m wide corridor 24 m long; everyone must get out, and no body may
    # come nearer a wall than its radius (none walks through the corner).
    r = crowd.run_corner("rimea15", max_cycles=4000, model=model)
    assert r["evacuated"] == 500
    assert r["closest"] >= r["radius"] - 1e-9, r
    assert r["closest"] < r["radius"] + 0.1  # the crowd pressed on the corner


@pytest.mark.parametrize("model", MODELS)
def test_rimea_7_each_age_group_walks_at_its_own_speed(model):
    # RiMEA 7: a population's walking speeds are spread by age (the guideline's figure after
    # Weidmann), and the simulation must reproduce them. Without the figure's data, 50 people
    # get speeds spread over 0.6-1.6 m/s (seeded), each in its own lane 1 m apart, and each
    # must walk 30 m (between lines at 10 m and 40 m, past its start-up) at its speed within
    # 0.02 m/s, so the simulated distribution is the one assigned.
    r = crowd.run_rimea7(50, model=model)
    walked, speeds = r["walked"], r["assigned"]
    assert np.isfinite(walked).all()  # all 50 crossed both lines
    assert np.abs(walked - speeds).max() <= 0.02, np.abs(walked - speeds).max()


@pytest.mark.parametrize("model", MODELS)
def test_rimea_10_everyone_leaves_by_the_exit_assigned(model):
    # RiMEA 10 (assigned exits; RiMEA 3.0): 23 people in twelve rooms along a 2 m corridor
    # with an exit at each end, each person given one of the two. Ours (the guideline's plan
    # is a figure): the people of the four rooms nearest the main exit are sent to the
    # secondary one, so they walk against the others down the corridor. Criterion: everyone
    # leaves by its assigned exit.
    r = crowd.run_rimea10(model=model)
    assert r["evacuated"] == 23
    wrong = [(i, a, b) for i, (a, b) in enumerate(zip(r["assigned"], r["left"])) if a != b]
    assert not wrong, wrong
    # the assignment is not the nearest exit: the 8 of the four westmost rooms walk 25 m and
    # more to the far end, past the main exit 5 m or less from their doors
    assert r["assigned"].count("secondary") == 8


def test_rimea_10_routes_answer_per_exit_and_refuse_bad_exits():
    from antmarch.envs.crowd.routing import ExitRoutes
    from antmarch.planners.errors import InputError

    env = evacuation_v0.parallel_env(scene=crowd.rimea10_scene(), n_groups=1, n_followers=0)
    env.reset(seed=0, options={"positions": [[3.5, 6.4]]})
    routes = ExitRoutes(env)
    assert routes.names == ["main", "secondary"]
    d = routes.distances(np.array([[3.5, 6.4]]))
    # along the corridor: 3.5 m less the exit's 0.5 m to the west, 28 m to the east
    assert d[0, 0] == pytest.approx(3.0, abs=0.3) and d[0, 1] == pytest.approx(28.0, abs=0.3), d
    dirs, _ = routes.directions(np.array([[3.5, 6.4], [3.5, 6.4]]), ["main", "secondary"])
    assert dirs[0, 0] < -0.9 and dirs[1, 0] > 0.9, dirs
    with pytest.raises(InputError, match="exits\\[0\\]: no exit 'side'"):
        routes.directions(np.array([[3.5, 6.4]]), ["side"])
    with pytest.raises(InputError, match="exits\\[0\\]: expected an exit name or index, got True"):
        routes.index([True])
    with pytest.raises(InputError, match="positions: expected a finite"):
        routes.distances(np.array([[np.nan, 1.0]]))


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_rimea_11_the_nearer_exit_is_preferred_and_the_other_used(model):
    # RiMEA 11 (exit choice; RiMEA 3.0): 1000 people fill a 30 m x 20 m room from its west
    # wall; of its two 1 m exits in the north wall, exit 1 is nearer to most. Criterion: exit 1
    # is preferred (it takes more people than exit 2), and exit 2 is used too (we ask 100 or
    # more). The choice is our ExitChoice rule (antmarch.envs.crowd.routing: nearest in time,
    # its queue included).
    chosen = crowd.run_rimea11(model=model)
    assert chosen["evacuated"] == 1000
    a, b = chosen["doors"]["exit 1"], chosen["doors"]["exit 2"]
    assert a + b == 1000
    assert a > b >= 100, chosen["doors"]


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_rimea_11_the_choice_sends_more_to_exit_2_and_empties_the_room_sooner(model):
    # Against everyone walking to the nearest exit, the exit choice sends more people to exit 2
    # and the room empties sooner: the queue term is what spreads the crowd.
    chosen = crowd.run_rimea11(model=model)
    nearest = crowd.run_rimea11(model=model, choice=False)
    assert nearest["evacuated"] == 1000, nearest
    assert chosen["doors"]["exit 2"] > nearest["doors"]["exit 2"], (chosen["doors"], nearest["doors"])
    assert chosen["time"] < nearest["time"], (chosen["time"], nearest["time"])


def test_the_exit_choice_counts_the_queue_ahead_and_keeps_a_choice_within_its_margin():
    from antmarch.envs.crowd.routing import ExitChoice
    from antmarch.planners.errors import InputError

    # three people 10 m from exit 0 and 16 m from exit 1, walking 1 m/s. At 1 P/s through
    # exit 0 the third waits 2 s there (12 s, against 16 s by exit 1) and stays; at 0.25 P/s it
    # would wait 8 s (18 s) and takes exit 1
    dist = np.array([[10.0, 16.0], [10.0, 16.0], [10.0, 16.0]])
    assert list(ExitChoice(capacity=1.0, margin=0.0).choose(dist, 1.0)) == [0, 0, 0]
    assert list(ExitChoice(capacity=0.25, margin=0.0).choose(dist, 1.0)) == [0, 0, 1]
    # kept: exit 0 at 18 s against exit 1 at 16 s saves 2 s, under a margin of 5 s
    assert list(ExitChoice(capacity=0.25, margin=5.0).choose(dist, 1.0, np.array([0, 0, 0]))) == [0, 0, 0]
    for bad, match in ((True, "capacity: expected a positive number, got True"), (0, "capacity")):
        with pytest.raises(InputError, match=match):
            ExitChoice(capacity=bad)
    with pytest.raises(InputError, match="margin: expected a number >= 0"):
        ExitChoice(margin=-1.0)


SINGLE_FILE_DENSITIES = (1.0, 1.5, 1.8)


@pytest.mark.parametrize("model", MODELS)
def test_rimea_16_single_file_keeps_its_order_and_slows_with_density(model):
    # RiMEA 16's one-dimensional ring (RiMEA 4.x; its data files are not here): a periodic
    # corridor 20 m long and 0.7 m wide, too narrow to pass in. Free walking at 0.5 P/m, the
    # speed falls as the line fills, and nobody passes anyone.
    rows = [crowd.run_single_file(rho, model=model) for rho in (0.5, *SINGLE_FILE_DENSITIES)]
    v = np.array([r["velocity"] for r in rows])
    assert v[0] == pytest.approx(1.34, abs=0.01), v
    assert np.all(np.diff(v) < 0), v
    assert all(r["order_kept"] for r in rows)


@pytest.mark.parametrize(
    "model",
    [
        pytest.param(
            "social_force",
            marks=pytest.mark.xfail(
                strict=True,
                reason="too fast in single file: 1.137, 0.656, 0.290 m/s at 1.0, 1.5, 1.8 P/m "
                "against Seyfried's 0.604, 0.289, 0.184 (it is calibrated on the planar curve)",
            ),
        ),
        pytest.param(
            "speed",
            marks=pytest.mark.xfail(
                strict=True,
                reason="too fast in single file: 1.091, 0.485, 0.283 m/s at 1.0, 1.5, 1.8 P/m "
                "against Seyfried's 0.604, 0.289, 0.184: (1/rho - 0.4 m) / 0.55 s, its time gap "
                "fitted to Weidmann's planar curve, and no time gap meets both (the test below)",
            ),
        ),
    ],
)
def test_rimea_16_single_file_speed_on_seyfrieds_line(model):
    # RiMEA 16's criterion as we can state it without its data: the speed in single file
    # against Seyfried et al. (2005)'s published line, 1 / rho = 0.36 m + 1.06 s v, within
    # 0.15 m/s (about the scatter of their data) at 1.0, 1.5 and 1.8 P/m.
    for rho in SINGLE_FILE_DENSITIES:
        r = crowd.run_single_file(rho, model=model)
        ref = float(crowd.seyfried_single_file_speed(r["density"]))
        assert abs(r["velocity"] - ref) <= 0.15, (rho, r["velocity"], ref)


def test_rimea_16_the_speed_model_with_seyfrieds_length_and_time_gap_walks_his_line():
    # The speed model's single-file law is (1 / rho - 2 radius) / time gap: given Seyfried's
    # required length (0.36 m as 2 radius) and slope (1.06 s as the time gap) its line walks
    # his, so the default's miss is its parameters, fitted to the plane, not its form.
    for rho in SINGLE_FILE_DENSITIES:
        r = crowd.run_single_file(rho, model="speed", radius=0.18, time_gap=1.06)
        ref = float(crowd.seyfried_single_file_speed(r["density"]))
        assert abs(r["velocity"] - ref) <= 0.02, (rho, r["velocity"], ref)
        assert r["order_kept"]


@pytest.mark.parametrize("dynamics", [{}, {"radius": 0.18, "time_gap": 1.06}], ids=["default", "seyfried"])
def test_rimea_16_the_speed_model_cannot_walk_both_seyfrieds_line_and_weidmanns_curve(dynamics):
    # Why RiMEA 16 and RiMEA 4 cannot both pass for the speed model: its speed is the spacing
    # ahead over the time gap, and 1 P/m² of the held planar crowd leaves the same spacing
    # ahead (about 1 m) as 1 P/m in single file, so it walks both at one speed, with any time
    # gap and length. The data do not: Weidmann asks 1.058 m/s at 1 P/m² (within 0.10 for
    # RiMEA 4), Seyfried 0.604 m/s at 1 P/m (within 0.15 for RiMEA 16), 0.454 m/s apart.
    plane = crowd.run_periodic(1.0, model="speed", **dynamics)["velocity"]
    line = crowd.run_single_file(1.0, model="speed", **dynamics)["velocity"]
    assert plane == pytest.approx(line, abs=0.01), (plane, line)
    weidmann, seyfried = float(crowd.weidmann_speed(1.0)), float(crowd.seyfried_single_file_speed(1.0))
    assert weidmann - 0.10 > seyfried + 0.15
    # so each parameter set meets one criterion at most: the defaults Weidmann's, Seyfried's his
    assert not (abs(plane - weidmann) <= 0.10 and abs(line - seyfried) <= 0.15), (plane, line)


def test_the_recorded_rimea_table_holds_every_check_for_every_model():
    # docs/crowd.md shows docs/results/rimea.json (tests/test_result_tables.py checks the block);
    # here: the recorded table has a column per model and says yes or NO in each cell.
    from pathlib import Path

    from antmarch.agents.output.tables import load_table

    table = load_table(Path(__file__).resolve().parent.parent / "docs" / "results" / "rimea.json")
    assert list(table.columns) == ["check", "criterion", *MODELS]
    assert len(table.rows) >= 12
    assert all(cell.endswith((": yes", ": NO")) for row in table.rows for cell in row[2:])
    tests = " ".join(row[0] for row in table.rows)
    for n in (1, 4, 6, 7, 9, 10, 11, 12, 15, 16):
        assert f"RiMEA {n}:" in tests, n
