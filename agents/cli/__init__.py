"""antmarch.agents.cli: the ``antmarch`` command (:mod:`~antmarch.agents.cli.main`), one module per
subcommand. Each parses its flags and prints; the work is done by the rooms it calls (policies,
evaluation, benchmark, replay, plots, output).
"""
