"""The ``casecoord`` command line: the top-level options, every command group's parser, and how a command's
failure ends (exit 1: bad input, 2: usage; each in one line)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator, Sequence

from casecoord import accel
from casecoord.cases.errors import LibraryError
from casecoord.config import args as A
from casecoord.config.args import UsageError
from casecoord.config.base import ConfigError
from lab.cli import defences, experiments, plays, retrieve, running, tooling
from lab.cli.common import DEFAULT_LIBRARY, CliError, Parents

COMMANDS = (  # in the order --help lists them
    plays.add_cases,
    retrieve.add_retrieve,
    experiments.add_sim,
    experiments.add_trials,
    experiments.add_game,
    experiments.add_scenarios,
    experiments.add_sweep,
    running.add_router,
    defences.add_security,
    defences.add_intrude,
    running.add_up,
    running.add_status,
    running.add_view,
    defences.add_dst,
    running.add_gc,
    tooling.add_accel,
    experiments.add_analyze,
)


def build_parser() -> argparse.ArgumentParser:
    """The whole command line; each command's options come from its group's module."""
    parser = A.Parser(
        prog="casecoord", description="Case-based multi-robot coordination for robot soccer.",
        epilog="--config and --library may also follow the command. Exit status: 0 success, 1 bad input (a file, "
               "the library, the config, an unknown case id), 2 usage (an option or a value out of range, a missing "
               "file), 3 the Zenoh network could not be reached (up, router, intrude)",
    )
    parser.add_argument("--config", metavar="DIR", type=A.input_dir(),
                        help="configuration directory (default: $CASECOORD_CONFIG or ./config)")
    parser.add_argument("--library", metavar="PATH", action="append", type=A.input_path(),
                        help=f"case file or directory; repeatable (default: {DEFAULT_LIBRARY}/)")
    sub = parser.add_subparsers(dest="command", required=True)
    # the same two options after the command too (`casecoord game --library my-plays`), added to those before it
    config = A.Parser(add_help=False)
    config.add_argument("--config", metavar="DIR", type=A.input_dir(), dest="config_after",
                        help="configuration directory (also before the command)")
    library = A.Parser(add_help=False, parents=[config])
    library.add_argument("--library", metavar="PATH", action="append", type=A.input_path(), dest="library_after",
                         help=f"case file or directory; repeatable (also before the command; default: "
                              f"{DEFAULT_LIBRARY}/)")

    parents = Parents(config, library)
    for add in COMMANDS:
        add(sub, parents)
    return parser


def command_parsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
                    ) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """Every command of ``parser`` (one without sub-commands), as the words that name it (``("cases",
    "validate")``) and its own parser."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for sub in subs:
        for name, p in sub.choices.items():
            yield from command_parsers(p, (*path, name))


def main(argv: Sequence[str] | None = None) -> int:
    """The command line. Run as the program (no ``argv``), a command that held a Zenoh session ends the process
    itself (:func:`casecoord.net.bus.leave_process`): Python's finalization can abort it then."""
    code = _run(argv)
    if argv is None and "casecoord.net.bus" in sys.modules:
        from casecoord.net.bus import exit_code  # loaded already: the command held a Zenoh session

        return exit_code(code)
    return code


def _run(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    accel.enable()  # the compiled hot modules for the command's imports, when they are built from these sources
    try:
        return args.func(args)
    except LibraryError as exc:
        print(exc.report(), file=sys.stderr)
        return 1
    except (CliError, ConfigError) as exc:
        print(f"casecoord: {exc}", file=sys.stderr)
        return 1
    except UsageError as exc:
        print(f"casecoord {args.command}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
