"""What the fuzz tests share (tests/test_fuzz.py, tests/test_fuzz_episodes.py): the per-case time
limit, the check that a refusal names its field, and the values users get wrong."""

from __future__ import annotations

import contextlib
import re
import signal

from hypothesis import HealthCheck, event
from hypothesis import strategies as st

CASE_S = 30  # s, the longest one generated case may take (most take milliseconds; CI machines are shared)
# "obstacles[2].polygon: ...", "sensors.field_cell: ...", "n_ants * n_iterations: ...", "terrain spec: ..."
# (after the file, when one was read: "/tmp/x.npy: cell_size: ...")
FIELD = re.compile(r"^(\S+\.(npy|csv|png|tiff?|json): )?[A-Za-z_][\w\[\]\.,* ]{0,60}?: ")
FUZZ = dict(
    deadline=None,  # the per-case alarm below bounds the time, not hypothesis' deadline
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
)


class CaseTimeout(Exception):
    pass


@contextlib.contextmanager
def time_limit(seconds: float = CASE_S):
    def _raise(signum, frame):
        raise CaseTimeout(f"case ran past {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def outcome(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, or None when it raised a ValueError that names a field."""
    with time_limit():
        try:
            out = fn(*args, **kwargs)
        except ValueError as exc:
            assert FIELD.match(str(exc)), f"a ValueError that names no field: {exc}"
            event(f"refused: {str(exc).split(':')[0]}")
            return None
    event(f"accepted: {getattr(fn, '__name__', 'call')}")
    return out


# Values users get wrong: wrong types, the edges of float64, huge integers, nesting.
ODD = st.one_of(
    st.sampled_from(
        [0, -1, 1e-300, 1e-12, 1e300, -1e308, 1e308, 10**400, float("nan"), float("inf"), True, False, None]
    ),
    st.sampled_from(["", "0", "200", "x", [], {}, [[]], [[[1.0]]], [1.0], [1, 2, 3], [True, 1], ["0", "0"]]),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
)
SIZES = st.sampled_from([1e-6, 1e-3, 0.3, 1.0, 7.0, 100.0, 1e4, 1e9, 1e300])
