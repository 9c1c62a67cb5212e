"""The fundamental diagram (RiMEA 4) and single file (RiMEA 16's ring), and the empirical curves
they are read against (Weidmann's, the SFPE handbook's, Seyfried's single-file line).

:func:`fd_corridor_scene` is a 40 m x 4 m corridor with a 10 m measurement area in its middle;
:func:`run_fundamental_diagram` makes it periodic (``reset(options={"periodic": ...})``) and
fills it on a lattice at each density, which the corridor then holds, to read speed against
density beside Weidmann's curve.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from antmarch.envs.crowd.params import PedestrianParams
from antmarch.envs.evacuation.validation.rimea import crowd_env, rect
from antmarch.planners.errors import InputError

__all__ = [
    "FD_PERIOD",
    "corridor_lattice",
    "fd_corridor_scene",
    "run_fundamental_diagram",
    "run_periodic",
    "run_single_file",
    "seyfried_single_file_speed",
    "sfpe_speed",
    "weidmann_speed",
    "worst_overlap",
]


def fd_corridor_scene(length: float = 40.0, width: float = 4.0) -> dict:
    """A corridor ``length`` x ``width`` m, exit at the east end, a 10 m area in the middle."""
    mid = length / 2
    return {
        "name": "fundamental diagram corridor",
        "bounds": [0, 0, length + 1.0, width],
        "obstacles": [],
        "start": [1, width / 2],
        "goal": [length + 0.75, width / 2],
        "exits": [{"name": "end", "polygon": rect(length + 0.5, 0, length + 1.0, width)}],
        "measure": [{"name": "middle", "polygon": rect(mid - 5, 0, mid + 5, width)}],
    }


def weidmann_speed(density):
    """Weidmann's (1993) speed-density relation, m/s: v0 (1 - exp(-gamma (1/rho - 1/rho_max)))
    with v0 = 1.34 m/s, gamma = 1.913 P/m², rho_max = 5.4 P/m²."""
    rho = np.asarray(density, dtype=np.float64)
    with np.errstate(divide="ignore"):
        v = 1.34 * (1.0 - np.exp(-1.913 * (1.0 / rho - 1.0 / 5.4)))
    return np.clip(v, 0.0, None)


def sfpe_speed(density):
    """The SFPE handbook's speed-density relation for level walkways, m/s: k (1 - a rho) with
    k = 1.40 m/s and a = 0.266 m²/P, at most 0.85 k (its free speed, below 0.54 P/m²), 0 from
    1 / a = 3.76 P/m² on."""
    rho = np.asarray(density, dtype=np.float64)
    return np.clip(1.40 * (1.0 - 0.266 * rho), 0.0, 0.85 * 1.40)


FD_PERIOD = (0.5, 40.5)  # m, the periodic strip of fd_corridor_scene (a radius clear of its ends)


def corridor_lattice(
    density: float, period: tuple[float, float] = FD_PERIOD, width: float = 4.0, body: float = 0.5
) -> np.ndarray:
    """(n, 2) people on a triangular lattice over the periodic strip ``period`` x [0, ``width``] at
    ``density`` P/m² (to the rounding of whole people), rows a radius clear of the side walls;
    ``body`` (m) is the closest two centres may be (2 radius)."""
    length = period[1] - period[0]
    a = math.sqrt(2.0 / (math.sqrt(3.0) * density))  # spacing of a triangular lattice at the density
    rows = max(int(width / (a * math.sqrt(3.0) / 2.0)), 1)
    dy = width / rows
    if dy < body:
        raise InputError(
            f"density: {density} P/m² needs rows {dy:.3g} m apart, closer than a body ({body:g} m)"
        )
    ncol = max(int(round(length * density * dy)), 1)
    dx = length / ncol
    if dx < body:
        raise InputError(
            f"density: {density} P/m² needs people {dx:.3g} m apart in a row, closer than a body ({body:g} m)"
        )
    pts = np.array([((c + 0.5 * (r % 2)) * dx, (r + 0.5) * dy) for r in range(rows) for c in range(ncol)])
    pts[:, 0] = period[0] + np.mod(pts[:, 0], length)
    return pts


def run_periodic(density: float, warmup: float = 10.0, window: float = 20.0, **dynamics: Any) -> dict:
    """One held density: the 40 m x 4 m corridor, periodic in x, filled on a lattice, everyone
    walking east at the desired speed for ``warmup`` + ``window`` s. Returns the area's reading
    over the window (``density`` P/m², unsigned ``speed`` and signed ``velocity`` m/s), the mean
    x-velocity of everyone over the window read from their positions (``vx``, m/s, signed), the
    worst overlap of two bodies (m) seen at the end of a step and the ``people``."""
    length = FD_PERIOD[1] - FD_PERIOD[0]
    steps = int(round((warmup + window) / 0.1))
    radius = PedestrianParams(**dynamics).radius
    pts = corridor_lattice(density, body=2 * radius)
    env = crowd_env(fd_corridor_scene(), len(pts), max_cycles=steps + 1, dynamics=dynamics)
    env.reset(seed=0, options={"positions": pts, "periodic": list(FD_PERIOD)})
    u = env.unwrapped
    frac = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    worst = 0.0
    x = u.positions[:, 0].copy()
    walked = np.zeros(len(x))  # m east, across the seam as walked
    at_warmup = walked
    for step in range(steps):
        d, _ = u.distance_field_direction(u.positions[u.live_indices])
        u.step_arrays((d * frac).astype(np.float32))
        worst = max(worst, worst_overlap(u.positions[u.live_indices], radius, length))
        jump = u.positions[:, 0] - x
        walked = walked + jump - length * np.round(jump / length)
        x = u.positions[:, 0].copy()
        if step + 1 == int(round(warmup / 0.1)):
            at_warmup = walked
    s = u.measurements(warmup, warmup + window)["areas"]["middle"]
    return {
        "set": density,
        "density": s["density"],
        "speed": s["speed"],
        "velocity": s["velocity"],
        "vx": float((walked - at_warmup).mean() / window),
        "overlap": worst,
        "people": len(pts),
    }


def run_fundamental_diagram(
    densities=(0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0), warmup: float = 10.0, window: float = 20.0, **dynamics
) -> list[dict]:
    """Speed against density (RiMEA 4) at held densities (:func:`run_periodic` at each): read in
    the 10 m area in the corridor's middle over ``window`` s after ``warmup`` s. Returns per
    density the set and measured density (P/m²), speed (m/s, unsigned), velocity along the
    walking direction (m/s, signed) and specific flow (density x velocity, P/(m s)), and the
    worst overlap of two bodies (m) seen at the end of a step."""
    out = []
    for rho in densities:
        r = run_periodic(rho, warmup, window, **dynamics)
        r["specific_flow"] = r["density"] * r["velocity"]
        out.append(r)
    return out


def seyfried_single_file_speed(density):
    """Seyfried et al. (2005, J. Stat. Mech. P10002) single file: the length a person needs,
    1 / rho (m), grows linearly with its speed, 1 / rho = 0.36 m + 1.06 s * v; so
    v = (1 / rho - 0.36) / 1.06 m/s (``density`` in P/m), at most the free speed 1.34 m/s."""
    rho = np.asarray(density, dtype=np.float64)
    return np.clip((1.0 / rho - 0.36) / 1.06, 0.0, 1.34)


SINGLE_FILE = {"length": 20.0, "width": 0.7}  # m: a ring too narrow to pass in (RiMEA 16's 1D case)


def run_single_file(
    density: float, warmup: float = 20.0, window: float = 30.0, seed: int = 0, **dynamics: Any
) -> dict:
    """RiMEA 16's one-dimensional ring, as far as it is built without its data files: a corridor
    20 m long and 0.7 m wide, periodic in x, so narrow that nobody passes anyone, holds
    ``density`` P/m of people spaced evenly (seeded jitter of up to 2 cm), everyone walking east
    at the desired speed. Returns the ``density`` (P/m), the mean speed (``velocity``, m/s,
    signed, read from the positions over ``window`` s after ``warmup`` s), the ``people`` and
    whether they are still in their starting order round the ring (``order_kept``)."""
    length, width = SINGLE_FILE["length"], SINGLE_FILE["width"]
    period = (0.5, 0.5 + length)
    n = int(round(density * length))
    radius = PedestrianParams(**dynamics).radius
    gap = length / n
    if gap < 2 * radius + 0.04:
        raise InputError(
            f"density: {density} P/m puts people {gap:.3g} m apart, less than a body and the jitter"
        )
    jitter = np.random.default_rng(seed).uniform(-0.02, 0.02, n)
    pts = np.column_stack([period[0] + (np.arange(n) + 0.5) * gap + jitter, np.full(n, width / 2)])
    steps = int(round((warmup + window) / 0.1))
    env = crowd_env(fd_corridor_scene(length, width), n, max_cycles=steps + 1, dynamics=dynamics)
    env.reset(seed=seed, options={"positions": pts, "periodic": list(period)})
    u = env.unwrapped
    act = np.zeros((n, 2), dtype=np.float32)
    act[:, 0] = u.config.dynamics.desired_speed / u.config.dynamics.max_speed
    x = u.positions[:, 0].copy()
    walked = np.zeros(n)
    at_warmup = walked
    for step in range(steps):
        u.step_arrays(act)
        jump = u.positions[:, 0] - x
        walked = walked + jump - length * np.round(jump / length)
        x = u.positions[:, 0].copy()
        if step + 1 == int(round(warmup / 0.1)):
            at_warmup = walked
    order = np.argsort(np.mod(u.positions[:, 0] - period[0], length))
    return {
        "density": n / length,
        "velocity": float((walked - at_warmup).mean() / window),
        "people": n,
        # the people round the ring in the order they started in (no one passed anyone)
        "order_kept": bool(np.all(np.mod(np.diff(order), n) == 1)),
    }


def worst_overlap(pos: np.ndarray, radius: float, period: float | None = None) -> float:
    """The largest overlap 2 radius - d (m) of two bodies at ``pos`` (x periodic over ``period``),
    over all pairs (a check independent of the env's neighbour grid)."""
    worst = 0.0
    for a in range(0, len(pos), 256):  # blocks of rows against all, so memory stays small
        d = pos[a : a + 256, None, :] - pos[None, :, :]
        if period is not None:
            d[..., 0] -= period * np.round(d[..., 0] / period)
        d2 = (d * d).sum(axis=2)
        rows = np.arange(a, min(a + 256, len(pos)))
        d2[rows - a, rows] = np.inf  # not a body against itself
        worst = max(worst, 2 * radius - float(np.sqrt(d2.min())))
    return worst
