"""The ``missionsim`` command line.

Each subcommand lives in the module of the part it drives and is registered here by
name: a module in ``COMMAND_MODULES`` exposes ``register(subparsers)``, which adds its
parser(s) and sets ``func`` (``args -> int``). Thesis reproductions register under
``missionsim reproduce TARGET`` through ``REPRODUCE_MODULES`` the same way.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from missionsim import __version__
from missionsim.errors import ScenarioError

#: Modules that add top-level subcommands (``register(subparsers)``).
COMMAND_MODULES = (
    "missionsim.commands",
    "missionsim.experiments.sweep",
    "missionsim.planning.commands",
    "missionsim.mission.commands",
    "missionsim.experiments.latency",
)

#: Modules that add ``reproduce`` targets (``register_reproduce(subparsers)``).
REPRODUCE_MODULES = (
    "missionsim.experiments.robustness",
    "missionsim.experiments.planning_tables",
    "missionsim.experiments.chapter8",
)


def _optional_import(name: str):
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:  # a part not installed in this build
        if exc.name and name.startswith(exc.name):
            return None
        raise


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="missionsim",
        description="Cooperative AUV search simulator (after Savage, 2003).",
    )
    parser.add_argument("--version", action="version", version=f"missionsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        module = _optional_import(name)
        if module is not None:
            module.register(sub)
    reproduce = sub.add_parser("reproduce", help="regenerate the thesis's tables")
    targets = reproduce.add_subparsers(dest="target", metavar="TARGET")
    for name in REPRODUCE_MODULES:
        module = _optional_import(name)
        if module is not None:
            module.register_reproduce(targets)
    reproduce.set_defaults(func=lambda args: _missing_target(reproduce))
    return parser


def _missing_target(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except ScenarioError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; finished results are kept, run the same command to resume",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
