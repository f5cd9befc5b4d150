"""SIGTERM as an interrupt: a cluster's pre-emption stops a run the way Ctrl-C does, and
the exit code tells them apart (130 for SIGINT, 143 for SIGTERM). Ctrl-C is held while the
command line loads, and an interrupt that a library's clean-up turned into an error of its
own is still an interrupt."""
from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM (a cluster's pre-emption): stops the run like Ctrl-C, told apart by its exit code."""


_held = {"armed": False, "pressed": False}


def _note_interrupt(signum, frame) -> None:
    _held["pressed"] = True


def hold_interrupt() -> None:
    """Hold Ctrl-C until ``release_interrupt``: interrupted mid-import, a library can be left
    half-loaded and fail later with an error of its own (numpy: an endless recursion), and
    Hydra's config reader with a traceback. Left alone where Ctrl-C is ignored or held."""
    if _held["armed"] or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return
    _held.update(armed=True, pressed=False)
    signal.signal(signal.SIGINT, _note_interrupt)


def interrupt_if_pressed() -> None:
    """Stop now if Ctrl-C was pressed while held (it stays held otherwise)."""
    if _held["armed"] and _held["pressed"]:
        release_interrupt()


def release_interrupt() -> None:
    """Give Ctrl-C back its usual effect; one pressed while held stops the program now."""
    if not _held["armed"]:
        return
    _held["armed"] = False
    signal.signal(signal.SIGINT, signal.default_int_handler)
    if _held["pressed"]:
        raise KeyboardInterrupt


def interrupt_behind(error: BaseException | None) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) behind ``error``, if any: code interrupted mid-way can fail in
    its own clean-up (Hydra's config reader: an unbound local) with the interrupt as context."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None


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
