"""The ``hcs-gym`` command: the application layer over ``hcs_gym`` and ``agents``.

Every sub-command lives in its own module under :mod:`agents.commands` and exposes

* ``HELP`` - one line for ``hcs-gym --help``,
* ``add_arguments(parser)`` - its options,
* ``run(args) -> int`` - the work, importing heavy libraries only here so ``--help`` stays fast.

The sub-command's name is the module's name with ``_`` replaced by ``-`` (``train_rl`` -> ``train-rl``).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from agents import commands


def build_parser() -> argparse.ArgumentParser:
    """Collect every module of :mod:`agents.commands` into one argparse parser."""
    parser = argparse.ArgumentParser(prog="hcs-gym", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        sub = subparsers.add_parser(info.name.replace("_", "-"), help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    args = build_parser().parse_args(argv)
    return int(args.run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
