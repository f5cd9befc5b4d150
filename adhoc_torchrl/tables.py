"""Constant tables shared by every part of a run: built once per process and key."""
from __future__ import annotations

from functools import lru_cache, wraps
from typing import Callable, TypeVar

import torch

T = TypeVar("T")


def cached_table(build: Callable[..., T]) -> Callable[..., T]:
    """``functools.lru_cache`` for a function that builds constant tensors from hashable
    keys (a size, a device), with inference mode off while it builds. A table is shared by
    the whole process, and the first to ask for it may be a search or an evaluation inside
    ``torch.inference_mode``: built there, it would be an inference tensor, which the
    training that follows may neither update in place (``ThesisPathTable`` fills itself as
    lookups need it) nor save for backward."""

    @lru_cache(maxsize=None)
    @wraps(build)
    def cached(*args, **kwargs):
        with torch.inference_mode(False):
            return build(*args, **kwargs)

    return cached
