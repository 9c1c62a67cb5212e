"""Refusals that several commands share, made before any run starts and in the flags as typed."""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from pathlib import Path

from antmarch.planners.errors import InputError, MissingExtraError, MissingFileError

RL_INSTALL = 'pip install torch==2.13.0 "antmarch[rl]"'
RAY_INSTALL = 'pip install "antmarch[ray]"'


def missing_module(names: Iterable[str]) -> str | None:
    """The first module that ``names`` need and that does not import, or None."""
    for name in names:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            return exc.name or name  # torch missing under stable_baselines3 names torch
    return None


def check_at_least(flag: str, value: int | None, low: int) -> None:
    if value is not None and value < low:
        raise InputError(f"{flag}: must be an integer >= {low}, got {value}")


def check_teams(flag: str, teams: Iterable[str]) -> None:
    """A ``ppo:PATH`` team needs the rl extra and an existing model file."""
    for team in teams:
        if not team.startswith("ppo:"):
            continue
        missing = missing_module(("stable_baselines3", "supersuit", "torch"))
        if missing is not None:
            raise MissingExtraError(
                f"{flag} {team}: PPO needs the rl extra (missing {missing}): {RL_INSTALL}"
            )
        path = Path(team[len("ppo:") :])
        if not path.is_file():
            raise MissingFileError(f"{flag} {team}: no such PPO model file {str(path)!r}")


def check_executor(executor: str, address: str | None) -> None:
    if address is not None and executor != "ray":
        raise InputError(f"--address: only with --executor ray, got --executor {executor}")
    missing = missing_module(("ray",)) if executor == "ray" else None
    if missing is not None:
        raise MissingExtraError(f"--executor ray: needs the ray extra (missing {missing}): {RAY_INSTALL}")
