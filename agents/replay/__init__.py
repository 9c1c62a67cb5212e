"""The Web3D replay: a recorded episode as one self-contained HTML page in 3D.

Wrap an env in :class:`ReplayRecorder`, run the episode, and write the page::

    from antmarch.agents.replay import ReplayRecorder
    from antmarch.envs import get_spec

    env = ReplayRecorder(get_spec("evacuation").parallel_env())
    env.reset(seed=0)
    while env.agents:
        env.step({a: env.action_space(a).sample() for a in env.agents})
    env.write_html("replay.html")

:mod:`.recorder` records, :mod:`.scenes` says what the page draws of each kind of world, :mod:`.frames` which
frames are kept and how they are packed, :mod:`.page` writes the page with :mod:`.player`'s
HTML and JavaScript, and :mod:`.browser` drives headless Chromium for tests and screenshots.
"""

from antmarch.agents.replay.recorder import ReplayRecorder

__all__ = ["ReplayRecorder"]
