"""The ``rover-crm`` command line.

Each subcommand lives in a module of its own that defines ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. This file only dispatches, and turns a
:class:`~rover_terrain_env.validation.ParameterError` into one line on stderr and exit code 2.
Subcommand modules must not import Taichi or torch at import time, so ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from rover_terrain_env._version import __version__
from rover_terrain_env.validation import ParameterError

#: subcommand name -> module that implements it
SUBCOMMANDS: dict[str, str] = {
    "sensitivity": "optim.commands.sensitivity",
    "evaluate": "optim.commands.evaluate",
    "wheel": "rover_terrain_env.commands.wheel",
    "simulate": "rover_terrain_env.commands.simulate",
    "rl-train": "optim.commands.rl_train",
    "rl-eval": "optim.commands.rl_eval",
    "optimize": "optim.commands.optimize",
    "report": "optim.commands.report",
}

EXIT_USAGE = 2


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="rover-crm",
        description="Co-design rover wheels and steering on CRM (SPH) granular terrain.",
    )
    parser.add_argument("--version", action="version", version=f"rover-crm {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        sub = subparsers.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args._run(args) or 0)
    except ParameterError as error:
        print(f"rover-crm {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
