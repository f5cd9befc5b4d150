"""SIGTERM as an interrupt: a cluster's pre-emption stops a run the way Ctrl-C does, and
the exit code tells them apart (130 for SIGINT, 143 for SIGTERM)."""
from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM (a cluster's pre-emption): stops the run like Ctrl-C, told apart by its exit code."""


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Let SIGTERM stop the run like Ctrl-C does."""

    def interrupt(signum, frame):
        raise Terminated

    try:
        previous = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
