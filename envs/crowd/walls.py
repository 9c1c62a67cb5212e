"""Hard walls for the evacuation's bodies (numba): a disc swept along its move against the wall
segments and the bounds, stopping at the first contact and sliding along the wall.

:func:`resolve_walls` is what :mod:`antmarch.envs.crowd.social_force` calls per body and
substep (and per correction of the overlap bound); it reads the near wall lists of
:class:`~antmarch.envs.crowd.world.Geometry`.
"""

from __future__ import annotations

import math

from antmarch.envs.common.neighbours import cell_of
from antmarch.envs.crowd.world import segment_distance
from antmarch.planners.jit import njit

__all__ = ["resolve_walls"]

# A move into a wall slower than this (m per substep) counts as sliding along it: the rounding
# left in a slid move must not stop it at the same wall again.
_INTO = 1e-12
# Contacts a move may slide along in one substep; at the last one it stops.
_SLIDES = 4


@njit(cache=True, error_model="numpy", inline="always")
def _disc_hits_point(x, y, dx, dy, r, px, py, t_best):
    """First t in [0, t_best) at which a disc of radius r at (x, y) + t (dx, dy) moving into point
    (px, py) touches it: (t, nx, ny), nx, ny the unit normal from the point to the centre; t_best
    if none."""
    wx = x - px
    wy = y - py
    b = wx * dx + wy * dy
    if b >= -_INTO:
        return t_best, 0.0, 0.0
    c = wx * wx + wy * wy - r * r
    if c <= 0.0:
        t = 0.0
    else:
        a = dx * dx + dy * dy
        disc = b * b - a * c
        if disc <= 0.0:
            return t_best, 0.0, 0.0
        t = c / (-b + math.sqrt(disc))  # the smaller root, without cancellation
    if t >= t_best:
        return t_best, 0.0, 0.0
    hx = wx + t * dx
    hy = wy + t * dy
    h = math.sqrt(hx * hx + hy * hy)
    if h == 0.0:
        return t_best, 0.0, 0.0
    return t, hx / h, hy / h


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def _first_contact(x, y, dx, dy, r, bounds, walls, near_items, a, b):
    """The first contact of a disc of radius r moving from (x, y) by (dx, dy) with a wall segment
    ``near_items[a:b]`` or a bound: (t, nx, ny), t the fraction of the move done at contact and
    (nx, ny) the unit normal of the contact, pointing away from the wall; t = 2 if none.

    A wall segment repels the disc when the centre comes within r of it: the edge of a capsule,
    two straight sides and a half circle round each end. Only motion into the capsule counts,
    so a body at contact may slide along it or leave."""
    t_best = 2.0
    hx = 0.0
    hy = 0.0
    step = math.sqrt(dx * dx + dy * dy)
    if step == 0.0:
        return t_best, hx, hy
    # The bounds: a body's centre keeps a radius inside them.
    if dx < -_INTO and x + dx < bounds[0] + r:
        t = max((bounds[0] + r - x) / dx, 0.0)
        if t < t_best:
            t_best, hx, hy = t, 1.0, 0.0
    if dx > _INTO and x + dx > bounds[2] - r:
        t = max((bounds[2] - r - x) / dx, 0.0)
        if t < t_best:
            t_best, hx, hy = t, -1.0, 0.0
    if dy < -_INTO and y + dy < bounds[1] + r:
        t = max((bounds[1] + r - y) / dy, 0.0)
        if t < t_best:
            t_best, hx, hy = t, 0.0, 1.0
    if dy > _INTO and y + dy > bounds[3] - r:
        t = max((bounds[3] - r - y) / dy, 0.0)
        if t < t_best:
            t_best, hx, hy = t, 0.0, -1.0
    for s in range(a, b):
        e = near_items[s]
        x1 = walls[e, 0]
        y1 = walls[e, 1]
        x2 = walls[e, 2]
        y2 = walls[e, 3]
        d, _, _ = segment_distance(x, y, x1, y1, x2, y2)
        if d >= r + step:
            continue  # out of reach of the whole move
        nx = walls[e, 4]
        ny = walls[e, 5]
        # The straight sides, at r on either side of the segment, between its ends.
        s0 = (x - x1) * nx + (y - y1) * ny
        ds = dx * nx + dy * ny
        side = 1.0 if s0 >= 0.0 else -1.0
        if side * ds < -_INTO:
            t = max((side * s0 - r) / (-side * ds), 0.0)
            if t < t_best:
                # Along the segment (tangent (-ny, nx)), the contact must lie between the ends.
                u = (x + t * dx - x1) * (-ny) + (y + t * dy - y1) * nx
                length = (x2 - x1) * (-ny) + (y2 - y1) * nx
                if 0.0 <= u <= length:
                    t_best, hx, hy = t, side * nx, side * ny
        # The half circles round the ends.
        t, cx, cy = _disc_hits_point(x, y, dx, dy, r, x1, y1, t_best)
        if t < t_best:
            t_best, hx, hy = t, cx, cy
        t, cx, cy = _disc_hits_point(x, y, dx, dy, r, x2, y2, t_best)
        if t < t_best:
            t_best, hx, hy = t, cx, cy
    return t_best, hx, hy


# Called per agent: _nrt=False spares the atomic reference counting of the array arguments on
# every call (a quarter of a step otherwise); the function allocates nothing.
@njit(cache=True, error_model="numpy", _nrt=False)
def resolve_walls(ox, oy, dx, dy, vx, vy, r, bounds, walls, wgrid, near_start, near_items):
    """Hard walls for one body moving from (ox, oy) by (dx, dy): returns (x, y, vx, vy, touched).

    The disc is swept along the move: at its first contact with a wall (or a bound) it stops,
    loses the velocity into the wall, and slides along the wall with the part of the rest of
    the move that is not into it; that slide is swept the same way, up to ``_SLIDES`` contacts.
    So a body a radius clear of every wall stays so, passes through none however thin, and
    goes no further than the move asked (a slide is a projection of what is left of it).
    """
    touched = False
    # Every wall within a radius of the swept path is within a radius plus a step of the start,
    # so in the near list of the start's cell.
    cx, cy = cell_of(wgrid, ox, oy)
    c = cy * int(wgrid[3]) + cx
    a = near_start[c]
    b = near_start[c + 1]
    x = ox + dx
    y = oy + dy
    if a == b and bounds[0] + r <= x <= bounds[2] - r and bounds[1] + r <= y <= bounds[3] - r:
        return x, y, vx, vy, False  # no wall near, and the bounds are convex
    x = ox
    y = oy
    for k in range(_SLIDES + 1):
        t, nx, ny = _first_contact(x, y, dx, dy, r, bounds, walls, near_items, a, b)
        if t >= 1.0:
            x += dx
            y += dy
            break
        touched = True
        x += t * dx
        y += t * dy
        vn = vx * nx + vy * ny
        if vn < 0.0:
            vx -= vn * nx
            vy -= vn * ny
        if k == _SLIDES:
            break
        dx *= 1.0 - t
        dy *= 1.0 - t
        dn = dx * nx + dy * ny
        if dn < 0.0:
            dx -= dn * nx
            dy -= dn * ny
    return x, y, vx, vy, touched
