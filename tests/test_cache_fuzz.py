"""Fuzzed kernel-cache states (antmarch.planners.jit): whatever is left in or in place of the cache
folder, ``antmarch plan2d --method dijkstra --json`` exits 0 with the clean cache's results.

The states: files of the kernels plan2d loads cut short, emptied, overwritten with garbage or
deleted, in any mix; the folder missing; a file in its place or above it. Derandomised and few
examples (each is a subprocess run of the command), so the run is cheap and the same every time.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_cache import package_cache_files, result_of, run, warm_cache

# The kernels ``plan2d --method dijkstra`` calls (their callees are compiled into them).
LOADED = (
    "rings._orient_holes",
    "rings._holes_simple_and_disjoint",
    "geometry.point_free",
    "geometry._segments_free",
    "ksp._dijkstra_csr",
    "optimal2d._visibility_path",
)

damage = st.tuples(
    st.sampled_from(LOADED),
    st.sampled_from(["nbi", "nbc"]),
    st.one_of(
        st.tuples(st.just("truncate"), st.floats(0.0, 0.99)),
        st.tuples(st.just("garbage"), st.binary(min_size=0, max_size=64)),
        st.tuples(st.just("delete"), st.none()),
    ),
)
states = st.one_of(
    st.tuples(st.just("damaged"), st.lists(damage, min_size=1, max_size=4)),
    st.tuples(st.sampled_from(["missing", "file", "under_a_file"]), st.none()),
)


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    return warm_cache(tmp_path_factory)


def _apply(state, warm_folder: Path, base: Path) -> Path:
    kind, damages = state
    cache = base / "cache"
    if kind == "missing":
        return base / "not" / "there"
    if kind in ("file", "under_a_file"):
        cache.write_bytes(b"\x80\x05 not a folder")
        return cache if kind == "file" else cache / "numba"
    shutil.copytree(warm_folder, cache)
    for name, ext, (op, arg) in damages:
        for victim in sorted(cache.rglob(f"{name}-*.{ext}")):
            if op == "delete":
                victim.unlink()
            elif op == "truncate":
                data = victim.read_bytes()
                victim.write_bytes(data[: int(len(data) * arg)])
            else:
                victim.write_bytes(arg)
    return cache


@pytest.mark.slow
@settings(
    max_examples=8,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(state=states)
def test_any_cache_state_gives_the_clean_results(warm, state):
    warm_folder, expected = warm
    base = Path(tempfile.mkdtemp(prefix="antmarch-cache-fuzz-"))
    try:
        cache = _apply(state, warm_folder, base)
        done = run(cache)  # asserts exit 0
        assert result_of(done) == expected, done.stderr
        assert "Traceback" not in done.stderr, done.stderr
        assert package_cache_files() == [], "numba cache files beside the installed modules"
    finally:
        shutil.rmtree(base)
