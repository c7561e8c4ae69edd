"""The ``fttools`` command line: answers for your own arm without writing code.

Each subcommand parses, calls the library and prints; ``--json`` writes a JSON
document to stdout (``--json PATH``: to a file, beside the printed summary) and
``--plot PATH`` the subcommand's figure of the paper (Figs. 1-4). Bad input
prints one line on stderr and exits with status 2; outputs are checked before
anything is computed. Angles on the command line and in the output are
degrees, lengths are in the units of ``--links``, rates in 1/s; joints are
numbered from 1, as in the paper.
"""

from __future__ import annotations

import os
import sys
import warnings

__all__ = ["build_parser", "main"]

# Nothing heavy is imported at module level: the console script imports this module
# before main() can catch a Ctrl-C, so the subcommands (numpy, the library) are imported
# inside main(), where an interrupt is one line and exit status 130.


def build_parser():
    """The argument parser (exposed for the documentation and the tests).

    Returns
    -------
    fttools.cli.options.Parser
        With the subcommands' parsers in its ``commands`` (name to parser).
    """
    from fttools import __version__
    from fttools.cli import analysis, theory
    from fttools.cli.options import Parser

    parser = Parser(
        prog="fttools",
        description=(
            "Failure-tolerance analysis of redundant arms with undetected locked-joint "
            "failures (Goel, Maciejewski & Balakrishnan): planar arms (--links) and spatial "
            "ones (--robot, --urdf, --dh). Angles are in degrees, lengths in the unit of "
            "--links (metres for a spatial arm), rates in 1/s; joints are numbered from 1."
        ),
    )
    parser.add_argument("--version", action="version", version=f"fttools {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    theory.add_commands(sub)
    analysis.add_commands(sub)
    parser.commands = sub.choices
    return parser


#: The exit status of a command stopped by Ctrl-C (128 + SIGINT, as shells report it).
INTERRUPTED = 130


def main(argv=None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for bad input, 130 when stopped by Ctrl-C.
    """
    try:
        return _run(argv)
    except KeyboardInterrupt:
        # Before a subcommand was parsed (while importing, say): no command to name yet.
        print("fttools: interrupted", file=sys.stderr)
        return INTERRUPTED


def _run(argv) -> int:
    from fttools.cli.options import OPTION_OF_KEYWORD, option_message
    from fttools.errors import MemoryLimitError

    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # The top-level parser would name only "fttools": the subcommand's parser says
        # which command did not take them, as every other usage error does.
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")

    def one_line(message, category, *_):
        # A warning (e.g. a stale result in --cache, recomputed) as one line, without
        # the source path and line that Python's default format adds.
        print(f"fttools {args.command}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line
            return args.func(args)
    except BrokenPipeError:
        # Output piped into e.g. `head`, which closed early: what was asked for has been
        # read. Point stdout at /dev/null so that flushing it at exit cannot fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryLimitError as exc:
        # Named as the options that ask for the memory, not as the library's keywords.
        named = " with ".join(
            f"--{OPTION_OF_KEYWORD.get(k, k)} {v}" for k, v in exc.parameters.items()
        )
        print(f"fttools {args.command}: error: {named}: {exc.detail}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        cache = getattr(args, "cache", None)
        hint = (
            f"; run the same command again to resume from the chunks saved in {cache}"
            if cache
            else ""
        )
        print(f"fttools {args.command}: interrupted{hint}", file=sys.stderr)
        return INTERRUPTED
    except (ValueError, OSError) as exc:
        # OSError: a file that cannot be written, a cluster that cannot be reached.
        print(f"fttools {args.command}: error: {option_message(str(exc))}", file=sys.stderr)
        return 2
