"""SIGTERM as Ctrl-C: a ``kill`` stops a command the way an interrupt does.

Inside :func:`sigterm_interrupts`, SIGTERM raises KeyboardInterrupt in the main thread, so the
code that cleans up after Ctrl-C (partial folders removed, results brought up to date, locks
released) runs for both.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


@contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt while the block runs. Only the main thread may set
    handlers; elsewhere SIGTERM keeps its own."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
