"""The argument parser every antmarch command uses: whole flags only, and a guess for a mistyped one.

argparse takes any unambiguous prefix of a flag by default, so ``--agent 5`` would silently set
``--agents``: a typo that changes the run instead of stopping it. :class:`Parser` turns prefixes
off, and an unknown flag is refused with the closest flags of the command that was given
(``--grups 2``: "did you mean --groups?").
"""

from __future__ import annotations

import argparse
import difflib
from collections.abc import Sequence
from typing import Any

__all__ = ["Parser", "show_defaults", "suggest"]


class Parser(argparse.ArgumentParser):
    """:class:`argparse.ArgumentParser` with ``allow_abbrev=False`` and "did you mean" on unknown flags.

    Subparsers made from it are Parsers too (argparse builds them with the parent's class).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def parse_args(self, args: Sequence[str] | None = None, namespace: Any = None) -> argparse.Namespace:  # type: ignore[override]
        parsed, extra = self.parse_known_args(args, namespace)
        if extra:
            owner = _chosen_parser(self, parsed)
            owner.error(unrecognized(owner, extra))
        return parsed


def unrecognized(parser: argparse.ArgumentParser, extra: Sequence[str]) -> str:
    """argparse's "unrecognized arguments" message, with the flags each unknown one may have meant."""
    message = f"unrecognized arguments: {' '.join(extra)}"
    hints = []
    for word in extra:
        if word.startswith("-") and len(word) > 1:
            near = suggest(word.split("=", 1)[0], parser)
            if near:
                hints.append(f"{word.split('=', 1)[0]}: did you mean {' or '.join(near)}?")
    return "; ".join([message, *hints])


def suggest(flag: str, parser: argparse.ArgumentParser) -> list[str]:
    """The flags of ``parser`` closest to ``flag`` (at most three, best first)."""
    options = [opt for action in parser._actions for opt in action.option_strings if opt.startswith("--")]
    return difflib.get_close_matches(flag, options, n=3, cutoff=0.6)


def _chosen_parser(parser: argparse.ArgumentParser, parsed: argparse.Namespace) -> argparse.ArgumentParser:
    """The innermost subcommand's parser that ``parsed`` went through (``parser`` itself without any)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            chosen = getattr(parsed, action.dest, None)
            if chosen in action.choices:
                return _chosen_parser(action.choices[chosen], parsed)
    return parser


def show_defaults(parser: argparse.ArgumentParser) -> None:
    """Append its default to the help of every option whose help does not already say it.

    A flag that takes no value is off by default; an option whose default is None says in its own
    help what happens without it, and gets "(default: none)" only where it does not.
    """
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):
                show_defaults(sub)
            continue
        if not action.option_strings or action.help == argparse.SUPPRESS or action.dest == "help":
            continue
        if action.required or (action.help and "default" in action.help):
            continue
        if isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
            shown = "off" if action.default is False else "on"
        elif isinstance(action, argparse.BooleanOptionalAction):
            shown = action.option_strings[0] if action.default else action.option_strings[-1]
        elif action.default is None:
            shown = "none"
        else:
            shown = str(action.default)
        shown = shown.replace("%", "%%")
        action.help = f"{action.help} (default: {shown})" if action.help else f"default: {shown}"
