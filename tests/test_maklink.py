"""MAKLINK graphs: the station's book links, and links built automatically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _scenes2d import PINCHED, scenes
from hypothesis import HealthCheck, example, given, settings
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import polygonize, unary_union

from antmarch.envs import load_scene
from antmarch.planners import PlanError, auto_links, build_maklink, free_space
from antmarch.planners.ksp import dijkstra_dense, k_shortest_paths
from antmarch.planners.random_scenes import BOUNDS, random_scene

DATA = Path(__file__).parent / "data"
# The book's Dijkstra path over nodes S=0, v1..v20, T=21.
BOOK_DIJKSTRA = [0, 8, 7, 6, 12, 13, 11, 21]


@pytest.fixture(scope="module")
def station():
    return load_scene("station")


@pytest.fixture(scope="module")
def station_graph(station):
    return build_maklink(station.polygons, station.bounds, station.start, station.goal, links=station.links)


def test_station_links_cut_convex_cells(station_graph):
    assert station_graph.n_links == 20
    assert all(cell.convex_hull.area <= cell.area * (1 + 1e-9) for cell in station_graph.cells)
    assert station_graph.trusted[station_graph.adjacency].all()


def test_station_dijkstra_is_the_books_path(station_graph):
    assert station_graph.dijkstra() == BOOK_DIJKSTRA


def test_station_adjacency_is_close_to_the_books_matrix(station_graph):
    book = np.loadtxt(DATA / "station_book_matrix.txt", dtype=bool)
    book = book | book.T  # the book's matrix is not symmetric in one place (v1-v8)
    diff = np.argwhere(np.triu(book != station_graph.adjacency))
    # the cell rule adds v10-v20 and v11-v14, which the book leaves out; it drops nothing
    assert sorted(map(tuple, diff.tolist())) == [(10, 20), (11, 14)]
    assert not np.any(book & ~station_graph.adjacency)


def test_book_matrix_gives_the_same_dijkstra_path(station_graph):
    book = np.loadtxt(DATA / "station_book_matrix.txt", dtype=bool)
    book = book | book.T
    nodes = station_graph.nodes
    d = np.hypot(*(nodes[:, None, :] - nodes[None, :, :]).transpose(2, 0, 1))
    _, path = dijkstra_dense(np.where(book, d, np.inf), 0, 21)
    assert path == station_graph.dijkstra() == BOOK_DIJKSTRA


def _simple_paths(w, src, dst):
    """Every simple path by depth-first search, with its length."""
    out = []

    def walk(path, length):
        u = path[-1]
        if u == dst:
            out.append((length, list(path)))
            return
        for v in np.flatnonzero(np.isfinite(w[u])):
            if v not in path:
                walk([*path, int(v)], length + w[u, v])

    walk([src], 0.0)
    return sorted(out)


@pytest.mark.parametrize("seed", range(5))
def test_k_shortest_paths_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = 8
    w = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            if rng.random() < 0.45:
                w[i, j] = w[j, i] = rng.uniform(1, 10)
    every = _simple_paths(w, 0, n - 1)
    ours = k_shortest_paths(w, 0, n - 1, 12)
    assert len(ours) == min(12, len(every))
    np.testing.assert_allclose([x for x, _ in ours], [x for x, _ in every[: len(ours)]], rtol=1e-12)
    for length, path in ours:
        assert len(set(path)) == len(path) and path[0] == 0 and path[-1] == n - 1
        assert length == pytest.approx(sum(w[a, b] for a, b in zip(path[:-1], path[1:])), rel=1e-12)


def test_station_corridors_are_distinct_and_shortest_first(station_graph):
    seqs = station_graph.link_sequences(30)
    assert len(set(seqs)) == len(seqs) == 30
    assert seqs[0] == tuple(i - 1 for i in BOOK_DIJKSTRA[1:-1])
    d = station_graph.nodes[:, None, :] - station_graph.nodes[None, :, :]
    w = np.where(station_graph.adjacency, np.hypot(d[..., 0], d[..., 1]), np.inf)

    def length(seq):
        nodes = [0, *[i + 1 for i in seq], station_graph.n_links + 1]
        return sum(w[a, b] for a, b in zip(nodes[:-1], nodes[1:]))

    lengths = [length(s) for s in seqs]
    assert lengths == sorted(lengths)


def _check_links(polygons, start, goal, graph):
    links = graph.links
    shapes = [Polygon(p) for p in polygons]
    xmin, ymin, xmax, ymax = BOUNDS
    for k, (p, q) in enumerate(links):
        line = LineString([p, q])
        # inside the bounds, touching obstacles only at its end points
        assert xmin - 1e-9 <= min(p[0], q[0]) and max(p[0], q[0]) <= xmax + 1e-9
        assert ymin - 1e-9 <= min(p[1], q[1]) and max(p[1], q[1]) <= ymax + 1e-9
        for s in shapes:
            inter = line.intersection(s)
            assert inter.length <= 1e-9, f"link {k} crosses an obstacle"
            for g in getattr(inter, "geoms", [inter]):
                if not g.is_empty:
                    assert min(Point(p).distance(g), Point(q).distance(g)) <= 1e-7
        # crossing no other link, meeting them only at shared end points
        for j in range(k):
            other = LineString(links[j])
            inter = line.intersection(other)
            if inter.is_empty:
                continue
            ends = [Point(x) for x in (p, q)]
            assert inter.geom_type == "Point", f"links {j} and {k} overlap"
            assert min(e.distance(inter) for e in ends) <= 1e-7, f"links {j} and {k} cross"
            assert min(Point(x).distance(inter) for x in links[j]) <= 1e-7, f"links {j} and {k} cross"
    # the links cut the free space into convex cells: polygonised here, apart from the planner
    region = box(*BOUNDS).difference(unary_union(shapes))
    faces = polygonize(unary_union([region.boundary, *[LineString(seg) for seg in links]]))
    cells = [f for f in faces if region.intersection(f).area > 0.5 * f.area]
    assert sum(c.area for c in cells) == pytest.approx(region.area, rel=1e-9)
    for c in cells:
        assert c.convex_hull.area <= c.area * (1 + 1e-7) + 1e-9, f"cell {c.wkt} is not convex"
    assert all(cell.convex_hull.area <= cell.area * (1 + 1e-7) + 1e-9 for cell in graph.cells)


def test_station_automatic_links(station):
    g = build_maklink(station.polygons, station.bounds, station.start, station.goal)
    _check_links(station.polygons, station.start, station.goal, g)
    # fewer links than the book's 20: the book keeps some that no corner needs
    assert 10 <= g.n_links <= 20
    seq = g.dijkstra()
    assert seq[0] == 0 and seq[-1] == g.n_links + 1


def test_shorter_links_are_preferred():
    # one square near the bottom of a wide box: each corner takes its nearest border foot
    sq = np.array([[90.0, 20.0], [110.0, 20.0], [110.0, 40.0], [90.0, 40.0]])
    fs = free_space([sq], (0, 0, 200, 200))
    links = auto_links(fs)
    lengths = sorted(float(np.hypot(*(q - p))) for p, q in links)
    # bottom corners: straight down (20 m); top corners: sideways (90 m), not up (160 m)
    assert lengths == pytest.approx([20.0, 20.0, 90.0, 90.0])
    g = build_maklink([sq], (0, 0, 200, 200), (10, 100), (190, 100))
    _check_links([sq], np.array([10.0, 100.0]), np.array([190.0, 100.0]), g)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenes)
@example(random_scene(316, 1))  # an obstacle touching the border at one vertex
def test_automatic_links_cross_nothing_and_cut_convex_cells(scene):
    polygons, _, start, goal = scene
    g = build_maklink(polygons, BOUNDS, start, goal)
    _check_links(polygons, start, goal, g)
    assert g.start_cells and g.goal_cells


@pytest.mark.parametrize("name", sorted(PINCHED))
def test_automatic_links_where_rings_pinch(name):
    polygons = [np.array(p) for p in PINCHED[name]]
    start, goal = np.array([10.0, 10.0]), np.array([190.0, 20.0])
    g = build_maklink(polygons, BOUNDS, start, goal)
    _check_links(polygons, start, goal, g)
    assert g.start_cells and g.goal_cells and g.dijkstra()[-1] == g.n_links + 1


def test_links_through_an_obstacle_are_rejected(station):
    bad = np.array([[[20.0, 140.0], [120.0, 140.0]]])  # through A
    with pytest.raises(PlanError, match=r"links\[0\]"):
        build_maklink(station.polygons, station.bounds, station.start, station.goal, links=bad)
    with pytest.raises(PlanError, match="links"):
        build_maklink(station.polygons, station.bounds, station.start, station.goal, links=np.zeros((2, 3)))


def test_start_inside_an_obstacle_is_rejected(station):
    with pytest.raises(PlanError, match="start"):
        build_maklink(station.polygons, station.bounds, (60.0, 140.0), station.goal)
