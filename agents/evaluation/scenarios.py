"""The env options ``compare`` and ``rollout`` share, and each env's own, from the env registry.

The options every env takes (groups, agents per group, max cycles, discrete actions) are here;
each env's own (a scene, a terrain, ...) are declared in its registry entry
(:class:`~antmarch.envs.registry.EnvSpec` ``options``), which also turns them into keyword
arguments. An option of another env than the one chosen is refused, naming the env it is for.

The named scene and terrain variants (``station-spreading``, ``paper-snipers``) live with their
envs' specs (``antmarch.envs.evacuation.spec``, ``antmarch.envs.mountain_march.spec``).
"""

from __future__ import annotations

import argparse
import re
from typing import Any

from antmarch.envs.registry import get as get_spec
from antmarch.envs.registry import names as env_names
from antmarch.envs.registry import registered
from antmarch.planners.errors import InputError

__all__ = ["ENV_HELP", "KWARG_FLAGS", "add_env_options", "env_kwargs_from_args", "in_flags"]

ENV_HELP = (
    f"a registered env (built in: {', '.join(env_names())}), or module:NAME for an env that "
    "importing module registers (default: evacuation)"
)


def add_env_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--groups", type=int, default=None, help="groups of a leader and its followers (default: the env's)"
    )
    p.add_argument(
        "--agents", type=int, default=None, help="agents per group, leader included (default: the env's)"
    )
    seen: set[str] = set()
    for spec in registered():
        for opt in spec.options:
            if opt.flag in seen:
                continue
            seen.add(opt.flag)
            if opt.type is None:
                p.add_argument(opt.flag, action="store_true", help=opt.help)
            else:
                p.add_argument(opt.flag, type=opt.type, default=None, help=f"{opt.help} (default: the env's)")
    p.add_argument(
        "--max-cycles", type=int, default=None, help="steps before truncation (default: the env's)"
    )
    p.add_argument("--discrete", action="store_true", help="Discrete(9) actions")


# env keyword -> the command-line flag that sets it, so errors name what the user typed.
KWARG_FLAGS = {
    "n_groups": "--groups",
    "n_followers": "--agents",
    "max_cycles": "--max-cycles",
    "continuous_actions": "--discrete",
    "render_size": "--size",
}
_KWARG = re.compile(r"\b(" + "|".join(KWARG_FLAGS) + r")\b")


def in_flags(message: str) -> str:
    """``message`` with the env's keyword names replaced by the flags that set them."""
    return _KWARG.sub(lambda m: KWARG_FLAGS[m.group(1)], message)


def env_kwargs_from_args(args: Any) -> dict[str, Any]:
    """The env keyword arguments the shared options ask for (only those given)."""
    kw: dict[str, Any] = {}
    if args.groups is not None:
        kw["n_groups"] = args.groups
    if args.agents is not None:
        if args.agents < 1:
            raise InputError(f"--agents: must be >= 1 (the leader), got {args.agents}")
        kw["n_followers"] = args.agents - 1
    if args.max_cycles is not None:
        kw["max_cycles"] = args.max_cycles
    if args.discrete:
        kw["continuous_actions"] = False
    spec = get_spec(args.env)
    own = {opt.dest for opt in spec.options}
    given: dict[str, Any] = {}
    foreign: dict[str, list[str]] = {}
    for other in registered():
        for opt in other.options:
            value = getattr(args, opt.dest, None)
            if value is None or value is False:
                continue
            if opt.dest in own:
                given[opt.dest] = value
            else:
                foreign.setdefault(other.name, []).append(opt.flag)
    for name, flags in foreign.items():
        raise InputError(f"{'/'.join(dict.fromkeys(flags))}: only for --env {name}")
    kw.update(spec.env_kwargs(given))
    return kw
