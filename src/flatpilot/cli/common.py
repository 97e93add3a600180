"""What every ``flatpilot`` subcommand shares: exit codes, the error map, option types, shared options.

Exit codes (also in the README):

====  =========================================================================================
0     success
1     the mission failed (no path, collision, divergence, missed goal, no team plan)
2     bad input: a wrong option, scenario key or file (missing, a folder, unreadable, not UTF-8),
      an output folder flatpilot may not write, a memory estimate above the limit
130   interrupted (Ctrl-C)
3     a bug in flatpilot (one line; ``FLATPILOT_DEBUG=1`` shows the traceback)
====  =========================================================================================

Examples
--------
>>> import argparse, contextlib, sys
>>> from flatpilot.errors import InvalidInput
>>> def broken(args):
...     raise InvalidInput("[mission] goal: missing")
>>> with contextlib.redirect_stderr(sys.stdout):
...     guarded(broken, argparse.Namespace(), "flatpilot fly")
flatpilot fly: error: [mission] goal: missing
2
>>> exit_code_of(KeyboardInterrupt())
130
"""

from __future__ import annotations

import argparse
import math
import os
import sys

__all__ = ["EXIT_OK", "EXIT_MISSION_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_BUG",
           "exit_code_of", "guarded", "add_shared_options", "non_negative_int", "positive_int",
           "positive_float", "non_negative_float", "memory_size"]

EXIT_OK, EXIT_MISSION_FAILED, EXIT_BAD_INPUT, EXIT_BUG, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def exit_code_of(exc: BaseException) -> int:
    """The exit code of an exception that ended a subcommand (see the module docstring).

    Parameters
    ----------
    exc : BaseException
    """
    from flatpilot.errors import FlatpilotError, InfeasibleProblem, SolverError

    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(exc, (InfeasibleProblem, SolverError)):
        return EXIT_MISSION_FAILED
    if isinstance(exc, (FlatpilotError, OSError, MemoryError)):
        return EXIT_BAD_INPUT
    return EXIT_BUG


def _message(exc: BaseException) -> str:
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"error: {where}{exc.strerror or exc}"
    if isinstance(exc, MemoryError):
        return ("error: out of memory; lower the resolution or raise [simulation] dt "
                "(the estimate check is FLATPILOT_MEMORY_LIMIT / --memory-limit)")
    return {EXIT_MISSION_FAILED: "mission failed: ", EXIT_BAD_INPUT: "error: "}.get(exit_code_of(exc), "") + str(exc)


def guarded(handler, args, prog: str = "flatpilot") -> int:
    """Run ``handler(args)`` and turn what it raises into one line on stderr and an exit code.

    Parameters
    ----------
    handler : callable
        Takes the parsed arguments, returns an exit code.
    args : argparse.Namespace
    prog : str
        Prefix of the message (``flatpilot``, ``flatpilot tune``, ...).

    Returns
    -------
    int
        The handler's code, or :func:`exit_code_of` the exception.
    """
    try:
        return handler(args)
    except Exception as exc:
        code = exit_code_of(exc)
        if code == EXIT_BUG:
            if os.environ.get("FLATPILOT_DEBUG"):
                raise
            print(f"{prog}: internal error (a bug in flatpilot, please report it): {type(exc).__name__}: {exc} "
                  f"(set FLATPILOT_DEBUG=1 for the traceback)", file=sys.stderr)
        else:
            print(f"{prog}: {_message(exc)}", file=sys.stderr)
        return code
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _number_type(kind, test, wanted):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {wanted}, got {text!r}") from None
        if not (math.isfinite(value) and test(value)):
            raise argparse.ArgumentTypeError(f"expected {wanted}, got {text!r}")
        return value

    parse.__name__ = wanted
    parse.__doc__ = (f"Parse an option value as {wanted} (argparse ``type=``); ArgumentTypeError otherwise.\n\n"
                     "Parameters\n----------\ntext : str\n    The option's value as typed.\n")
    return parse


#: argparse ``type=`` parsers with messages naming what is expected.
non_negative_int = _number_type(int, lambda v: v >= 0, "a non-negative integer")
positive_int = _number_type(int, lambda v: v > 0, "a positive integer")
positive_float = _number_type(float, lambda v: v > 0, "a positive number")
non_negative_float = _number_type(float, lambda v: v >= 0, "a non-negative number")


def memory_size(text: str) -> int:
    """Parse a memory size such as ``8GiB``, ``512MB``, ``0.5GiB`` or plain bytes (argparse type).

    Parameters
    ----------
    text : str
    """
    from flatpilot.scenario.memory import parse_memory_size

    try:
        return parse_memory_size(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


_SHARED = {
    "--seed": dict(type=non_negative_int, metavar="S", help="seed of every random draw (overrides the scenario's)"),
    "--out": dict(metavar="DIR", help="output folder; flatpilot only writes into folders it created"),
    "--quiet": dict(action="store_true", help="print nothing but errors"),
    "--json": dict(action="store_true", help="print a machine-readable summary on stdout"),
    "--memory-limit": dict(type=memory_size, metavar="SIZE",
                           help="refuse work estimated above SIZE (e.g. 8GiB; default: half the physical memory)"),
}


def add_shared_options(parser: argparse.ArgumentParser, suppress: bool = True) -> None:
    """Add ``--seed``, ``--out``, ``--quiet``, ``--json`` and ``--memory-limit`` where not defined yet.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    suppress : bool
        Leave an option absent from the namespace when not given (for subcommand parsers, so
        a value given before the subcommand is kept).
    """
    for flag, kwargs in _SHARED.items():
        default = argparse.SUPPRESS if suppress else (False if kwargs.get("action") == "store_true" else None)
        try:
            parser.add_argument(flag, default=default, **kwargs)
        except argparse.ArgumentError:  # a parent parser already defines it
            pass
