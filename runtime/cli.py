"""How every command ends: one error line on stderr and one exit code per kind of end.

``0`` done; ``1`` the work failed (a pool lost, workers that would not start, a file
that could not be written); ``2`` bad input (a flag, a file, a value: the line names
it); ``130`` interrupted; ``141`` (as a shell tool killed by SIGPIPE) the reader of
stdout went away, as ``| head`` does: no traceback. stdout stays for data.

A flag a command no longer takes is refused the same way on every command
(:func:`renamed`, :func:`dropped`, :func:`was_positional`): exit 2 and one line naming
what to use instead; ``docs/reference/flags.md`` lists every flag and every old spelling.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from enum import IntEnum

from models.errors import InputError


class ExitCode(IntEnum):
    OK = 0
    FAILED = 1
    BAD_INPUT = 2
    INTERRUPTED = 130
    OUTPUT_CLOSED = 141


def fail(prog: str, message: str, code: ExitCode = ExitCode.FAILED) -> int:
    """Say what went wrong, as every command says it, and give the code to exit with."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    return code


def run_command(
    prog: str,
    body: Callable[[], int],
    failures: tuple[type[Exception], ...] = (),
) -> int:
    """Run a command's body: bad input and the listed ``failures`` become one error line
    and their exit code; anything else is a bug and keeps its traceback."""
    try:
        return body()
    except InputError as exc:
        return fail(prog, str(exc), ExitCode.BAD_INPUT)
    except failures as exc:
        return fail(prog, str(exc), ExitCode.FAILED)
    except KeyboardInterrupt:
        return ExitCode.INTERRUPTED
    except BrokenPipeError:
        # What is still buffered for stdout would fail again at exit: send it nowhere.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return ExitCode.OUTPUT_CLOSED


class Refused(argparse.Action):
    """A flag a command no longer takes (renamed, or dropped as unused): hidden from
    ``--help``, and refused where it stands with a line that names what to use instead,
    exit 2, as argparse refuses any bad flag. Never silently accepted."""

    def __init__(
        self, option_strings: list[str], dest: str, *, message: str, old: str = "", **_: object
    ) -> None:
        super().__init__(option_strings, dest=argparse.SUPPRESS, nargs="?", help=argparse.SUPPRESS)
        #: What is refused: the option (its first spelling), or the positional's name.
        self.old = old or option_strings[0]
        self.message = message

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        if option_string is None and values in (None, []):
            return  # a positional left out: nothing was said the old way
        parser.error(self.message)


def renamed(parser: argparse.ArgumentParser, old: str, new: str, note: str = "") -> None:
    """Refuse ``old`` on ``parser``: "OLD is now NEW" (then ``note``, e.g. where the other
    meaning it once had went)."""
    said = f"{old} is now {new}" + (f"; {note}" if note else "")
    parser.add_argument(old, action=Refused, message=said)


def dropped(parser: argparse.ArgumentParser, olds: Sequence[str], why: str) -> None:
    """Refuse flags ``parser`` once took but never used: "OLD: not taken here (WHY)"."""
    for old in olds:
        parser.add_argument(old, action=Refused, message=f"{old}: not taken here ({why})")


def was_positional(parser: argparse.ArgumentParser, name: str, new: str) -> None:
    """Refuse the positional ``name`` that is now the option ``new`` (a hidden optional
    positional: so add it after the command's own positionals)."""
    parser.add_argument(
        f"_old_{name}",
        action=Refused,
        old=name,
        message=f"the {name} is now {new} (not a positional)",
    )
