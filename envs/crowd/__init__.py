"""The crowd engine: people as discs walking on a plane with walls, exits and fire.

Every crowd env (today the evacuation) is a scenario on this layer: it packs its scene into a
:class:`~antmarch.envs.crowd.world.KernelWorld`, keeps the state arrays laid out as
:mod:`.state` says, and calls the ``move`` of its operational model
(:func:`~antmarch.envs.crowd.social_force.move` or :func:`~antmarch.envs.crowd.speed_model.move`,
by ``PedestrianParams.model``) from its own step kernel, then scores and observes as it likes. The engine imports nothing of any env.

- ``world.py``: the static world (wall segments, exits, cell lists) and the kernel convention;
- ``walls.py``: hard walls, a body's disc swept along its move;
- ``field.py``: the geodesic distance to the exits (fast marching) and its queries;
- ``fire.py``: fire zones that may spread, and the exit field that depends on them;
- ``social_force.py``: the default operational model, one env step of walking bodies;
- ``speed_model.py``: the collision-free speed model, the same step, first order;
- ``measure.py``: measurement lines and areas (flow, density, speed);
- ``seams.py``: periodic corridors, whose walls and distances wrap across the seams;
- ``params.py``: the body, walking and fire parameters; ``state.py``: the state layout.

Floors and stairs (RiMEA tests 2, 3, 8, 13 and 14), as they would enter: a floor is a plane
with its own ``KernelWorld``; a stair is a walkable polygon that joins an edge of one floor to
an edge of the next, with its length along the slope and a speed factor for going up and down
(RiMEA 2 and 3 give the speeds). The state gains one ``floor`` column (int, like ``status``);
the neighbour grid and the walls are looked up per floor, so bodies on different floors never
feel each other; a body that crosses a stair's end edge changes floor. The exit field becomes
one fast-marching solve over the floors' grids joined at the stairs (a stair cell's cost is
its slope length over its plan length, divided by its speed factor), so the geodesic distance
and direction lead down the stairs to the exits. Rendering draws one floor at a time, or the
floors side by side. Nothing of this exists yet; today's scenes are one floor.
"""
