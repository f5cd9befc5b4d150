"""Saving and loading the learned models (and their optimiser) with metadata.

A checkpoint records, per model, its kind, world size and parameter shapes,
so that loading into a model it does not fit fails with one clear line
(``CheckpointError``) instead of a long state-dict traceback.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import torch
from torch import nn

FORMAT = "adhoc_torchrl.models"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint that is missing, unreadable, or does not fit the models it is loaded into."""


def _describe(module: nn.Module) -> dict[str, Any]:
    return {
        "kind": getattr(module, "kind", type(module).__name__),
        "size": getattr(module, "size", None),
        "shapes": {name: list(tensor.shape) for name, tensor in module.state_dict().items()},
    }


def save_checkpoint(
    path: str | os.PathLike,
    models: Mapping[str, nn.Module],
    optimizer: torch.optim.Optimizer | None = None,
    extra: Mapping[str, Any] | None = None,
) -> None:
    """Write ``models`` (by name), optionally ``optimizer``, and ``extra`` metadata to ``path``."""
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "meta": {name: _describe(module) for name, module in models.items()},
        "models": {name: module.state_dict() for name, module in models.items()},
        "optimizer": optimizer.state_dict() if optimizer is not None else None,
        "extra": dict(extra or {}),
    }
    torch.save(payload, os.fspath(path))


def _read(path: str) -> dict[str, Any]:
    if not os.path.isfile(path):
        raise CheckpointError(f"checkpoint {path!r} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for damaged files
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CheckpointError(f"checkpoint {path!r} is corrupt or truncated: {reason}") from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path!r} is not an {FORMAT} checkpoint")
    if payload.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path!r} has version {payload.get('version')!r}: this code reads {VERSION}")
    return payload


def _check_fits(path: str, name: str, saved: dict[str, Any], module: nn.Module) -> None:
    wanted = _describe(module)
    if saved["kind"] != wanted["kind"]:
        raise CheckpointError(f"checkpoint {path!r}: {name} is a {saved['kind']!r} model, expected {wanted['kind']!r}")
    if saved["size"] != wanted["size"]:
        raise CheckpointError(
            f"checkpoint {path!r}: {name} is for world size {saved['size']}, the model is for size {wanted['size']}"
        )
    extra = [key for key in saved["shapes"] if key not in wanted["shapes"]]
    for key in [*wanted["shapes"], *extra]:  # the model's order: the first mismatch is named
        have, want = saved["shapes"].get(key), wanted["shapes"].get(key)
        if have != want:
            raise CheckpointError(f"checkpoint {path!r}: {name}.{key} has shape {have}, the model expects {want}")


def load_checkpoint(
    path: str | os.PathLike,
    models: Mapping[str, nn.Module],
    optimizer: torch.optim.Optimizer | None = None,
) -> dict[str, Any]:
    """Load ``models`` (and ``optimizer``) in place from ``path``; returns the ``extra`` metadata.

    Nothing is modified unless every model fits.
    """
    path = os.fspath(path)
    payload = _read(path)
    for name, module in models.items():
        if name not in payload["meta"]:
            raise CheckpointError(f"checkpoint {path!r} holds no model {name!r}: it holds {sorted(payload['meta'])}")
        _check_fits(path, name, payload["meta"][name], module)
    if optimizer is not None and payload["optimizer"] is None:
        raise CheckpointError(f"checkpoint {path!r} holds no optimiser state")
    if optimizer is not None:
        try:  # checks before it changes anything
            optimizer.load_state_dict(payload["optimizer"])
        except (ValueError, KeyError) as exc:
            raise CheckpointError(f"checkpoint {path!r}: optimiser state does not fit: {exc}") from exc
    for name, module in models.items():
        module.load_state_dict(payload["models"][name])
    return payload["extra"]
