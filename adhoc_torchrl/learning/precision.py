"""The planner's copies of the learned models, computing in a lower precision.

A search runs the learned networks on millions of states per decision; in
bfloat16 their matrix products take about half the time on CPUs with
avx512_bf16 (and on GPUs), while training keeps its float32 weights. A
``PlannerCopy`` holds a copy of a model whose networks compute in ``dtype``
(inputs cast in, outputs cast back to float32, so the softmax and sampling
stay in float32; on CPU through oneDNN's fused linear+ReLU) and follows the model: whenever any of the source's
parameters changed in place since the last call (an optimiser step, a loaded
checkpoint: both bump the tensors' version counters), the copy takes its
weights again before answering.
"""
from __future__ import annotations

import copy
import warnings
from typing import Callable

import torch
from torch import nn

from adhoc_torchrl.machine import native_bf16

PRECISIONS = {"fp32": torch.float32, "bf16": torch.bfloat16}


def onednn_linear_pointwise() -> Callable | None:
    """oneDNN's fused linear(+ReLU) op, the one inductor emits on CPU, or None where this
    torch build has none. In bf16 it is about 2x faster than ``nn.Linear`` then ``ReLU``
    (ReLU alone costs as much as the product there). It is a private op: a build may
    lack it, and a CPU without bf16 support (AVX2 only) refuses it at the first call."""
    if not torch.backends.mkldnn.is_available():
        return None
    try:
        return torch.ops.mkldnn._linear_pointwise
    except (AttributeError, RuntimeError):
        return None


def padded_rows(rows: int) -> int:
    """``rows`` rounded up to one of four sizes per power of two (at least 64).

    oneDNN builds a kernel for every new bf16 matrix shape, which costs more than
    the product itself at these sizes, and a search's batches shrink and grow
    without end; padding keeps the shapes to a few dozen, at most 25% wasted rows.
    """
    if rows <= 64:
        return 64
    quantum = 1 << (rows.bit_length() - 3)
    return -(-rows // quantum) * quantum


class LowPrecisionMLP(nn.Module):
    """``networks.mlp``'s network (linear layers with ReLU between them) computing in
    ``dtype``: float32 in, float32 out. Its parameters are those of ``net``'s linear
    layers, in the same order."""

    def __init__(self, net: nn.Sequential, dtype: torch.dtype):
        super().__init__()
        self.layers = nn.ModuleList(m.to(dtype) for m in net if isinstance(m, nn.Linear))
        self.dtype = dtype
        # looked up once: the planner calls forward millions of times
        self.fused = onednn_linear_pointwise() if dtype == torch.bfloat16 else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.device.type != "cpu":
            return self._layers(x.to(self.dtype)).float()
        leading, rows = x.shape[:-1], x[..., 0].numel()
        flat = x.reshape(rows, x.shape[-1]).to(self.dtype)  # [M, F]
        flat = torch.nn.functional.pad(flat, (0, 0, 0, padded_rows(rows) - rows))  # [M', F]
        return self._layers(flat)[:rows].float().view(*leading, -1)

    def _layers(self, x: torch.Tensor) -> torch.Tensor:
        """The layers on ``x``: through oneDNN's fused op on CPU while it works, else (no
        such op, or it failed once) through public torch, which computes the same
        products to bf16 rounding."""
        if self.fused is not None and x.device.type == "cpu":
            try:
                return self._fused_layers(x)
            except RuntimeError as error:
                reason = str(error).splitlines()[0] if str(error) else type(error).__name__
                warnings.warn(f"oneDNN's fused linear is unavailable here ({reason}); "
                              "the planner's bf16 networks use torch's linear", RuntimeWarning, stacklevel=2)
                self.fused = None
        return self._public_layers(x)

    def _fused_layers(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            x = self.fused(x, layer.weight, layer.bias, "none" if i == last else "relu", [], "")
        return x

    def _public_layers(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            x = layer(x) if i == last else torch.relu_(layer(x))
        return x


class PlannerCopy:
    """A lower-precision copy of ``model`` (a ``TeammateModel`` or a world model) that
    follows its weights; it samples as the model does (the methods the planner calls)."""

    def __init__(self, model: nn.Module, dtype: torch.dtype):
        self.source = model
        self.copy = copy.deepcopy(model).requires_grad_(False)
        # every network (``networks.mlp``: the model's, its capture head's, each slot's) computes in dtype
        for module in list(self.copy.modules()):
            for name, child in list(module.named_children()):
                if isinstance(child, nn.Sequential) and all(isinstance(m, (nn.Linear, nn.ReLU)) for m in child):
                    setattr(module, name, LowPrecisionMLP(child, dtype))
        self._pairs = list(zip(model.parameters(), self.copy.parameters()))
        self._versions: tuple[int, ...] | None = None

    def current(self) -> nn.Module:
        """The copy, its weights those of the source now."""
        versions = tuple(p._version for p, _ in self._pairs)
        if versions != self._versions:
            with torch.no_grad():
                for source, target in self._pairs:
                    target.copy_(source)
            self._versions = versions
        return self.copy

    def sample_actions(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        return self.current().sample_actions(positions, generator)

    def sample_as_team(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        return self.current().sample_as_team(positions, generator)

    def sample_next(
        self, positions: torch.Tensor, joint_action: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        return self.current().sample_next(positions, joint_action, generator)


def computing_module(model: nn.Module | PlannerCopy) -> nn.Module:
    """The module a planner's model computes with: a ``PlannerCopy``'s copy (its weights
    the source's now), else the model itself."""
    return model.current() if isinstance(model, PlannerCopy) else model


def resolved_precision(precision: str, device: torch.device | str = "cpu") -> str:
    """``planner.precision`` as the planner runs it: ``auto`` is bf16 where ``device``
    computes bf16 natively (``machine.native_bf16``), else fp32; fp32 and bf16 are themselves."""
    if precision == "auto":
        return "bf16" if native_bf16(device) else "fp32"
    if precision not in PRECISIONS:
        raise ValueError(f"precision={precision!r} is invalid: choose one of auto, {', '.join(PRECISIONS)}")
    return precision


def planner_models(precision: str, *models: nn.Module) -> tuple:
    """The models as the planner runs them: themselves in fp32, else a ``PlannerCopy``
    of each in ``precision`` (both sample through the same methods); ``precision`` is
    resolved already (``resolved_precision``)."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision={precision!r} is invalid: choose one of {', '.join(PRECISIONS)}")
    if precision == "fp32":
        return models
    return tuple(PlannerCopy(model, PRECISIONS[precision]) for model in models)
