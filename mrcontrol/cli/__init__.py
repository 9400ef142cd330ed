"""The command line: ``mrcontrol COMMAND ...``.

Each command lives in its own module of this package, named as the command, with
``add_parser(subparsers)`` that registers its options and sets ``run``. A
:class:`~mrcontrol.errors.UserError` becomes one line on standard error and exit
status 2, never a traceback; where the error names a parameter of the library
(:attr:`~mrcontrol.errors.UserError.parameter`), the line names the flag that sets it
instead (:func:`flag_message`), so that each check is written once, in the library.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import json
import signal
import sys
import threading
import warnings

from ..errors import UserError

__all__ = ["COMMANDS", "add_compile_option", "add_design_option", "add_executor_option", "build_parser",
           "compile_choice", "flag_message", "main", "print_json", "print_warnings"]

#: The command modules, in the order ``mrcontrol --help`` lists them.
COMMANDS = ("modes", "simulate", "gain", "bench", "comfort", "road", "damper", "damper_score", "report", "sweep",
            "tune", "pareto", "benchmark", "cache", "check", "identify", "export", "robust", "examples")


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line and exit status 2, and help in plain text."""

    def error(self, message: str):  # noqa: D401 - argparse's name
        self.exit(2, f"{self.prog}: error: {message}\n")

    def format_help(self) -> str:
        # the descriptions come from docstrings: no reStructuredText markup on a terminal
        return super().format_help().replace("``", "").replace("`", "'")


def build_parser() -> argparse.ArgumentParser:
    """The parser of every command."""
    from .. import __version__

    parser = _Parser(prog="mrcontrol", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"mrcontrol {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(subparsers)
    parser.set_defaults(command_parsers=subparsers.choices)
    return parser


def flag_message(error: UserError, parser: argparse.ArgumentParser | None) -> str:
    """The message of ``error``, naming the flag of ``parser`` that sets the parameter it names.

    The flag is the option whose destination is the parameter (``--realisations`` sets
    ``realisations``; ``dest=`` names the parameter where the flag is spelled otherwise).

    Examples
    --------
    >>> parser = argparse.ArgumentParser()
    >>> _ = parser.add_argument("--param", dest="bounds", action="append")
    >>> flag_message(UserError("LOW must be below HIGH", parameter="bounds"), parser)
    '--param: LOW must be below HIGH'
    >>> flag_message(UserError("LOW must be below HIGH", parameter="limits"), parser)
    'limits: LOW must be below HIGH'
    """
    if error.parameter and parser is not None:
        for action in parser._actions:  # argparse keeps no public index of its options
            if action.dest == error.parameter and action.option_strings:
                return f"{max(action.option_strings, key=len)}: {error.problem}"
    return str(error)


def add_compile_option(parser: argparse.ArgumentParser) -> None:
    """``--no-compile``: the commands that run closed loops."""
    parser.add_argument("--no-compile", action="store_true",
                        help="run the closed loops on CasADi's virtual machine instead of compiling them "
                             "(default: compiled where a C compiler is found, kept in `mrcontrol cache`)")


def add_design_option(parser: argparse.ArgumentParser) -> None:
    """``--design NAME`` (repeatable): only these designs run, with the baseline (every ratio is to it); a
    bound only where it is named (:func:`mrcontrol.study.pick_designs`)."""
    parser.add_argument("--design", dest="designs", action="append", metavar="NAME",
                        help="only this design, with the baseline (repeatable; a clairvoyant bound runs only where "
                             "it is named, so the others get no achieved fraction)")


def add_executor_option(parser: argparse.ArgumentParser) -> None:
    """``--executor``: the commands that run batches (mrcontrol.execution.executor_from)."""
    parser.add_argument("--executor", default="local", metavar="SPEC",
                        help="where the runs go: local (a pool of --workers processes, the default), serial "
                             "(this process), dask (a local Dask cluster of --workers processes) or "
                             "dask=ADDRESS (a Dask scheduler, e.g. dask=tcp://host:8786; docs/scaling.md)")


def compile_choice(args) -> bool | None:
    """``False`` where ``--no-compile`` was given, else ``None`` (the design file's choice or the default)."""
    return False if getattr(args, "no_compile", False) else None


def print_warnings(results) -> None:
    """The warnings of a :meth:`~mrcontrol.designs.Study.evaluate` result (an
    :class:`~mrcontrol.results.Evaluation`), one line each on standard error."""
    for warning in results.warnings():
        print(f"mrcontrol: warning: {warning}", file=sys.stderr)


def print_json(data) -> None:
    """Print ``data`` as indented JSON on standard output."""
    json.dump(data, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


class _Terminated(BaseException):
    """SIGTERM, raised where the main thread is, so that the workers and temporary files go."""


def _terminate(signum, frame):
    raise _Terminated


class _SaidWarnings:
    """A ``warnings.showwarning`` that says a :class:`~mrcontrol.sanity.SanityWarning` as one line,
    ``mrcontrol COMMAND: warning: ...``, and hands every other warning to the one it replaced."""

    def __init__(self, command: str, previous):
        self.command, self.previous = command, previous

    def __call__(self, message, category, filename, lineno, file=None, line=None):
        from ..sanity import SanityWarning

        if issubclass(category, SanityWarning):
            print(f"mrcontrol {self.command}: warning: {message}", file=sys.stderr, flush=True)
        else:
            self.previous(message, category, filename, lineno, file, line)


def _disk_full(error: OSError) -> str | None:
    """The one line of an ``OSError`` of a disk that cannot take more (full, over quota, read-only) that
    no writer turned into a :class:`~mrcontrol.errors.UserError` itself, else None."""
    if error.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EROFS):
        return None
    where = error.filename or "a file"
    return f"{where}: cannot be written ({error.strerror or error})"


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (130 after Ctrl-C, 143 after SIGTERM)."""
    args = build_parser().parse_args(argv)
    handled = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if handled else None
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _SaidWarnings(args.command, warnings.showwarning)
            return args.run(args) or 0
    except UserError as error:
        message = flag_message(error, args.command_parsers.get(args.command))
        print(f"mrcontrol {args.command}: error: {message}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except OSError as error:   # a full disk met where no writer said it (the writers of fileio say it themselves)
        line = _disk_full(error)
        if line is None:
            raise
        print(f"mrcontrol {args.command}: error: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mrcontrol {args.command}: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print(f"mrcontrol {args.command}: interrupted (terminated)", file=sys.stderr)
        return 143
    finally:
        if handled:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
