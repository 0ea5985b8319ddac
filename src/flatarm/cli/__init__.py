"""The ``flatarm`` command line: it parses, calls the library and prints; the physics lives in the library.

Options of scenario quantities are spelled from :mod:`flatarm.model.parameters`
(``--stiffness``, alias ``--k3``); every error is one line on standard
error with exit status 2 (a study where every point failed exits with 1).
"""

from __future__ import annotations

import shlex
import sys
import warnings

from .. import __version__
from ..analysis.executors import WorkerLostError
from ..base.errors import FlatarmError
from . import control, design, experiment, exports, models, robustness, simulate, studies
from .common import DeprecatedOption, Parser

#: Modules registering sub-commands, in the order of ``flatarm --help``.
COMMANDS = (simulate, design, robustness, control, studies, experiment, models, exports)


def build_parser() -> Parser:
    """The argument parser of every sub-command."""

    parser = Parser(prog="flatarm", description="Differentially flat underactuated planar arms "
                                    "with elastic passive joints: plan, simulate, swept areas, the paper's studies.")
    parser.add_argument("--version", action="version", version=f"flatarm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in COMMANDS:
        module.register(sub)
    return parser


def _run(args, argv: list[str]) -> int:
    """Run the chosen command; library errors become one line and exit status 2."""
    try:
        return args.func(args)
    except WorkerLostError as exc:  # a study's worker died: say how to resume it
        again = ["flatarm", *argv] + ([] if "--resume" in argv else ["--resume"])
        print(f"flatarm: error: {exc}: {shlex.join(again)}", file=sys.stderr)
    except FlatarmError as exc:
        print(f"flatarm: error: {exc}", file=sys.stderr)
    except OSError as exc:  # a path the user gave cannot be written or read
        print(f"flatarm: error: {exc.filename or 'a file'}: {exc.strerror or exc}", file=sys.stderr)
    except KeyboardInterrupt:
        print("flatarm: interrupted", file=sys.stderr)
        return 130
    return 2


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``flatarm`` console script; returns the exit status."""
    parser = build_parser()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            try:
                args = parser.parse_args(argv)
            except SystemExit as exc:  # --help, --version, or a usage error already printed as one line
                return int(exc.code or 0)
            return _run(args, list(sys.argv[1:] if argv is None else argv))
        finally:
            for w in caught:  # the library's DeprecationWarnings are for programs; an old option's is for the user
                if issubclass(w.category, DeprecatedOption) or not issubclass(
                        w.category, (DeprecationWarning, PendingDeprecationWarning)):
                    print(f"flatarm: warning: {w.message}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
