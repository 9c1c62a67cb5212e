"""Benchmarks of the envs: throughput, frames/s and memory beside their peers, and the crowd.

``antmarch bench`` (:mod:`antmarch.agents.cli.bench`) parses the flags and prints; the work is
here. :mod:`.envs` times an env's PettingZoo loop, its API floor and its peers in one process,
:mod:`.consumers` the four consuming loops of trainers against MAgent2 (the headline), :mod:`.infos` what the per-agent infos cost a consuming loop, :mod:`.march` the march's
figures, :mod:`.crowd` the RiMEA scenes beside JuPedSim, and :mod:`.report` prints a result.
"""
