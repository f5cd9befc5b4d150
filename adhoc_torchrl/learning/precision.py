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

import torch
from torch import nn

PRECISIONS = {"fp32": torch.float32, "bf16": torch.bfloat16}


def _fused_linear_available(dtype: torch.dtype) -> bool:
    """oneDNN's fused linear(+ReLU) kernel, the one inductor emits on CPU: in bf16 it is
    about 2x faster than ``nn.Linear`` then ``ReLU`` (ReLU alone costs as much as the
    product there)."""
    return dtype == torch.bfloat16 and torch.backends.mkldnn.is_available() and hasattr(torch.ops.mkldnn, "_linear_pointwise")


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
        self.fused_on_cpu = _fused_linear_available(dtype)  # decided once: the planner calls forward millions of times

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.device.type != "cpu":
            return self._layers(x.to(self.dtype)).float()
        leading, rows = x.shape[:-1], x[..., 0].numel()
        flat = x.reshape(rows, x.shape[-1]).to(self.dtype)  # [M, F]
        flat = torch.nn.functional.pad(flat, (0, 0, 0, padded_rows(rows) - rows))  # [M', F]
        return self._layers(flat)[:rows].float().view(*leading, -1)

    def _layers(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.layers) - 1
        if self.fused_on_cpu and x.device.type == "cpu":
            fused = torch.ops.mkldnn._linear_pointwise
            for i, layer in enumerate(self.layers):
                x = fused(x, layer.weight, layer.bias, "none" if i == last else "relu", [], "")
            return x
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


def planner_models(precision: str, *models: nn.Module) -> tuple:
    """The models as the planner runs them: themselves in fp32, else a ``PlannerCopy``
    of each in ``precision`` (both sample through the same methods)."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision={precision!r} is invalid: choose one of {', '.join(PRECISIONS)}")
    if precision == "fp32":
        return models
    return tuple(PlannerCopy(model, PRECISIONS[precision]) for model in models)
