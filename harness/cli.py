"""The ``omnimav`` command line: one subcommand module per job.

Each module in :data:`COMMANDS` provides ``add_parser(subparsers)`` (registering its
subcommand, with ``run`` as the parser's ``func`` default) and ``run(args) -> int``.
"""
from __future__ import annotations

import argparse
import sys

from . import cmd_analyze, cmd_animate, cmd_docs, cmd_simulate, cmd_robustness
from . import cmd_zero_dynamics

COMMANDS: tuple = (cmd_simulate, cmd_analyze, cmd_docs, cmd_animate, cmd_robustness, cmd_zero_dynamics)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="omnimav",
        description="Co-simulation of the omnidirectional planar MAV (Ali, Gabellieri & Franchi) as FMI 2.0 FMUs.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``omnimav`` console script."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
