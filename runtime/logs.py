"""One logging set-up for every dualsim command: stderr, timestamped, the role named.

stdout stays free for data (``--json``); PyBullet and libqi print there too.
"""

from __future__ import annotations

import logging
import os
import sys
from typing import NoReturn


def setup_logging(role: str, verbose: bool = False) -> logging.Logger:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format=f"%(asctime)s {role} %(levelname)s %(message)s",
        datefmt="%H:%M:%S",
    )
    return logging.getLogger(role)


def exit_now(code: int) -> NoReturn:
    """End at once once everything is closed: libqi's threads outlive their Python
    objects, and the interpreter's teardown now and then aborts or hangs on them."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
