"""Every process a test starts dies with the test process, also when that one is killed
with -9: each command list is started through :func:`runtime.process.guarded`, which
sets ``PR_SET_PDEATHSIG`` (SIGTERM: it still shuts down cleanly, and the commands' own
parent watch ends it if that hangs) after exec, not in a ``preexec_fn`` (Python run
between fork and exec in a threaded test process hung children there)."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator

import pytest

from runtime.process import guarded


@pytest.fixture(scope="session", autouse=True)
def _children_die_with_the_tests() -> Iterator[None]:
    start = subprocess.Popen.__init__

    def init(self, args, *rest, **kwargs) -> None:
        # A caller that names a preexec_fn (even None: a watcher that must outlive the
        # tests) or a shell or executable is left as it asked.
        plain = not kwargs.get("shell") and not {"executable", "preexec_fn"} & kwargs.keys()
        if plain and isinstance(args, list | tuple):
            args = guarded([os.fspath(a) for a in args])
        start(self, args, *rest, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(subprocess.Popen, "__init__", init)
        yield
