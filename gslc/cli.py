"""The `gslc` command line: argument parsing only; each command is a module in
`gslc.commands` that calls the library API.

Exit codes (every command): 0 success / clean, 1 diagnostics at error level (or `--check`
found work), 2 usage or I/O error.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__

# command name → module in gslc.commands (each defines `add_arguments(parser)` and `run(args)`)
COMMANDS = {
    "lint": "lint",
    "fmt": "fmt",
    "encode": "codec",
    "decode": "codec",
    "roundtrip": "codec",
    "grammar": "grammar",
    "repair": "repair",
    "check": "check",
    "eval": "eval",
    "edit": "edit",
    "conformance": "conformance",
    "lower": "lower",
    "render": "render",
    "sim": "sim",
}

EXIT_OK, EXIT_DIAGNOSTICS, EXIT_USAGE = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"gslc: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def build_parser(chosen: str | None = None) -> argparse.ArgumentParser:
    """The argument parser. With `chosen`, only that command's module is imported (the others
    are registered by name): start-up stays fast whatever heavy libraries other commands need."""
    parser = _Parser(prog="gslc", description="Compiler-style toolchain for PatternGSL sewing patterns.")
    parser.add_argument("--version", action="version", version=f"gslc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module in COMMANDS.items():
        if chosen is not None and name != chosen:
            sub.add_parser(name)
            continue
        mod = importlib.import_module(f"gslc.commands.{module}")
        p = sub.add_parser(name, help=mod.HELP[name], description=mod.HELP[name])
        mod.add_arguments(name, p)
        p.set_defaults(_module=mod)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    if chosen is None and argv and argv[0] == "--version":  # no command module needed
        print(f"gslc {__version__}")
        return EXIT_OK
    parser = build_parser(chosen if chosen in COMMANDS else None)
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return args._module.run(args.command, args)
    except KeyboardInterrupt:
        print("gslc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
