"""Terrain sources: the built-in maps, a seeded generator, file loaders and the JSON terrain spec.

:func:`load_terrain_spec` loads a terrain with its start, goal and threats from any of them
(its docstring lists what ``spec`` may be, and the JSON terrain spec); ``load_terrain(spec)``
returns only the :class:`~antmarch.planners.terrain.Terrain`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from antmarch.envs.values import floats, parse_json, show
from antmarch.planners.budget import MAX_CELLS, check_budget
from antmarch.planners.errors import InputError
from antmarch.planners.terrain import Terrain, TerrainError
from antmarch.planners.threats import Threat, ThreatError
from antmarch.planners.validation import is_count, is_number

__all__ = [
    "MissingTerrainFile",
    "TerrainSpec",
    "builtin_terrains",
    "generate_terrain",
    "load_heightmap_file",
    "load_terrain",
    "load_terrain_spec",
]

_SPEC_KEYS = {
    "name",
    "heightmap",
    "cell_size",
    "origin",
    "height_scale",
    "height_offset",
    "start",
    "goal",
    "threats",
}
_THREAT_KEYS = {"position", "range", "hinder_strength", "eye_height", "name"}
_RAW_SUFFIXES = {".npy", ".csv", ".png", ".tif", ".tiff"}


class MissingTerrainFile(TerrainError, FileNotFoundError):
    """A terrain file that does not exist: a FileNotFoundError, and a ValueError naming the field."""


@dataclass(frozen=True)
class TerrainSpec:
    """A terrain with what a march on it needs: start, goal and sniper zones."""

    terrain: Terrain
    start: tuple[float, float] | None = None  # world (x, y), metres
    goal: tuple[float, float] | None = None  # world (x, y), metres
    threats: tuple[Threat, ...] = ()
    name: str = ""


def builtin_terrains() -> list[str]:
    """Names of the built-in terrain sources."""
    return ["paper", "generated:SEED"]


# ---------------------------------------------------------------------- built-ins
def _paper() -> TerrainSpec:
    ref = resources.files("antmarch.envs").joinpath("terrains_data/paper_21x21.csv")
    with resources.as_file(ref) as path:
        heights = np.loadtxt(path, delimiter=",")
    t = Terrain(heights, 1000.0, (1000.0, 1000.0), "paper")
    return TerrainSpec(t, start=(1000.0, 10000.0), goal=(21000.0, 8000.0), name="paper")


def generate_terrain(
    seed: int,
    size: int = 211,
    cell_size: float = 100.0,
    relief: float | None = None,
    roughness: float = 0.6,
    base: float = 200.0,
) -> Terrain:
    """A seeded diamond-square heightmap of ``size`` x ``size`` nodes.

    ``relief`` is the height range in metres above ``base``; by default 2200 m for a
    21 km map, scaled with the map's span as fractal relief does (``span ** log2(1/roughness)``),
    so smaller maps are not steeper. ``roughness`` in (0, 1] is the amplitude kept per
    halving of the feature size (larger = more rugged, more cliffs).
    """
    if not is_count(seed, 0):
        raise TerrainError(f"seed: must be an integer >= 0, got {seed!r}")
    if not is_count(size, 3):
        raise TerrainError(f"size: must be an integer >= 3, got {size!r}")
    n_pad = 1 << max(1, math.ceil(math.log2(size - 1)))
    check_budget(
        float(n_pad + 1) ** 2, MAX_CELLS, f"size: {size} nodes a side (padded to {n_pad + 1})", "nodes"
    )
    if not (is_number(cell_size) and cell_size > 0):
        raise TerrainError(f"cell_size: must be a positive number of metres, got {cell_size!r}")
    if not (0.0 < roughness <= 1.0):
        raise TerrainError(f"roughness: must be in (0, 1], got {roughness!r}")
    if relief is None:
        span_km = (size - 1) * float(cell_size) / 1000.0
        relief = 2200.0 * (span_km / 21.0) ** math.log2(1.0 / roughness)
    if not (is_number(relief) and relief > 0):
        raise TerrainError(f"relief: must be a positive number of metres, got {relief!r}")
    rng = np.random.default_rng(int(seed))
    n = 1 << max(1, math.ceil(math.log2(size - 1)))
    a = np.zeros((n + 1, n + 1))
    a[::n, ::n] = rng.normal(0.0, 1.0, (2, 2))
    step, amp = n, 1.0
    while step > 1:
        half = step // 2
        # Diamond step: square centres from their four corners.
        a[half::step, half::step] = 0.25 * (
            a[:-1:step, :-1:step]
            + a[step::step, :-1:step]
            + a[:-1:step, step::step]
            + a[step::step, step::step]
        ) + rng.normal(0.0, amp, (n // step, n // step))
        # Square step: edge midpoints from their (up to four) neighbours.
        for r0, c0 in ((0, half), (half, 0)):
            rows, cols = np.meshgrid(np.arange(r0, n + 1, step), np.arange(c0, n + 1, step), indexing="ij")
            total = np.zeros(rows.shape)
            count = np.zeros(rows.shape)
            for dr, dc in ((-half, 0), (half, 0), (0, -half), (0, half)):
                rr, cc = rows + dr, cols + dc
                ok = (rr >= 0) & (rr <= n) & (cc >= 0) & (cc <= n)
                total[ok] += a[rr[ok], cc[ok]]
                count[ok] += 1
            a[rows, cols] = total / count + rng.normal(0.0, amp, rows.shape)
        step, amp = half, amp * roughness
    h = a[:size, :size]
    h = base + relief * (h - h.min()) / (h.max() - h.min())
    return Terrain(h, float(cell_size), (0.0, 0.0), f"generated:{int(seed)}")


def _gentle_node(t: Terrain, col_lo: int, col_hi: int) -> tuple[float, float]:
    """World point of the least-sloped node in columns [col_lo, col_hi) near the middle rows."""
    nr, _ = t.shape
    r_lo, r_hi = int(0.4 * nr), max(int(0.6 * nr), int(0.4 * nr) + 1)
    window = t.slope_deg[r_lo:r_hi, col_lo:col_hi]
    r, c = np.unravel_index(int(np.argmin(window)), window.shape)
    x, y = t.node_xy(np.array(r + r_lo), np.array(c + col_lo))
    return float(x), float(y)


def _generated(spec: str) -> TerrainSpec:
    parts = spec.split(":")
    try:
        seed = int(parts[1])
        size = int(parts[2]) if len(parts) > 2 else 211
        cell = float(parts[3]) if len(parts) > 3 else 100.0
        if len(parts) > 4:
            raise InputError
    except (ValueError, IndexError):
        raise TerrainError(f"terrain: expected 'generated:SEED[:SIZE[:CELL]]', got {spec!r}") from None
    t = generate_terrain(seed, size, cell)
    w = t.shape[1]
    edge = max(2, w // 10)
    return TerrainSpec(t, start=_gentle_node(t, 0, edge), goal=_gentle_node(t, w - edge, w), name=t.name)


# ---------------------------------------------------------------------- files
def _read_png(path: Path) -> np.ndarray:
    try:
        import imageio.v3 as iio
    except ImportError:
        raise TerrainError(f"{path}: reading PNG heightmaps needs imageio (pip install imageio)") from None
    try:
        img = iio.imread(path)
    except Exception as exc:
        raise TerrainError(f"{path}: not a readable PNG ({exc})") from None
    if img.ndim != 2:
        raise TerrainError(
            f"{path}: expected a single-channel grayscale PNG, got an image of shape {img.shape}"
        )
    if img.dtype not in (np.uint8, np.uint16):
        raise TerrainError(f"{path}: expected 8- or 16-bit samples, got {img.dtype}")
    return img[::-1].astype(np.float64)


def _read_geotiff(path: Path) -> tuple[np.ndarray, float, tuple[float, float]]:
    try:
        import rasterio
    except ImportError:
        raise TerrainError(
            f"{path}: GeoTIFF heightmaps need the optional extra 'geotiff' (pip install 'antmarch[geotiff]')"
        ) from None
    try:
        with rasterio.open(path) as ds:
            band = ds.read(1, masked=True).astype(np.float64)
            tr = ds.transform
    except rasterio.errors.RasterioError as exc:
        raise TerrainError(f"{path}: not a readable GeoTIFF ({exc})") from None
    if tr.b != 0 or tr.d != 0:
        raise TerrainError(f"{path}: rotated rasters are not supported (transform {tuple(tr)[:6]})")
    if not math.isclose(abs(tr.a), abs(tr.e), rel_tol=1e-9):
        raise TerrainError(f"{path}: cell_size: pixels must be square, got {abs(tr.a)} x {abs(tr.e)}")
    heights = np.ma.filled(band, np.nan)  # nodata becomes NaN, which Terrain reports
    cell = abs(tr.a)
    rows = heights.shape[0]
    # Node centres: x of column 0, and y of the southernmost row (which becomes row 0).
    x0 = tr.c + 0.5 * tr.a
    y_top = tr.f + 0.5 * tr.e
    if tr.e < 0:
        heights = heights[::-1]
        y0 = y_top + (rows - 1) * tr.e
    else:
        y0 = y_top
    return heights, cell, (x0, y0)


def load_heightmap_file(path: str | Path) -> tuple[np.ndarray, float | None, tuple[float, float] | None]:
    """Read a heightmap file: (heights, cell size or None, origin or None). Errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise MissingTerrainFile(f"terrain: no such file: {path}")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as exc:
            raise TerrainError(f"{path}: not a readable .npy array ({exc})") from None
        if arr.dtype.kind not in "biuf":
            raise TerrainError(f"{path}: expected a numeric array, got dtype {arr.dtype}")
        return arr.astype(np.float64), None, None
    if suffix == ".csv":
        try:
            arr = np.loadtxt(path, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise TerrainError(f"{path}: heights: not a rectangular table of numbers ({exc})") from None
        return arr, None, None
    if suffix == ".png":
        return _read_png(path), None, None
    if suffix in (".tif", ".tiff"):
        return _read_geotiff(path)
    raise TerrainError(
        f"terrain: unknown file type {suffix!r} for {path} (expected one of {sorted(_RAW_SUFFIXES)})"
    )


def _terrain_from_file(path: Path, cell_size, origin, scale: float, offset: float, name: str) -> Terrain:
    heights, file_cell, file_origin = load_heightmap_file(path)
    if heights.ndim != 2:
        raise TerrainError(f"{path}: heights: expected a 2D (H, W) array, got shape {heights.shape}")
    cell = cell_size if cell_size is not None else file_cell
    if cell is None:
        raise TerrainError(f"cell_size: required for {path.name} (a raw heightmap carries none), in metres")
    org = origin if origin is not None else (file_origin or (0.0, 0.0))
    try:
        return Terrain(offset + scale * heights, cell, org, name or path.stem)
    except TerrainError as exc:
        raise TerrainError(f"{path}: {exc}") from None


# ---------------------------------------------------------------------- spec
def _point(value: Any, field: str) -> tuple[float, float]:
    if not (isinstance(value, list | tuple) and len(value) == 2):
        raise TerrainError(f"{field}: expected [x, y] in metres, got {show(value)}")
    x, y = value
    # numbers are numbers: "100" and true are not coordinates
    if not (is_number(x) and is_number(y)):
        raise TerrainError(f"{field}: expected [x, y], two finite numbers of metres, got {show(value)}")
    return float(x), float(y)


def _name(value: Any, field: str) -> str:
    if not isinstance(value, str):  # a name is text: 7 or null would be turned into "7" or "None"
        raise TerrainError(f"{field}: expected a string, got {show(value)}")
    return value


def _number(value: Any, field: str) -> float:
    if not is_number(value):
        raise TerrainError(f"{field}: expected a finite number, got {show(value)}")
    return float(value)


def _threat(raw: Any, field: str, terrain: Terrain) -> Threat:
    if not isinstance(raw, dict):
        raise TerrainError(f"{field}: expected an object, got {raw!r}")
    unknown = set(raw) - _THREAT_KEYS
    if unknown:
        raise TerrainError(f"{field}: unknown keys {sorted(unknown)} (allowed: {sorted(_THREAT_KEYS)})")
    for key in ("position", "range", "hinder_strength"):
        if key not in raw:
            raise TerrainError(f"{field}.{key}: required")
    try:
        t = Threat(
            position=_point(raw["position"], f"{field}.position"),
            range=_number(raw["range"], f"{field}.range"),
            hinder_strength=_number(raw["hinder_strength"], f"{field}.hinder_strength"),
            eye_height=_number(raw.get("eye_height", 2.0), f"{field}.eye_height"),
            name=_name(raw.get("name", ""), f"{field}.name"),
        )
        t.check_on(terrain)
    except ThreatError as exc:
        raise TerrainError(f"{field}.{exc}") from None
    return t


def _from_dict(data: dict, base_dir: Path | None) -> TerrainSpec:
    if not isinstance(data, dict):
        raise TerrainError(f"terrain spec: expected a JSON object, got {type(data).__name__}")
    unknown = set(data) - _SPEC_KEYS
    if unknown:
        raise TerrainError(f"terrain spec: unknown keys {sorted(unknown)} (allowed: {sorted(_SPEC_KEYS)})")
    if "heightmap" not in data:
        raise TerrainError("heightmap: required (a file path, 'paper', 'generated:SEED' or rows of numbers)")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise TerrainError(f"name: expected a string, got {show(name)}")
    cell = _number(data["cell_size"], "cell_size") if "cell_size" in data else None
    if cell is not None and not (math.isfinite(cell) and cell > 0):
        raise TerrainError(f"cell_size: must be a positive number of metres, got {data['cell_size']!r}")
    origin = _point(data["origin"], "origin") if "origin" in data else None
    scale = _number(data.get("height_scale", 1.0), "height_scale")
    offset = _number(data.get("height_offset", 0.0), "height_offset")
    if not (math.isfinite(scale) and scale > 0):
        raise TerrainError(f"height_scale: must be a positive number, got {data['height_scale']!r}")
    hm = data["heightmap"]
    base_start = base_goal = None
    base_threats: tuple[Threat, ...] = ()
    if isinstance(hm, list):
        try:
            # NaN is a number here: the Terrain reports where the non-finite heights are
            heights = floats(hm, "heightmap", depth=2, finite=False)
        except ValueError as exc:
            raise TerrainError(f"{exc} (rows of numbers, all of the same length)") from None
        if cell is None:
            raise TerrainError("cell_size: required when heightmap is given inline, in metres")
        try:
            terrain = Terrain(offset + scale * heights, cell, origin or (0.0, 0.0), name)
        except TerrainError as exc:
            raise TerrainError(f"heightmap: {exc}") from None
    elif isinstance(hm, str) and (hm == "paper" or hm.startswith("generated:")):
        base = _paper() if hm == "paper" else _generated(hm)
        base_start, base_goal, base_threats = base.start, base.goal, base.threats
        t = base.terrain
        terrain = Terrain(offset + scale * t.heights, cell or t.cell_size, origin or t.origin, name or t.name)
    elif isinstance(hm, str):
        path = Path(hm)
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        if not path.is_file():
            raise MissingTerrainFile(f"heightmap: no such file: {path}")
        terrain = _terrain_from_file(path, cell, origin, scale, offset, name)
    else:
        raise TerrainError(f"heightmap: expected a path, a built-in name or rows of numbers, got {hm!r}")
    start = _point(data["start"], "start") if "start" in data else base_start
    goal = _point(data["goal"], "goal") if "goal" in data else base_goal
    for field, p in (("start", start), ("goal", goal)):
        if p is not None and not bool(terrain.contains(*p)):
            raise TerrainError(f"{field}: {list(p)} lies outside the terrain extent {terrain.extent}")
    raw_threats = data.get("threats", [])
    if not isinstance(raw_threats, list):
        raise TerrainError(f"threats: expected a list, got {raw_threats!r}")
    threats = tuple(_threat(t, f"threats[{i}]", terrain) for i, t in enumerate(raw_threats))
    return TerrainSpec(terrain, start, goal, threats or base_threats, name or terrain.name)


def load_terrain_spec(
    spec: str | Path | dict | Terrain | TerrainSpec,
    *,
    cell_size: float | None = None,
    origin: tuple[float, float] | None = None,
) -> TerrainSpec:
    """Load a terrain with its start, goal and threats.

    ``spec`` is one of:

    - ``"paper"``: the textbook's chapter-24 terrain (21 x 21 nodes, 1 km cells). Its origin is
      (1000, 1000) m, so world ``x / 1000`` and ``y / 1000`` are the book's 1-based column and
      row indices. Default start (1000, 10000) and goal (21000, 8000): the book's (x, y).
    - ``"generated:SEED[:SIZE[:CELL]]"``: a seeded diamond-square terrain of SIZE x SIZE nodes
      (default 211, i.e. 21 km at the default CELL of 100 m). The default start and goal are
      the gentlest nodes near the middle of the west and east edges.
    - a path to a ``.npy``, ``.csv``, 16-bit (or 8-bit) grayscale ``.png``, or GeoTIFF
      (``.tif``/``.tiff``, needs the ``geotiff`` extra) heightmap. Raw arrays carry no cell
      size, so ``cell_size`` must be given (GeoTIFF takes its own from the file). Image rows
      run north to south, so PNG and GeoTIFF rows are flipped to make row index grow with y.
    - a path to a ``.json`` terrain spec, or the same spec as a dict.

    The JSON terrain spec (unknown keys are an error; relative paths are relative to the spec file)::

        {
          "name": "ridge",                       # optional
          "heightmap": "ridge.npy",              # required: a path, "paper", "generated:...", or rows of numbers
          "cell_size": 100.0,                    # metres; required for raw arrays, else an override
          "origin": [0.0, 0.0],                  # world (x, y) of node [0, 0], metres
          "height_scale": 1.0,                   # metres per stored unit (e.g. for PNG counts)
          "height_offset": 0.0,                  # metres added after scaling
          "start": [x, y], "goal": [x, y],       # world metres, optional
          "threats": [{"position": [x, y], "range": 3000.0, "hinder_strength": 2.0,
                       "eye_height": 2.0, "name": "sniper A"}]
        }

    ``cell_size`` and ``origin`` apply to raw heightmap files (``.npy``, ``.csv``, ``.png``).
    """
    if cell_size is not None and not (is_number(cell_size) and cell_size > 0):
        named = isinstance(spec, str | Path) and Path(str(spec)).suffix
        where = f"{Path(str(spec)).name}: " if named else ""
        raise TerrainError(f"{where}cell_size: must be a positive number of metres, got {show(cell_size)}")
    if origin is not None:
        _point(list(origin) if isinstance(origin, tuple) else origin, "origin")
    if isinstance(spec, TerrainSpec):
        return spec
    if isinstance(spec, Terrain):
        return TerrainSpec(spec, name=spec.name)
    if isinstance(spec, dict):
        return _from_dict(spec, None)
    if not isinstance(spec, str | Path):
        raise TerrainError(f"terrain: expected a name, a path or a dict, got {type(spec).__name__}")
    text = str(spec)
    if text == "paper":
        return _paper()
    if text.startswith("generated:"):
        return _generated(text)
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix == ".json":
        if not path.is_file():
            raise MissingTerrainFile(f"terrain: no such file: {path}")
        try:
            data = parse_json(path.read_text(encoding="utf-8"), str(path), TerrainError)
        except UnicodeDecodeError as exc:
            raise TerrainError(f"{path}: not valid JSON ({exc})") from None
        except OSError as exc:
            raise TerrainError(f"{path}: cannot read the terrain spec ({exc})") from None
        return _from_dict(data, path.parent)
    if suffix in _RAW_SUFFIXES:
        t = _terrain_from_file(path, cell_size, origin, 1.0, 0.0, "")
        return TerrainSpec(t, name=t.name)
    if not path.exists() and not suffix:
        raise TerrainError(
            f"terrain: unknown name {text!r} (built-in: {', '.join(builtin_terrains())}, or a file path)"
        )
    raise TerrainError(
        f"terrain: unknown file type {suffix!r} for {path} (expected .json or one of {sorted(_RAW_SUFFIXES)})"
    )


def load_terrain(spec: str | Path | dict | Terrain | TerrainSpec, **kwargs) -> Terrain:
    """Load just the :class:`Terrain` of ``spec`` (see :func:`load_terrain_spec`)."""
    return load_terrain_spec(spec, **kwargs).terrain
