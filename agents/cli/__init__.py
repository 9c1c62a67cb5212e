"""antmarch.agents.cli: the ``antmarch`` command (:mod:`~antmarch.agents.cli.main`), one module per
subcommand, the env benchmarks, the output files and media, and the plots (:mod:`~antmarch.agents.cli.plots`).
"""
