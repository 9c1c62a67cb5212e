"""The record of one episode that the Web3D replay page is built from.

A leaf module: the recorder (:mod:`.recorder`) fills a :class:`Replay`, and the page writer
(:mod:`.page`) and its scenes (:mod:`.scenes`) read one, so none of them imports another to name it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Replay"]


@dataclass
class Replay:
    """One recorded episode: a row per capture (after reset, then after every step)."""

    env: Any  # the unwrapped env (its static world: scene or terrain, snipers, layout)
    kind: str  # the Web3D scene kind of its env (EnvSpec.web3d_scene): "floor-plan", "terrain", ...
    agents: list[str]
    groups: np.ndarray  # (N,) group of each agent
    leaders: np.ndarray  # (N,) bool
    outcome_names: tuple[str, ...]  # the env's outcomes in order, e.g. ("evacuated", "dead")
    outcome_codes: tuple[int, ...]
    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)  # (N, 2) float32 each
    heights: list[np.ndarray] = field(default_factory=list)  # (N,) float32 each (terrain only)
    status: list[np.ndarray] = field(default_factory=list)  # (N,) int8 each
    counts: list[tuple[int, ...]] = field(default_factory=list)  # the env's counts() at each capture
    # (capture index, agent, (k, 2) path) each time an agent's planned route changes; None removes it
    paths: list[tuple[int, str, np.ndarray | None]] = field(default_factory=list)
    # (capture index, [(k, 2) ring, ...]) each time the fire outlines change (floor plan)
    fires: list[tuple[int, list[np.ndarray]]] = field(default_factory=list)
    truncated: bool = False  # the episode was cut off at max_cycles with agents still inside
    safe_exits: tuple[str, ...] = ()  # floor plan: the exits not blocked by fire at reset
    waiting_code: int | None = None  # the status of an agent waiting to enter (the env's waiting_status)
    style: dict[str, Any] = field(
        default_factory=dict
    )  # the env's EnvSpec.web3d_style (heading, palette, words)

    @property
    def n_captures(self) -> int:
        return len(self.times)
