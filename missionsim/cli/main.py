"""The ``missionsim`` command line: the parser assembled from the command modules.

Each command module of this package defines its subcommands in one place: a
``register(subparsers)`` that adds its parser(s) and sets ``func`` (``args -> int``).
The thesis reproductions are the targets of ``missionsim reproduce TARGET``
(:mod:`missionsim.cli.reproduce`). Library modules never import this package.

Building the parser imports only the standard library and these command modules, which
import the simulator inside their command functions: ``--help`` is fast, and shows every
default (:mod:`missionsim.cli.options`). ``benchmarks/bench_cli_help.py`` times it.
"""

from __future__ import annotations

import argparse
import sys

from missionsim import __version__
from missionsim.cli import options, plan, plot, reproduce, run, scenario, study, sweep
from missionsim.cli.options import HelpFormatter, UsageError

#: the command modules, in the order their subcommands are listed by ``--help``
COMMANDS = (run, scenario, plot, sweep, plan, study, reproduce)


class Parser(argparse.ArgumentParser):
    """An argument parser (and its subcommands' parsers) that shows defaults in help."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="missionsim",
        description="Cooperative AUV search simulator (after Savage, 2003).",
    )
    parser.add_argument("--version", action="version", version=f"missionsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    name = " ".join(n for n in (args.command, getattr(args, "study", None),
                                getattr(args, "target", None)) if n)
    if (problem := options.plotting_problem(args)) is not None:
        print(f"missionsim {name}: {problem}", file=sys.stderr)
        return 2
    from missionsim.errors import ScenarioError  # after parsing: --help never imports it
    from missionsim.io import OutputError

    try:
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except OutputError as exc:  # an --out folder that cannot be written, found up front
        print(f"missionsim {name}: --out: {exc}", file=sys.stderr)
        return 2
    except UsageError as exc:
        print(f"missionsim {name}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `missionsim schema | head`: the reader left; no traceback
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print("interrupted; finished results are kept, run the same command to resume",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
