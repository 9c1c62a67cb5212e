"""Benchmarks of the envs: throughput, frames/s and memory beside their peers, and the suite.

``antmarch bench`` (:mod:`antmarch.agents.cli.bench`) parses the flags and prints; the work is
here. :mod:`.envs` runs an env's benchmark: the consuming loop of :mod:`.loops` at each agent
count, beside the API floor and the peers of :mod:`.peers`; :mod:`.consumers` the four consuming
loops of trainers against MAgent2 (the headline); :mod:`.infos` what the per-agent infos cost a
consuming loop; :mod:`.memory` the peak memory of a fresh process; :mod:`.vector` the batched
API; and :mod:`.report` prints a result. The crowd's figures beside JuPedSim are
:mod:`antmarch.envs.evacuation.validation.bench`. The benchmark's tasks and scores are
:mod:`.suite`, :mod:`.run`, :mod:`.scores`, :mod:`.leaderboard` and :mod:`.tables`.
"""
