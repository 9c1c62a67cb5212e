"""antmarch.agents.plots: the matplotlib figures of plan2d, plan3d and compare (extra ``plot``)."""
