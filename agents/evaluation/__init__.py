"""antmarch.agents.evaluation: running teams on seeds and measuring them.

- :mod:`~antmarch.agents.evaluation.compare`: :func:`compare` and :func:`run_episode`;
- :mod:`~antmarch.agents.evaluation.metrics`: what an episode is scored on;
- :mod:`~antmarch.agents.evaluation.executors`: the local process pool and Ray;
- :mod:`~antmarch.agents.evaluation.scenarios`: scene variants and sniper sets that runs share.
"""
