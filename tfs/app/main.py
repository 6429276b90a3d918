"""The ``tfs`` command line. Each sub-command lives in :mod:`tfs.app.commands` and registers itself.

One error path: every failure a user can meet is one line on stderr, ``tfs COMMAND: error: ...``, naming the
input and what to do. Exit status 0 on success, 1 when the work failed (an input file that cannot be used, a fit
that misses its recording, a verification that fails), 2 for a usage error found before any work (an option
value that cannot be right, an output that is one of the inputs, an output folder that does not exist), 130 on
Ctrl-C. Warnings are one line each too (``tfs COMMAND: warning: ...``).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from tfs import __version__
from tfs.files import OutputPathError
from .checks import UsageError
from .commands import COMMAND_MODULES

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error (exit status 2) that points at ``--help``."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``tfs`` parser with every sub-command of :data:`COMMAND_MODULES` registered.

    Returns
    -------
    argparse.ArgumentParser
        A parser whose usage errors print one line and exit with status 2.
    """
    parser = _Parser(
        prog="tfs",
        description="Trajectory Formation System (Ijspeert, Nakanishi & Schaal 2001): learn, replay, simulate, verify.",
    )
    parser.add_argument("--version", action="version", version=f"tfs {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(f".commands.{name}", __package__).register(sub)
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _format_warning(prog: str):
    def format(message, category, filename, lineno, line=None):
        return f"{prog}: warning: {_one_line(message)}\n"
    return format


def _failure(exc: BaseException) -> tuple[int, str]:
    """Exit status and message for an exception that ends a command."""
    if isinstance(exc, (UsageError, OutputPathError)):
        return EXIT_USAGE, str(exc)
    if isinstance(exc, OSError) and exc.strerror:  # "path: No such file or directory", without "[Errno 2]"
        return EXIT_FAILED, f"{exc.filename}: {exc.strerror}" if exc.filename else exc.strerror
    if isinstance(exc, (ValueError, TypeError, OSError)):
        return EXIT_FAILED, str(exc) or type(exc).__name__
    if isinstance(exc, MemoryError):
        return EXIT_FAILED, "out of memory; the input or the options ask for more samples than this machine holds"
    if isinstance(exc, RecursionError):
        return EXIT_FAILED, "an input is nested too deeply to be read"
    return EXIT_FAILED, (f"internal error {type(exc).__name__}: {exc} (a bug: please report it with the command "
                         "line)")


def main(argv: list[str] | None = None) -> int:
    """Run the ``tfs`` command line.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 success, 1 failure, 2 usage error, 130 interrupted.
    """
    try:
        return _main(argv)
    except KeyboardInterrupt:  # before the command started (while importing)
        print("\ntfs: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    prog = f"tfs {args.command}"
    formatwarning, warnings.formatwarning = warnings.formatwarning, _format_warning(prog)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # every failure is one line; a bug says so
        code, message = _failure(exc)
        print(f"{prog}: error: {_one_line(message)}", file=sys.stderr)
        return code
    finally:
        warnings.formatwarning = formatwarning


if __name__ == "__main__":
    sys.exit(main())
