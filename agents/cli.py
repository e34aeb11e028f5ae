"""The ``hcs-gym`` command: the application layer over ``hcs_gym`` and ``agents``.

Every sub-command lives in its own module under :mod:`agents.commands` and exposes

* ``HELP`` - one line for ``hcs-gym --help``,
* ``add_arguments(parser)`` - its options (the shared ones are in ``agents.commands._options``),
* ``run(args) -> int`` - the work, importing heavy libraries only here so ``--help`` stays fast.

The sub-command's name is the module's name with ``_`` replaced by ``-`` (``train_rl`` -> ``train-rl``);
modules whose name starts with ``_`` are helpers, not commands. Every command checks, right after
parsing, that its outputs can be written (:mod:`agents.commands._outputs`) before it starts work.

Errors are reported here, once for every command: a ValueError or OSError prints one line
``hcs-gym CMD: error: ...`` to stderr and exits 2 (``--debug``: the traceback instead); Ctrl-C exits
130. Usage errors are argparse's (exit 2); a number out of its option's range (the ``type=`` of
:mod:`agents.commands._options`) is one ``hcs-gym CMD: error: argument --X: ...`` line, exit 2.
``hcs-gym`` without a command prints the help and exits 0.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from agents import commands
from agents.commands._options import CommandParser, HelpFormatter, OptionValueError

DESCRIPTION = "Learn, validate and replicate human control strategy in driving (Nechyba & Xu)."
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130
"""128 + SIGINT, what a shell reports for a program ended by Ctrl-C."""


def package_version() -> str:
    """The installed distribution's version, else (a source tree never installed) ``hcs_gym``'s."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hcs-gym")
    except PackageNotFoundError:
        import hcs_gym

        return hcs_gym.__version__


def build_parser() -> argparse.ArgumentParser:
    """Collect every command module of :mod:`agents.commands` into one argparse parser."""
    parser = CommandParser(prog="hcs-gym", description=DESCRIPTION, formatter_class=HelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error instead of a one-line message"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        sub = subparsers.add_parser(
            info.name.replace("_", "-"),
            help=module.HELP,
            description=module.HELP,
            formatter_class=HelpFormatter,
        )
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except OptionValueError as error:  # a number out of its option's range: like a command's ValueError
        print(error, file=sys.stderr)
        return EXIT_ERROR
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return int(args.run(args) or 0)
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"hcs-gym {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, OSError) as error:
        if args.debug:
            raise
        message = " ".join(str(error).splitlines()) or type(error).__name__
        print(f"hcs-gym {args.command}: error: {message}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
