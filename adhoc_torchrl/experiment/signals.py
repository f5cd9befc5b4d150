"""Ctrl-C and SIGTERM: a cluster's pre-emption stops a run the way Ctrl-C does, and the exit
code tells them apart (130 for SIGINT, 143 for SIGTERM). Ctrl-C is held while the command
line loads, and an interrupt that a library's clean-up turned into an error of its own is
still an interrupt."""
from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM (a cluster's pre-emption): stops the run like Ctrl-C, told apart by its exit code."""


def hold_interrupt() -> None:
    """Hold Ctrl-C (block SIGINT) until ``release_interrupt``: interrupted mid-import, a library
    can be left half-loaded and fail later with an error of its own (numpy: an endless
    recursion), and Hydra's config reader with a traceback. Threads started meanwhile inherit
    the hold, so the signal waits for this one; so would a process: release before starting one."""
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def release_interrupt() -> None:
    """Give Ctrl-C back its usual effect; one pressed while held is delivered now, and raises
    ``KeyboardInterrupt`` here."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def interrupt_behind(error: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) that is ``error`` or lies behind it, if any: code interrupted
    mid-way can fail in its own clean-up (Hydra's config reader: an unbound local)."""
    seen: set[int] = set()
    while error is not None and id(error) not in seen and not isinstance(error, KeyboardInterrupt):
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return error if isinstance(error, KeyboardInterrupt) else None


def reraise_interrupt(error: BaseException) -> None:
    """Raise the interrupt behind ``error``, if any (at a broad ``except``)."""
    interrupt = interrupt_behind(error)
    if interrupt is not None:
        raise interrupt from None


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
