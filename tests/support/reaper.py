"""Every process a test starts dies with the test process, also when that one is killed
with -9: each child gets ``PR_SET_PDEATHSIG`` (SIGTERM: it still shuts down cleanly, and
the commands' own parent watch ends it if that hangs)."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator

import pytest

from runtime.process import die_with_parent


@pytest.fixture(scope="session", autouse=True)
def _children_die_with_the_tests() -> Iterator[None]:
    start = subprocess.Popen.__init__

    def init(self, *args, **kwargs) -> None:
        kwargs.setdefault("preexec_fn", die_with_parent)
        start(self, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(subprocess.Popen, "__init__", init)
        yield
