"""2D scenes: loading and validating the scene JSON of DESIGN.md.

A scene is validated once, on load, and every error names the field it is about
(``obstacles[2].polygon: ...``). After that the planners and the envs trust it and
read plain numpy arrays from it.

Required keys: ``bounds`` ``[xmin, ymin, xmax, ymax]``, ``obstacles`` (a list of
``{"polygon": [[x, y], ...]}``), ``start`` and ``goal``. Optional: ``name``,
``units``, per obstacle ``name`` and ``label``, ``links`` (the MAKLINK free links,
``[[[x1, y1], [x2, y2]], ...]``), ``exits`` (``{"name", "polygon"}``), ``fires``
(``{"polygon"}`` or ``{"center", "radius"}``, plus ``spread_rate``), ``spawn``
(``{"polygon"}`` regions), ``clearance`` and ``measure``: measurement lines
``{"name", "line": [[x1, y1], [x2, y2]]}`` whose crossings the evacuation counts, and
measurement areas ``{"name", "polygon"}`` whose density it records (names unique).
Unknown keys are an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from antmarch.envs.values import (
    SceneError,
    as_list,
    check_keys,
    floats,
    frozen,
    name_of,
    number_array,
    parse_json,
    point,
    polygon,
    show,
)
from antmarch.planners.budget import MAX_POLYGONS, MAX_VERTICES, check_budget
from antmarch.planners.geometry import check_span, coordinate_tolerance
from antmarch.planners.validation import is_number

__all__ = ["Exit", "Fire", "Measure", "Obstacle", "Region", "Scene", "SceneError", "builtin_scenes"]
__all__ += ["MAX_SPREAD_RATE", "load_scene", "number_array"]

_SCENE_KEYS = {"name", "units", "bounds", "obstacles", "start", "goal", "links", "exits", "fires", "spawn"}
_SCENE_KEYS |= {"clearance", "measure"}
_REQUIRED = ("bounds", "obstacles", "start", "goal")
_OBSTACLE_KEYS = {"name", "label", "polygon"}
_EXIT_KEYS = {"name", "polygon"}  # and of a spawn region
_FIRE_KEYS = {"name", "polygon", "center", "radius", "spread_rate"}
# scene units per second: a fire's growth stays far inside the float range over any episode
# (max_cycles steps), where a grown outline is still a polygon
MAX_SPREAD_RATE = 1e6
_MEASURE_KEYS = {"name", "line", "polygon"}
# A circular fire is stored as a polygon with this many vertices, so that every
# consumer (planners treating fire as an obstacle, renderers) sees one shape type.
_FIRE_CIRCLE_VERTICES = 32


@dataclass(frozen=True)
class Obstacle:
    """A polygonal obstacle, vertices counter-clockwise, without the closing vertex."""

    polygon: np.ndarray  # (k, 2) float64, scene units
    name: str = ""
    label: str = ""


@dataclass(frozen=True)
class Exit:
    """An exit (a gangway): an agent that enters the polygon is evacuated."""

    name: str
    polygon: np.ndarray  # (k, 2) float64


@dataclass(frozen=True)
class Fire:
    """A fire zone. ``center``/``radius`` are set when it was given as a circle."""

    polygon: np.ndarray  # (k, 2) float64
    name: str = ""
    center: np.ndarray | None = None  # (2,) float64
    radius: float | None = None  # scene units
    spread_rate: float = 0.0  # scene units per second, growth of the radius / offset


@dataclass(frozen=True)
class Region:
    """A spawn region."""

    polygon: np.ndarray  # (k, 2) float64
    name: str = ""


@dataclass(frozen=True)
class Measure:
    """A measurement line (``line`` (2, 2): crossings are counted, positive to the left of the
    direction from its first point to its second) or area (``polygon`` (k, 2): density and speed
    inside are recorded). Exactly one of the two is set."""

    name: str
    line: np.ndarray | None = None  # (2, 2) float64
    polygon: np.ndarray | None = None  # (k, 2) float64


@dataclass(frozen=True)
class Scene:
    """A validated 2D scene. Arrays are float64 and read-only."""

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...]
    start: np.ndarray  # (2,)
    goal: np.ndarray  # (2,)
    name: str = "scene"
    units: str = "m"
    links: np.ndarray | None = None  # (m, 2, 2) MAKLINK free links, or None to build them
    exits: tuple[Exit, ...] = ()
    fires: tuple[Fire, ...] = ()
    spawn: tuple[Region, ...] = ()
    clearance: float = 0.0  # distance kept from obstacles, scene units
    measure: tuple[Measure, ...] = ()
    source: str = field(default="", compare=False)

    @property
    def polygons(self) -> list[np.ndarray]:
        """The obstacle polygons as a list of ``(k, 2)`` arrays."""
        return [o.polygon for o in self.obstacles]

    @property
    def width(self) -> float:
        """xmax - xmin, scene units."""
        return self.bounds[2] - self.bounds[0]

    @property
    def height(self) -> float:
        """ymax - ymin, scene units."""
        return self.bounds[3] - self.bounds[1]

    def with_changes(self, **changes: Any) -> Scene:
        """A copy with fields replaced, validated again (e.g. another start or clearance)."""
        data = self.to_dict()
        for key, value in changes.items():
            if value is None:
                data.pop(key, None)  # None drops an optional key (e.g. links=None: build MAKLINK anew)
            else:
                data[key] = value.tolist() if isinstance(value, np.ndarray) else value
        return parse_scene(data, source=self.source)

    def to_dict(self) -> dict[str, Any]:
        """The scene as JSON-ready data; ``parse_scene(scene.to_dict())`` gives it back."""
        data: dict[str, Any] = {
            "name": self.name,
            "units": self.units,
            "bounds": list(self.bounds),
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "obstacles": [
                {"name": o.name, "label": o.label, "polygon": o.polygon.tolist()} for o in self.obstacles
            ],
            "clearance": self.clearance,
        }
        if self.links is not None:
            data["links"] = self.links.tolist()
        if self.exits:
            data["exits"] = [{"name": e.name, "polygon": e.polygon.tolist()} for e in self.exits]
        if self.fires:
            fires = []
            for f in self.fires:
                shape = {"polygon": f.polygon.tolist()}
                if f.center is not None:
                    shape = {"center": f.center.tolist(), "radius": f.radius}
                fires.append({"name": f.name, **shape, "spread_rate": f.spread_rate})
            data["fires"] = fires
        if self.spawn:
            data["spawn"] = [{"name": r.name, "polygon": r.polygon.tolist()} for r in self.spawn]
        if self.measure:
            data["measure"] = [
                {"name": m.name, "line": m.line.tolist()}
                if m.line is not None
                else {"name": m.name, "polygon": m.polygon.tolist()}
                for m in self.measure
            ]
        return data


def builtin_scenes() -> list[str]:
    """Names of the scenes shipped with the package."""
    folder = resources.files("antmarch.envs") / "scenes"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".json"))


def load_scene(spec: str | Path | dict | Scene) -> Scene:
    """Load a scene from a built-in name, a JSON file path, a dict, or return a Scene as is."""
    if isinstance(spec, Scene):
        return spec
    if isinstance(spec, dict):
        return parse_scene(spec, source="<dict>")
    if not isinstance(spec, (str, Path)):
        raise SceneError(f"scene: expected a name, a path, a dict or a Scene, got {type(spec).__name__}")
    text_spec = str(spec)
    if isinstance(spec, str) and not text_spec.endswith(".json") and "/" not in text_spec:
        names = builtin_scenes()
        if text_spec not in names:
            raise SceneError(f"scene: unknown built-in scene {text_spec!r}; built-in: {', '.join(names)}")
        text = (resources.files("antmarch.envs") / "scenes" / f"{text_spec}.json").read_text()
        source = f"builtin:{text_spec}"
    else:
        path = Path(spec)
        if not path.is_file():
            raise SceneError(f"scene: no such file {str(path)!r}")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SceneError(f"scene: cannot read {str(path)!r} as UTF-8 JSON text ({exc})") from None
        source = str(path)
    return parse_scene(parse_json(text, source, SceneError), source=source)


def _first_outside(points: np.ndarray, bounds: tuple[float, ...], tol: float = 0.0) -> np.ndarray | None:
    """The first of ``points`` (k, 2) not within ``bounds`` widened by ``tol`` m (a NaN is not
    within), or None."""
    xmin, ymin, xmax, ymax = bounds
    x, y = points[:, 0], points[:, 1]
    out = ~((x >= xmin - tol) & (x <= xmax + tol) & (y >= ymin - tol) & (y <= ymax + tol))
    return points[int(np.argmax(out))] if out.any() else None


def _inside_bounds(poly: np.ndarray, bounds: tuple[float, ...], field_name: str) -> None:
    """A polygon is held to the bounds exactly: the scene gives its vertices as they are."""
    vertex = _first_outside(poly, bounds)
    if vertex is not None:
        raise SceneError(
            f"{field_name}: polygon leaves the bounds {list(bounds)} (its vertex {vertex.tolist()})"
        )


def _not_inside_obstacles(
    poly: np.ndarray, tree, shapes: list, eps: float, field_name: str, what: str
) -> None:
    """An exit or a spawn region must keep some free area outside the obstacles."""
    shape = Polygon(poly)
    inside = sorted(int(j) for j in tree.query(shape, predicate="intersects"))
    if not inside:
        return
    free = shape.difference(shapely.union_all([shapes[j] for j in inside]))
    if free.area <= max(1e-9, eps * eps):
        where = f"obstacles[{inside[0]}]" if len(inside) == 1 else "obstacles"
        raise SceneError(f"{field_name}: the {what} lies entirely inside {where}")


def parse_scene(data: Any, source: str = "<dict>") -> Scene:
    """Validate scene data (as loaded from JSON) and build a :class:`Scene`."""
    data = check_keys(data, _SCENE_KEYS, "scene")
    for key in _REQUIRED:
        if key not in data:
            raise SceneError(f"{key}: required key is missing")
    name = name_of(data, "scene", "scene")
    units, bounds, clearance = _units_bounds_clearance(data)
    n_polygons = sum(
        len(v) for k in ("obstacles", "exits", "fires", "spawn") if isinstance(v := data.get(k), list)
    )
    check_budget(n_polygons, MAX_POLYGONS, "scene:", "polygons", verb="has")
    obstacles, shapes, tree = _obstacles(data["obstacles"], bounds)
    start = point(data["start"], "start")
    goal = point(data["goal"], "goal")
    try:
        eps = coordinate_tolerance(bounds, [*(o.polygon for o in obstacles), start, goal], units)
    except ValueError as exc:
        raise SceneError(str(exc)) from None
    for key, pt in (("start", start), ("goal", goal)):
        _check_endpoint(key, pt, bounds, shapes, obstacles, clearance)
    links = _links(data["links"], bounds, eps) if "links" in data else None
    near = (bounds, tree, shapes, eps)
    exits = [Exit(name=nm, polygon=pl) for nm, pl in _named_polygons(data, "exits", "exit", *near)]
    fires = [
        _fire(obj, f"fires[{i}]", bounds) for i, obj in enumerate(as_list(data.get("fires", []), "fires"))
    ]
    spawn = [Region(polygon=pl, name=nm) for nm, pl in _named_polygons(data, "spawn", "region", *near)]
    return Scene(
        bounds=bounds,
        obstacles=tuple(obstacles),
        start=frozen(start),
        goal=frozen(goal),
        name=name,
        units=units,
        links=links,
        exits=tuple(exits),
        fires=tuple(fires),
        spawn=tuple(spawn),
        clearance=float(clearance),
        measure=_measures(data.get("measure", []), bounds, eps),
        source=source,
    )


def _units_bounds_clearance(data: dict) -> tuple[str, tuple[float, float, float, float], Any]:
    """``units``; ``bounds`` ``[xmin, ymin, xmax, ymax]`` with xmax > xmin and ymax > ymin; ``clearance``."""
    units = data.get("units", "m")
    if not isinstance(units, str) or not units:
        raise SceneError(f"units: expected a non-empty string, got {show(units)}")
    raw = data["bounds"]
    b = floats(raw, "bounds", depth=1)
    if b.shape != (4,):
        raise SceneError(f"bounds: expected [xmin, ymin, xmax, ymax], got {show(raw)}")
    if not (b[2] > b[0] and b[3] > b[1]):
        raise SceneError(f"bounds: need xmax > xmin and ymax > ymin, got {show(raw)}")
    try:  # before any polygon is read: shapely's tests of them overflow past this span
        check_span(b, units)
    except ValueError as exc:
        raise SceneError(str(exc)) from None
    clearance = data.get("clearance", 0.0)
    if not is_number(clearance):
        raise SceneError(f"clearance: expected a number, got {show(clearance)}")
    if clearance < 0:
        raise SceneError(f"clearance: must be >= 0, got {show(clearance)}")
    return units, tuple(float(v) for v in b), clearance


def _obstacles(raw: Any, bounds: tuple[float, ...]) -> tuple[list[Obstacle], list[Polygon], Any]:
    """The obstacles, their shapely polygons and an STRtree of them; no two may meet."""
    obstacles = []
    shapes = []
    n_vertices = 0
    for i, obj in enumerate(as_list(raw, "obstacles")):
        fname = f"obstacles[{i}]"
        obj = check_keys(obj, _OBSTACLE_KEYS, fname)
        if "polygon" not in obj:
            raise SceneError(f"{fname}.polygon: required key is missing")
        poly = polygon(obj["polygon"], f"{fname}.polygon")
        n_vertices += len(poly)
        check_budget(
            n_vertices,
            MAX_VERTICES,
            f"{fname}.polygon: obstacles up to here have {n_vertices} vertices, which",
            "vertices in all",
        )
        _inside_bounds(poly, bounds, f"{fname}.polygon")
        label = obj.get("label", "")
        if not isinstance(label, str):
            raise SceneError(f"{fname}.label: expected a string, got {show(label)}")
        shapes.append(Polygon(poly))
        obstacles.append(Obstacle(polygon=poly, name=name_of(obj, fname, f"O{i}"), label=label))
    tree = shapely.STRtree(shapes)
    if len(shapes) > 1:
        # pairs that meet, from a tree: all pairs would take minutes for thousands of obstacles
        first, second = tree.query(shapes, predicate="intersects")
        pairs = sorted((int(a), int(b)) for a, b in zip(first, second) if b < a)
        if pairs:
            i, j = pairs[0]
            raise SceneError(f"obstacles[{i}].polygon: overlaps or touches obstacles[{j}]")
    return obstacles, shapes, tree


def _check_endpoint(
    key: str, pt: np.ndarray, bounds: tuple, shapes: list, obstacles: list, clearance: float
) -> None:
    """``start`` or ``goal``: inside the bounds, outside every obstacle, and the clearance clear."""
    if not (bounds[0] <= pt[0] <= bounds[2] and bounds[1] <= pt[1] <= bounds[3]):
        raise SceneError(f"{key}: {pt.tolist()} is outside the bounds {list(bounds)}")
    for j, shape in enumerate(shapes):
        if shape.intersects(Point(pt)):
            raise SceneError(f"{key}: {pt.tolist()} is inside obstacles[{j}] ({obstacles[j].name})")
    if clearance > 0:
        # the planners keep the clearance from the border too
        border = min(pt[0] - bounds[0], bounds[2] - pt[0], pt[1] - bounds[1], bounds[3] - pt[1])
        if border < clearance:
            raise SceneError(f"{key}: {pt.tolist()} is closer than clearance={clearance} to the bounds")
        for j, shape in enumerate(shapes):
            if shape.distance(Point(pt)) < clearance:
                raise SceneError(
                    f"{key}: {pt.tolist()} is closer than clearance={clearance} to obstacles[{j}]"
                )


def _links(raw: Any, bounds: tuple[float, ...], eps: float) -> np.ndarray:
    """The MAKLINK free links ``[[[x1, y1], [x2, y2]], ...]``, each of two distinct points within
    the bounds (a link's endpoints lie on obstacles or on the border)."""
    links = floats(raw, "links", depth=3)
    if links.ndim != 3 or links.shape[1:] != (2, 2):
        raise SceneError("links: expected [[[x1, y1], [x2, y2]], ...]")
    for k, (p, q) in enumerate(links):
        # within the scene's tolerance: an endpoint on the border may carry the rounding of
        # whatever worked it out, where a polygon's vertices are given as they are
        end = _first_outside(links[k], bounds, eps)
        if end is not None:
            raise SceneError(
                f"links[{k}]: the endpoint {end.tolist()} lies outside the bounds {list(bounds)}"
            )
        # an absolute tolerance from the scene's scale: np.allclose's relative one grows with
        # the distance from the origin (40 m counted as nothing 1e12 m away)
        if math.hypot(*(q - p)) <= eps:
            raise SceneError(f"links[{k}]: the two endpoints coincide ({p.tolist()})")
    return frozen(links)


def _named_polygons(
    data: dict, key: str, what: str, bounds: tuple, tree: Any, shapes: list, eps: float
) -> list[tuple[str, np.ndarray]]:
    """(name, polygon) of each ``{"name", "polygon"}`` of list ``key`` (exits, spawn regions),
    inside the bounds and not inside an obstacle; the i-th unnamed one is ``exit<i>``, ``spawn<i>``."""
    out = []
    for i, obj in enumerate(as_list(data.get(key, []), key)):
        fname = f"{key}[{i}]"
        obj = check_keys(obj, _EXIT_KEYS, fname)
        if "polygon" not in obj:
            raise SceneError(f"{fname}.polygon: required key is missing")
        poly = polygon(obj["polygon"], f"{fname}.polygon")
        _inside_bounds(poly, bounds, f"{fname}.polygon")
        _not_inside_obstacles(poly, tree, shapes, eps, f"{fname}.polygon", what)
        out.append((name_of(obj, fname, f"{key.removesuffix('s')}{i}"), poly))
    return out


def _measures(raw: Any, bounds: tuple[float, ...], eps: float) -> tuple[Measure, ...]:
    """The ``measure`` list: lines of two distinct points and simple polygons, inside the bounds."""
    out = []
    seen: dict[str, int] = {}
    items = as_list(raw, "measure")
    check_budget(len(items), MAX_POLYGONS, "measure:", "entries", verb="has")
    for i, obj in enumerate(items):
        fname = f"measure[{i}]"
        obj = check_keys(obj, _MEASURE_KEYS, fname)
        if "name" not in obj:
            raise SceneError(f"{fname}.name: required key is missing")
        name = name_of(obj, fname, "")
        if not name:
            raise SceneError(f"{fname}.name: expected a non-empty string, got {show(name)}")
        if name in seen:
            raise SceneError(f"{fname}.name: {name!r} is already the name of measure[{seen[name]}]")
        seen[name] = i
        if ("line" in obj) == ("polygon" in obj):
            raise SceneError(f"{fname}: give either 'line' (a measurement line) or 'polygon' (an area)")
        if "line" in obj:
            line = floats(obj["line"], f"{fname}.line", depth=2)
            if line.shape != (2, 2):
                raise SceneError(f"{fname}.line: expected [[x1, y1], [x2, y2]], got {show(obj['line'])}")
            if math.hypot(*(line[1] - line[0])) <= eps:
                raise SceneError(f"{fname}.line: the two endpoints coincide ({line[0].tolist()})")
            lo, hi = line.min(axis=0), line.max(axis=0)
            if lo[0] < bounds[0] or lo[1] < bounds[1] or hi[0] > bounds[2] or hi[1] > bounds[3]:
                raise SceneError(f"{fname}.line: {line.tolist()} leaves the bounds {list(bounds)}")
            out.append(Measure(name=name, line=frozen(line)))
        else:
            poly = polygon(obj["polygon"], f"{fname}.polygon")
            _inside_bounds(poly, bounds, f"{fname}.polygon")
            out.append(Measure(name=name, polygon=poly))
    return tuple(out)


def _fire(obj: Any, fname: str, bounds: tuple[float, ...]) -> Fire:
    """A fire zone, a polygon or a circle (stored as a polygon too), inside the bounds."""
    fire = _fire_shape(obj, fname)
    _inside_bounds(fire.polygon, bounds, f"{fname}." + ("polygon" if fire.center is None else "radius"))
    return fire


def _fire_shape(obj: Any, fname: str) -> Fire:
    obj = check_keys(obj, _FIRE_KEYS, fname)
    rate = obj.get("spread_rate", 0.0)
    if not (is_number(rate) and 0 <= rate <= MAX_SPREAD_RATE):
        raise SceneError(
            f"{fname}.spread_rate: expected a number in [0, {MAX_SPREAD_RATE:g}], got {show(rate)}"
        )
    name = name_of(obj, fname, f"fire{fname[6:-1]}")
    has_poly = "polygon" in obj
    has_circle = "center" in obj or "radius" in obj
    if has_poly == has_circle:
        raise SceneError(f"{fname}: give either 'polygon' or 'center' + 'radius'")
    if has_poly:
        return Fire(polygon=polygon(obj["polygon"], f"{fname}.polygon"), name=name, spread_rate=float(rate))
    if "center" not in obj or "radius" not in obj:
        raise SceneError(f"{fname}: a circular fire needs both 'center' and 'radius'")
    center = point(obj["center"], f"{fname}.center")
    radius = obj["radius"]
    if not (is_number(radius) and radius > 0 and math.isfinite(float(center[0]) + float(radius))):
        raise SceneError(f"{fname}.radius: expected a number > 0, got {show(radius)}")
    angles = np.linspace(0.0, 2.0 * np.pi, _FIRE_CIRCLE_VERTICES, endpoint=False)
    poly = center + float(radius) * np.column_stack([np.cos(angles), np.sin(angles)])
    return Fire(
        polygon=frozen(poly),
        name=name,
        center=frozen(center),
        radius=float(radius),
        spread_rate=float(rate),
    )
