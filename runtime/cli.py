"""How every command ends: one error line on stderr and one exit code per kind of end.

``0`` done; ``1`` the work failed (a pool lost, workers that would not start, a file
that could not be written); ``2`` bad input (a flag, a file, a value: the line names
it); ``130`` interrupted; ``141`` (as a shell tool killed by SIGPIPE) the reader of
stdout went away, as ``| head`` does: no traceback. stdout stays for data.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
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
