"""The ``antmarch`` command line.

Every subcommand takes ``--json``: then stdout holds one JSON object and nothing else,
and progress and logs go to stderr. Each subcommand lives in its own module under
``antmarch.agents.cli`` with two functions, ``add_parser(subparsers)`` and
``run(args) -> dict``; the dict is what ``--json`` prints.
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
from collections.abc import Sequence

import numpy as np

from antmarch.agents.cli.parser import Parser, show_defaults
from antmarch.agents.output import interrupts
from antmarch.planners.errors import InputError

# name -> module under antmarch.agents.cli, in the order `antmarch --help` lists them.
# What a cold kernel cache costs each command on 2 cores (seconds, measured on an idle machine);
# the cold-start notice of antmarch.planners.jit quotes it.
COLD_START_S = {"plan2d": 15, "plan3d": 10, "rollout": 60, "compare": 60, "bench": 60, "benchmark": 60}

COMMANDS = {
    "plan2d": "plan2d",
    "plan3d": "plan3d",
    "rollout": "rollout",
    "compare": "compare",
    "bench": "bench",
    "benchmark": "benchmark",
}


def _jsonable(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def emit_json(obj: dict) -> None:
    """Write ``obj`` as the one JSON object on stdout."""
    sys.stdout.write(json.dumps(obj, default=_jsonable))
    sys.stdout.write("\n")
    sys.stdout.flush()


def log(*parts: object) -> None:
    """Progress and logs: always stderr, so stdout stays clean for --json."""
    print(*parts, file=sys.stderr, flush=True)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``only``, just that subcommand's module is imported.

    Command modules may import heavy packages (pettingzoo, gymnasium, torch); importing only
    the one that runs keeps a cold ``antmarch plan2d`` fast.
    """
    parser = Parser(
        prog="antmarch",
        description="Multi-agent path planning environments led by ant colony planners.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    names = [only] if only is not None else list(COMMANDS)
    for name in names:
        module = importlib.import_module(f"antmarch.agents.cli.{COMMANDS[name]}")
        p = module.add_parser(sub)
        _plain_help(p)
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout, logs on stderr")
        p.set_defaults(_run=module.run, _print=getattr(module, "print_text", None))
        show_defaults(p)
    return parser


_ROLE = re.compile(r":(?:mod|func|class|meth|attr|data|obj|exc):`~?([^`]+)`")


def plain(text: str | None) -> str | None:
    """Docstring markup as a terminal shows it: ``x`` and :func:`~a.b` become x and b."""
    if not text:
        return text
    text = _ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1] if m.group(0).count("~") else m.group(1), text)
    return text.replace("``", "")


def _plain_help(parser: argparse.ArgumentParser) -> None:
    parser.description = plain(parser.description)
    for action in parser._actions:
        action.help = plain(action.help)


def main(argv: Sequence[str] | None = None) -> int:
    interrupts.install()
    argv = list(sys.argv[1:] if argv is None else argv)
    only = argv[0] if argv and argv[0] in COMMANDS else None
    args = build_parser(only).parse_args(argv)
    from antmarch.planners import jit

    try:
        with interrupts.stops_first(), jit.cold_start_estimate(COLD_START_S[args.command]):
            result = args._run(args)
    except (KeyboardInterrupt, SystemError) as exc:
        if not interrupts.is_ctrl_c(exc):
            raise
        print(f"antmarch {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        # Bad input (scene, terrain, option, missing file or extra), also when a worker process met
        # it: one clear line, no traceback, in the flags the user typed. Any other exception is a bug
        # and keeps its traceback.
        refusal = _refusal(exc)
        if refusal is None:
            raise
        from antmarch.agents.evaluation.scenarios import in_flags

        print(f"antmarch {args.command}: error: {in_flags(refusal)}", file=sys.stderr)
        return 2
    if args.json:
        emit_json(result)
    elif args._print is not None:
        args._print(result, args)
    else:
        print(json.dumps(result, default=_jsonable, indent=2))
    return 0


def _refusal(exc: BaseException) -> str | None:
    """The one-line message of a refusal, or None for an exception that is a bug."""
    if isinstance(exc, InputError):
        return str(exc)
    from antmarch.agents.evaluation.executors import TaskError

    if isinstance(exc, TaskError) and isinstance(exc.__cause__, InputError):
        return str(exc)
    return None


if __name__ == "__main__":
    raise SystemExit(main())
