"""What the command line says: help without markup, errors in the user's own flags, refusals before
the work, nothing half-written when it is stopped."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from antmarch.agents.cli import main as cli
from antmarch.agents.evaluation.scenarios import in_flags
from antmarch.agents.output import interrupts
from antmarch.agents.output.files import atomic_output, check_output
from antmarch.agents.output.media import write_animation


@pytest.mark.parametrize("command", list(cli.COMMANDS))
def test_help_has_no_docstring_markup(command):
    parser = cli.build_parser(command)
    sub = parser._subparsers._group_actions[0].choices[command]
    text = sub.format_help()
    for markup in ("``", ":mod:", ":func:", ":class:", "%%"):
        assert markup not in text, f"antmarch {command} --help shows {markup!r}:\n{text}"


def test_compare_help_says_95_percent():
    parser = cli.build_parser("compare")
    text = parser._subparsers._group_actions[0].choices["compare"].format_help()
    assert "95% CI" in text.replace("\n", " ")


@pytest.mark.parametrize("command", ["plan2d", "plan3d", "compare"])
def test_plot_help_says_missing_folders_are_created(command):
    parser = cli.build_parser(command)
    text = " ".join(parser._subparsers._group_actions[0].choices[command].format_help().split())
    assert "must exist" not in text
    assert "missing folders are created" in text


def test_plain_keeps_the_name_a_role_points_to():
    assert cli.plain("see :mod:`antmarch.agents.benchmark.envs` and :func:`~a.b.run`, ``x``") == (
        "see antmarch.agents.benchmark.envs and run, x"
    )


def test_errors_name_the_flags_not_the_python_arguments(capsys):
    rc = cli.main(["rollout", "--env", "evacuation", "--agents", "100000"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("antmarch rollout: error: "), err
    assert "n_groups" not in err and "n_followers" not in err
    assert "--groups" in err and "--agents" in err


def test_in_flags_maps_whole_words_only():
    assert in_flags("n_groups: too many; lower n_groups or n_followers") == (
        "--groups: too many; lower --groups or --agents"
    )
    assert in_flags("my_n_groups stays") == "my_n_groups stays"


def test_unknown_terrain_names_its_field_once(capsys):
    rc = cli.main(["rollout", "--env", "mountain-march", "--terrain", "nosuch"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "terrain: unknown name 'nosuch'" in err
    assert "terrain: terrain:" not in err


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["rollout", "--gif", "{file}/x.gif"], "--gif"),
        (["rollout", "--gif", "{dir}"], "--gif"),
        (["rollout", "--gif", "{dir}/x.png"], "--gif"),
        (["compare", "--csv", "{file}/sub/x.csv"], "--csv"),
        (["compare", "--plot", "{dir}"], "--plot"),
        (["plan2d", "--plot", "{file}/x.png"], "--plot"),
        (["plan3d", "--plot", "{dir}/x.jpg"], "--plot"),
    ],
)
def test_unwritable_outputs_are_refused_before_the_work(tmp_path, capsys, argv, flag):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    argv = [a.format(file=a_file, dir=tmp_path) for a in argv]
    start = time.perf_counter()
    rc = cli.main(argv)
    elapsed = time.perf_counter() - start
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith(f"antmarch {argv[0]}: error: {flag}:"), err
    assert err.count("\n") == 1, err  # one line, no traceback
    assert elapsed < 5, f"the refusal took {elapsed:.1f} s: it came after the work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_check_output_creates_missing_folders(tmp_path):
    out = check_output(tmp_path / "new" / "deeper" / "x.csv", "--csv", (".csv",))
    assert out.parent.is_dir() and list(out.parent.iterdir()) == []


def test_check_output_probe_failure_is_one_clear_error(tmp_path, monkeypatch):
    """Whatever the reason a file cannot be made there (a read-only folder, a full disk), the refusal
    names the flag and the folder. As root, permissions do not stop a write, so the probe is forced to fail."""
    import antmarch.agents.output.files as files

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(files.tempfile, "mkstemp", refuse)
    with pytest.raises(ValueError, match=r"--gif: cannot write in .*: Permission denied"):
        check_output(tmp_path / "x.gif", "--gif", (".gif",))


class _TermDuringWrite(list):
    """Frames whose reading sends SIGTERM to this process halfway, as `kill` would during the write."""

    def __iter__(self):
        for k, frame in enumerate(list.__iter__(self)):
            if k == len(self) // 2:
                os.kill(os.getpid(), signal.SIGTERM)
            yield frame


def test_sigterm_during_a_write_leaves_no_temporary_file(tmp_path):
    previous = signal.signal(signal.SIGTERM, interrupts.on_sigterm)
    try:
        frames = _TermDuringWrite(np.full((8, 8, 3), 10 * i, dtype=np.uint8) for i in range(20))
        with pytest.raises(SystemExit) as stopped:
            write_animation(frames, tmp_path / "x.gif", fps=10)
        assert stopped.value.code == 128 + signal.SIGTERM
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert list(tmp_path.iterdir()) == []


def _wait_until_sigterm_is_caught(pid: int, timeout: float = 120.0) -> None:
    """Wait until the process has its SIGTERM handler (bit 15 of SigCgt in /proc/PID/status)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = open(f"/proc/{pid}/status").read()
        caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), 16)
        if caught & (1 << (signal.SIGTERM - 1)):
            return
        time.sleep(0.05)
    raise AssertionError(f"process {pid} installed no SIGTERM handler in {timeout} s")


def test_sigterm_ends_a_rollout_without_output_or_traceback(tmp_path):
    out = tmp_path / "x.gif"
    proc = subprocess.Popen(
        [sys.executable, "-m", "antmarch.agents.cli.main", "rollout", "--gif", str(out), "--agents", "5"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_until_sigterm_is_caught(proc.pid)
    time.sleep(1.0)  # into the run
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_interrupt_inside_a_kernel_is_recognised():
    """numba turns a Ctrl-C inside a kernel into SystemError with the KeyboardInterrupt as its context."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(...) returned a result with an exception set") from None
    except SystemError as exc:
        assert exc.__context__ is not None
        assert interrupts.is_ctrl_c(exc)
    assert not interrupts.is_ctrl_c(SystemError("a real one"))


class _StopInFinalizer:
    """An object whose finalizer raises ``stop``, as a signal handler does when it runs inside one."""

    def __init__(self, stop: BaseException) -> None:
        self.stop = stop

    def __del__(self):
        raise self.stop


def test_a_stop_swallowed_by_a_finalizer_is_raised_at_the_next_safe_point(tmp_path, capsys):
    hook = sys.unraisablehook
    try:
        interrupts.install()
        _StopInFinalizer(SystemExit(128 + signal.SIGTERM))  # Python swallows it on the spot
        interrupts_seen = capsys.readouterr().err
        target = tmp_path / "out.json"
        with pytest.raises(SystemExit) as stopped:
            with atomic_output(target) as tmp:
                open(tmp, "w").write("{}")
        assert stopped.value.code == 128 + signal.SIGTERM
        interrupts.raise_if_interrupted()  # raised once only
        _StopInFinalizer(KeyboardInterrupt())
        with pytest.raises(KeyboardInterrupt):
            interrupts.raise_if_interrupted()
    finally:
        sys.unraisablehook = hook
    assert "Traceback" not in interrupts_seen and "Exception ignored" not in interrupts_seen
    assert list(tmp_path.iterdir()) == []


def test_other_errors_in_finalizers_are_still_reported():
    seen = []
    hook = sys.unraisablehook
    try:
        sys.unraisablehook = seen.append
        interrupts.install()
        _StopInFinalizer(RuntimeError("broken finalizer"))
        interrupts.raise_if_interrupted()
    finally:
        sys.unraisablehook = hook
    assert [type(u.exc_value) for u in seen] == [RuntimeError]


def test_a_swallowed_stop_wins_over_the_error_it_caused():
    """numba, stopped inside a compile callback, later fails with an unrelated RuntimeError."""
    hook = sys.unraisablehook
    try:
        interrupts.install()
        with pytest.raises(SystemExit) as stopped:
            with interrupts.stops_first():
                _StopInFinalizer(SystemExit(128 + signal.SIGTERM))
                raise RuntimeError("no compiled object yet")
        assert stopped.value.code == 128 + signal.SIGTERM
        with pytest.raises(SystemExit):
            with interrupts.stops_first():
                _StopInFinalizer(SystemExit(128 + signal.SIGTERM))  # and over a result
        with pytest.raises(RuntimeError):
            with interrupts.stops_first():
                raise RuntimeError("a real error, with no stop")
    finally:
        sys.unraisablehook = hook


# Every subcommand, with and without --json: a refusal is one line on stderr naming the flag as
# typed, nothing on stdout, exit 2 ({missing} is a file that does not exist).
REFUSALS = [
    (["plan2d", "--seed", "-1"], "--seed: must be an integer >= 0, got -1"),
    (["plan2d", "--scene", "{missing}.json"], "scene: no such file"),
    (["plan3d", "--seed", "-1"], "--seed: must be"),
    (["plan3d", "--terrain", "{missing}.json"], "terrain: no such file"),
    (["rollout", "--seed", "-1"], "--seed: must be an integer >= 0, got -1"),
    (["rollout", "--team", "ppo:{missing}.zip"], "--team ppo:{missing}.zip: no such PPO model file"),
    (["compare", "--seed-offset", "-5"], "--seed-offset: must be an integer >= 0, got -5"),
    (["compare", "--workers", "0"], "--workers: must be an integer >= 1, got 0"),
    (["compare", "--address", "auto"], "--address: only with --executor ray"),
    (
        ["compare", "--policies", "random,ppo:{missing}.zip"],
        "--policies ppo:{missing}.zip: no such PPO model file",
    ),
    (
        ["bench", "--crowd", "--env", "mountain-march"],
        "--crowd: the crowd bench (RiMEA 9) runs on evacuation, not mountain-march",
    ),
    (["bench", "--runs", "1"], "--runs: medians need at least 3 runs, got 1"),
]


# A missing PPO file is refused as such only where the rl extra is installed (without it, the
# missing extra is what the refusal names: the test below).
_NEEDS_RL = ("ppo:",)


@pytest.mark.parametrize("json_flag", [[], ["--json"]], ids=["text", "json"])
@pytest.mark.parametrize(
    "argv, message",
    [
        pytest.param(
            argv,
            message,
            id=" ".join(argv),
            marks=[pytest.mark.rl] if any(k in a for a in argv for k in _NEEDS_RL) else [],
        )
        for argv, message in REFUSALS
    ],
)
def test_every_refusal_is_one_line_and_exit_2(tmp_path, capsys, argv, message, json_flag):
    missing = str(tmp_path / "missing")
    argv = [a.format(missing=missing) for a in argv] + json_flag
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    assert rc == 2, err
    assert out == ""
    assert err == f"antmarch {argv[0]}: error: {err.split('error: ', 1)[1]}" and err.count("\n") == 1, err
    assert message.format(missing=missing) in err, err
    assert "max_workers" not in err and "seed_offset" not in err


@pytest.mark.parametrize(
    "argv, module, install",
    [
        (["rollout", "--team", "ppo:x.zip"], "stable_baselines3", 'pip install torch==2.13.0 "antmarch[rl]"'),
        # torch alone missing: the rest of the extra must be there
        pytest.param(
            ["compare", "--policies", "ppo:x.zip"],
            "torch",
            'pip install torch==2.13.0 "antmarch[rl]"',
            marks=pytest.mark.rl("stable_baselines3", "supersuit"),
        ),
        (["compare", "--executor", "ray", "--policies", "random"], "ray", 'pip install "antmarch[ray]"'),
    ],
)
@pytest.mark.parametrize("json_flag", [[], ["--json"]], ids=["text", "json"])
def test_a_missing_extra_is_one_line_with_its_install_line(
    capsys, monkeypatch, argv, module, install, json_flag
):
    monkeypatch.setitem(sys.modules, module, None)  # makes `import module` raise ImportError
    rc = cli.main(argv + json_flag)
    out, err = capsys.readouterr()
    assert (rc, out) == (2, ""), err
    assert err.startswith(f"antmarch {argv[0]}: error: ") and err.count("\n") == 1, err
    assert install in err and f"missing {module}" in err and "Traceback" not in err


def test_a_missing_extra_in_a_fresh_process_has_no_traceback():
    code = (
        "import sys\n"
        "sys.modules['ray'] = None\n"
        "from antmarch.agents.cli.main import main\n"
        "sys.exit(main(['compare', '--executor', 'ray', '--json']))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    assert (
        done.stderr
        == 'antmarch compare: error: --executor ray: needs the ray extra (missing ray): pip install "antmarch[ray]"\n'
    )


@pytest.mark.parametrize("exc", ["ValueError('a numpy-style bug')", "RuntimeError('internal')"])
@pytest.mark.parametrize("json_flag", [[], ["--json"]], ids=["text", "json"])
def test_an_internal_error_keeps_its_traceback_and_exits_1(exc, json_flag):
    code = (
        "import sys\n"
        "import antmarch.agents.cli.plan2d as command\n"
        "def broken(args):\n"
        f"    raise {exc}\n"
        "command.run = broken\n"
        "from antmarch.agents.cli.main import main\n"
        f"sys.exit(main(['plan2d'] + {json_flag!r}))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 1, done.stderr
    assert done.stdout == ""
    assert "Traceback (most recent call last)" in done.stderr
    assert done.stderr.rstrip().endswith(exc.replace("('", ": ").replace("')", "")), done.stderr
    assert "error:" not in done.stderr.splitlines()[0]


def test_an_input_error_met_by_a_worker_task_is_a_refusal(capsys, monkeypatch):
    """A refusal raised inside a compare task is one line, not a TaskError traceback."""
    from antmarch.agents.evaluation import executors
    from antmarch.planners.errors import InputError

    def refuse(*args, **kwargs):
        raise executors.TaskError("task random/seed=0 failed: InputError: seed: bad") from InputError(
            "seed: bad"
        )

    import antmarch.agents.evaluation.compare as evaluation

    monkeypatch.setattr(evaluation, "run_tasks", refuse)
    rc = cli.main(["compare", "--policies", "random", "--seeds", "1", "--json"])
    out, err = capsys.readouterr()
    assert (rc, out) == (2, ""), err
    assert err == "antmarch compare: error: task random/seed=0 failed: InputError: seed: bad\n"


def test_a_task_error_from_a_bug_keeps_its_traceback(monkeypatch):
    from antmarch.agents.evaluation import executors

    def broken(*args, **kwargs):
        raise executors.TaskError("task random/seed=0 failed: ZeroDivisionError") from ZeroDivisionError()

    import antmarch.agents.evaluation.compare as evaluation

    monkeypatch.setattr(evaluation, "run_tasks", broken)
    with pytest.raises(executors.TaskError):
        cli.main(["compare", "--policies", "random", "--seeds", "1"])


def test_the_cli_passes_its_cold_start_estimate_without_poking_jit(monkeypatch):
    from antmarch.planners import jit

    seen = []
    monkeypatch.setattr(
        "antmarch.agents.cli.plan2d.run", lambda args: seen.append(jit._estimate_s) or {"results": {}}
    )
    assert cli.main(["plan2d", "--json"]) == 0
    assert seen == [cli.COLD_START_S["plan2d"]]
    assert jit._estimate_s == jit.COLD_START_ESTIMATE_S  # restored after the command


def test_missing_input_files_are_input_errors(tmp_path):
    """Scenes, terrains and PPO models that are not there are refusals (InputError) and still
    FileNotFoundError where they were one, so the CLI needs to catch InputError alone."""
    from antmarch.envs.scene import load_scene
    from antmarch.envs.terrains import load_heightmap_file, load_terrain_spec
    from antmarch.planners.errors import InputError, MissingExtraError, MissingFileError

    missing = tmp_path / "missing"
    for load, path in (
        (load_scene, f"{missing}.json"),
        (load_terrain_spec, f"{missing}.json"),
        (load_terrain_spec, f"{missing}.npy"),
        (load_heightmap_file, f"{missing}.csv"),
    ):
        with pytest.raises(InputError, match="no such file"):
            load(path)
    assert issubclass(MissingFileError, InputError) and issubclass(MissingFileError, FileNotFoundError)
    assert issubclass(MissingExtraError, InputError) and issubclass(MissingExtraError, ImportError)


@pytest.mark.rl
def test_a_missing_ppo_model_is_a_missing_file_error(tmp_path):
    from antmarch.agents.rl.sb3 import PPOPolicy, read_metadata
    from antmarch.planners.errors import MissingFileError

    for load in (PPOPolicy, read_metadata):
        with pytest.raises(MissingFileError, match="PPO model file not found"):
            load(tmp_path / "missing.zip")


def _parsers(parser, name="antmarch"):
    import argparse

    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {sub_name}")


def test_every_option_shows_its_default_and_no_parser_takes_a_prefix():
    for name, parser in _parsers(cli.build_parser()):
        assert parser.allow_abbrev is False, name
        for action in parser._actions:
            if not action.option_strings or action.dest == "help" or action.required:
                continue
            text = parser._get_formatter()._expand_help(action) if action.help else ""
            assert "default" in text, (
                f"{name} {action.option_strings[0]}: help {action.help!r} shows no default"
            )


@pytest.mark.parametrize(
    "argv, typed, meant",
    [
        (["rollout", "--grups", "2"], "--grups", "--groups"),
        (["rollout", "--agent", "5"], "--agent", "--agents"),  # a prefix is not taken as --agents
        (["compare", "--seed", "3"], "--seed", "--seeds"),
        (["benchmark", "run", "--out", "x", "--teems", "aco"], "--teems", "--teams"),
    ],
)
def test_a_mistyped_flag_is_refused_with_what_it_may_have_meant(argv, typed, meant, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"unrecognized arguments: {typed}" in err
    assert f"{typed}: did you mean {meant}" in err, err


def test_an_example_parser_takes_no_prefix_either(capsys):
    from antmarch.agents.evaluation.experiments import experiment_parser

    parser = experiment_parser("doc", "agents", "aco")
    with pytest.raises(SystemExit):
        parser.parse_args(["--seed", "3"])
    assert "--seed: did you mean --seeds?" in capsys.readouterr().err
    assert parser.parse_args(["--seeds", "3"]).seeds == 3


def test_the_first_progress_line_quotes_no_pace_and_later_ones_the_recent_pace():
    from antmarch.agents.cli.rollout import progress_line

    first = progress_line(1, 3000, 10, 10, None, 139.0)
    assert (
        first
        == "rollout: step 1 of at most 3000, 10 of 10 agents still walking (the first steps include compiling; the pace follows)"
    )
    assert " a step" not in first
    later = progress_line(401, 3000, 7, 10, (1, 139.0), 141.0)
    assert later.endswith("7 of 10 agents still walking, 5 ms a step over the last 400 steps"), later
    slow = progress_line(5, 3000, 7, 10, (1, 139.0), 151.0)
    assert slow.endswith("3 s a step over the last 4 steps"), slow


def test_plan2d_prints_the_textbook_sum_on_the_station_only(tmp_path, capsys):
    from antmarch.envs.scenes import __file__ as scenes_init

    station = Path(scenes_init).with_name("station.json")
    assert cli.main(["plan2d", "--method", "dijkstra"]) == 0
    assert "as the textbook sums them" in capsys.readouterr().out
    custom = json.loads(station.read_text())
    custom["name"] = "two doors"
    custom["start"] = [30.0, 170.0]
    (tmp_path / "mine.json").write_text(json.dumps(custom))
    assert cli.main(["plan2d", "--scene", str(tmp_path / "mine.json"), "--method", "dijkstra"]) == 0
    out = capsys.readouterr().out
    assert "dijkstra: " in out and " in total" in out
    assert "textbook" not in out and "last two legs" not in out, out
