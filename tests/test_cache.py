"""The kernel cache never stops a run (antmarch.planners.jit): a missing, unusable, read-only or
damaged cache folder gives the same results as a clean one, says what it did on stderr, and
nothing is ever written beside the installed modules.

Each case runs ``antmarch plan2d --method dijkstra --json`` (a few kernels) in a subprocess, on a
copy of one warm cache made once for the module.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from antmarch.planners import jit
from antmarch.planners.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
COMMAND = [sys.executable, "-m", "antmarch.agents.cli.main", "plan2d", "--method", "dijkstra", "--json"]
PACKAGE_FOLDERS = ("planners", "envs", "agents")


def package_cache_files() -> list[Path]:
    return [
        p for folder in PACKAGE_FOLDERS for ext in ("nbi", "nbc") for p in (ROOT / folder).rglob(f"*.{ext}")
    ]


def run(cache: Path | str, user: str | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, ANTMARCH_CACHE_DIR=str(cache))
    env.pop("NUMBA_CACHE_DIR", None)
    prefix = []
    if user is not None:
        prefix = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups"]
        env["HOME"] = str(cwd)
    done = subprocess.run(prefix + COMMAND, env=env, capture_output=True, text=True, timeout=600, cwd=cwd)
    assert done.returncode == 0, done.stderr
    return done


def result_of(done: subprocess.CompletedProcess) -> dict:
    out = json.loads(done.stdout)
    for res in out["results"].values():
        res.pop("elapsed_s")
    return out


def warm_cache(tmp_path_factory) -> tuple[Path, dict]:
    """A warm cache and the results of a run on it."""
    folder = tmp_path_factory.mktemp("warm") / "cache"
    done = run(folder)
    assert "compiling kernels once for this machine, about 15 s" in done.stderr  # plan2d's own estimate
    assert list(folder.rglob("*.nbi"))
    return folder, result_of(done)


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    return warm_cache(tmp_path_factory)


def copy_of(warm_folder: Path, where: Path) -> Path:
    shutil.copytree(warm_folder, where)
    return where


def files_of(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_a_warm_cache_is_silent_and_gives_the_same_results(warm, tmp_path):
    folder, expected = warm
    done = run(copy_of(folder, tmp_path / "c"))
    assert "antmarch:" not in done.stderr, done.stderr
    assert result_of(done) == expected


@pytest.mark.slow
def test_a_missing_folder_is_created(warm, tmp_path):
    _, expected = warm
    cache = tmp_path / "not" / "yet" / "there"
    done = run(cache)
    assert f"cached in {cache}" in done.stderr
    assert result_of(done) == expected
    assert list(cache.rglob("*.nbi"))


@pytest.mark.slow
@pytest.mark.parametrize("where", ["file", "under_a_file"])
def test_a_file_in_place_of_the_folder_compiles_in_memory_and_writes_nothing(warm, tmp_path, where):
    _, expected = warm
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    cache = a_file if where == "file" else a_file / "cache"
    before = package_cache_files()
    done = run(cache)
    assert result_of(done) == expected
    assert (
        f"compiling kernels in memory for this run, about 15 s: the cache {cache} is not usable"
        in done.stderr
    )
    assert "cached in" not in done.stderr  # the file is not named as the cache
    assert a_file.read_text() == "not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert package_cache_files() == before == [], "numba cache files beside the installed modules"


@pytest.mark.slow
@pytest.mark.parametrize(
    "damage",
    ["truncate_data", "truncate_index", "garbage_index", "garbage_data", "empty_index"],
)
def test_a_damaged_file_compiles_again_and_is_replaced(warm, tmp_path, damage):
    folder, expected = warm
    cache = copy_of(folder, tmp_path / "c")
    kind = "nbc" if damage.endswith("data") else "nbi"
    victim = sorted(cache.rglob(f"ksp._dijkstra_csr-*.{kind}"))[0]
    data = victim.read_bytes()
    if damage.startswith("truncate"):
        victim.write_bytes(data[: len(data) // 3])
    elif damage.startswith("garbage"):
        victim.write_bytes(b"\x80\x05garbage" + bytes(range(256)))
    else:
        victim.write_bytes(b"")
    done = run(cache)
    assert result_of(done) == expected
    assert "ignored a damaged kernel cache file" in done.stderr and str(victim) in done.stderr, done.stderr
    assert "compile again and replace it" in done.stderr
    again = run(cache)  # repaired: the next run loads everything
    assert "antmarch:" not in again.stderr, again.stderr
    assert result_of(again) == expected


def test_a_read_only_warm_cache_is_used(warm):
    """A warm cache that this user cannot write (one baked into an image, say) is read as it is.

    Tests run as root, and root writes through any mode bits, so chmod alone proves nothing:
    as root the run is made as the unprivileged user ``nobody`` (setpriv), for whom the mode bits
    hold; that is the read-only folder a real user meets. Any other user is stopped by chmod alone.
    The folder is a fresh temporary one outside pytest's private tmp tree, which nobody could not
    enter.
    """
    folder, expected = warm
    user = _unprivileged_user()
    base = Path(tempfile.mkdtemp(prefix="antmarch-ro-cache-"))
    try:
        base.chmod(0o755)
        cache = copy_of(folder, base / "cache")
        # Drop the files of one kernel that plan2d calls: it compiles, in memory, and the notice says why
        # it is not saved.
        dropped = sorted(cache.rglob("ksp._dijkstra_csr-*"))
        for p in dropped:
            p.unlink()
        snapshot = files_of(cache)
        _make_read_only(cache)
        done = run(cache, user=user, cwd=base)
        assert result_of(done) == expected
        assert f"compiling kernels missing from the read-only cache {cache}" in done.stderr, done.stderr
        assert "in memory for this run" in done.stderr
        assert "cached in" not in done.stderr
        assert files_of(cache) == snapshot  # nothing written, nothing elsewhere either
        assert sorted(p.name for p in base.iterdir()) == ["cache"]
        # The other kernels came from the read-only folder: one compile only, the dropped one's.
        # (the notice, then the closing line that counts what compiled: nothing else)
        assert done.stderr.count("antmarch:") == 2, done.stderr
        assert "antmarch: compiled 1 kernel in " in done.stderr, done.stderr
    finally:
        for p in [base, *base.rglob("*")]:
            if p.is_dir():
                p.chmod(0o755)
        shutil.rmtree(base)


def test_a_damaged_file_in_a_read_only_cache_names_the_folder_to_delete(warm):
    folder, expected = warm
    user = _unprivileged_user()
    base = Path(tempfile.mkdtemp(prefix="antmarch-ro-cache-"))
    try:
        base.chmod(0o755)
        cache = copy_of(folder, base / "cache")
        victim = sorted(cache.rglob("ksp._dijkstra_csr-*.nbc"))[0]
        victim.write_bytes(victim.read_bytes()[:100])
        _make_read_only(cache)
        done = run(cache, user=user, cwd=base)
        assert result_of(done) == expected
        assert f"delete the folder {victim.parent} to clear it" in done.stderr, done.stderr
    finally:
        for p in [base, *base.rglob("*")]:
            if p.is_dir():
                p.chmod(0o755)
        shutil.rmtree(base)


def _unprivileged_user() -> str | None:
    """``nobody``'s uid when running as root (None otherwise); skips, naming the fix, where nobody
    could not import the checkout (a clone inside a folder only root may enter)."""
    if os.geteuid() != 0:
        return None
    if shutil.which("setpriv") is None:
        pytest.skip("running as root, and setpriv (util-linux) is missing: apt-get install -y util-linux")
    for parent in ROOT.parents:
        if not parent.stat().st_mode & stat.S_IXOTH:
            pytest.skip(
                f"the checkout is inside {parent}, which only its owner may enter: chmod o+x {parent}"
            )
    return "65534"  # nobody


def _make_read_only(folder: Path) -> None:
    for p in [*folder.rglob("*"), folder]:
        p.chmod(0o555 if p.is_dir() else 0o444)
    assert not folder.stat().st_mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH)


def test_cold_start_estimate_is_scoped_and_checked():
    from antmarch.planners import jit

    assert jit._estimate_s == jit.COLD_START_ESTIMATE_S
    with jit.cold_start_estimate(7):
        assert jit._estimate_s == 7
    assert jit._estimate_s == jit.COLD_START_ESTIMATE_S
    for bad in (True, -1, "10", float("nan")):
        with pytest.raises(InputError, match="seconds"):
            with jit.cold_start_estimate(bad):
                pass


def test_the_stamp_covers_every_module_of_the_package(tmp_path):
    """A kernel inlines the kernels it calls, so its entry must go stale when any module changes,
    not only its own file: the digest of the package's sources is part of every stamp."""
    from antmarch.planners import jit

    for sub in PACKAGE_FOLDERS:
        (tmp_path / sub / "deep").mkdir(parents=True)
        (tmp_path / sub / "deep" / "m.py").write_text("x = 1\n")
    before = jit.kernel_sources_digest.__wrapped__(tmp_path)
    (tmp_path / "envs" / "deep" / "m.py").write_text("x = 2\n")
    assert jit.kernel_sources_digest.__wrapped__(tmp_path) != before
    (tmp_path / "envs" / "deep" / "m.py").write_text("x = 1\n")
    assert jit.kernel_sources_digest.__wrapped__(tmp_path) == before
    (tmp_path / "agents" / "deep" / "n.py").write_text("")
    assert jit.kernel_sources_digest.__wrapped__(tmp_path) != before


@pytest.mark.slow
def test_a_warm_cache_of_other_sources_compiles_again(warm, tmp_path):
    """The warm cache, read by a process whose package differs (its digest patched, as after an
    upgrade or an edit of a module a kernel inlined): every kernel compiles again, the same."""
    folder, expected = warm
    cache = copy_of(folder, tmp_path / "c")
    code = (
        "import functools, sys; import antmarch.planners.jit as j; "
        "j.kernel_sources_digest = functools.cache(lambda root=None: 'another package'); "
        "from antmarch.agents.cli.main import main; sys.exit(main(sys.argv[1:]))"
    )
    env = dict(os.environ, ANTMARCH_CACHE_DIR=str(cache))
    env.pop("NUMBA_CACHE_DIR", None)
    done = subprocess.run(
        [sys.executable, "-c", code, *COMMAND[3:]], env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    # the notice is once per folder (see the next test), so the index files tell: each was rewritten
    # with the other stamp
    before, after = files_of(folder), files_of(cache)
    index = [name for name in before if name.endswith(".nbi")]
    assert index and all(after[name] != before[name] for name in index)
    assert result_of(done) == expected


@pytest.mark.slow
def test_the_notice_is_shown_once_per_cache_folder_and_says_what_compiling_took(warm, tmp_path):
    _, expected = warm
    cache = tmp_path / "cold"
    first = run(cache)
    assert first.stderr.count("compiling kernels once for this machine") == 1, first.stderr
    assert re.search(
        r"antmarch: compiled \d+ kernels? in \d+\.\d s; later runs load them from the cache", first.stderr
    )
    assert (cache / jit.NOTICE_MARKER).is_file()
    # the kernels gone but the marker kept (what a second process of a parallel cold run sees):
    # they compile again, into the cache, without a second notice
    for kernel_file in [*cache.rglob("*.nbi"), *cache.rglob("*.nbc")]:
        kernel_file.unlink()
    again = run(cache)
    assert "antmarch:" not in again.stderr, again.stderr
    assert list(cache.rglob("*.nbi"))
    assert result_of(again) == expected
