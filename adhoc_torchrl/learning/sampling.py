"""Drawing from the models' distributions: a softmax and an inverse-CDF categorical
draw, both cheaper than torch's own for the many tiny distributions the planner samples."""
from __future__ import annotations

import torch


def softmax(logits: torch.Tensor) -> torch.Tensor:
    """Softmax over the last dim; written out because ``Tensor.softmax`` over a last
    dim of 4 or 5 is ~3x slower on CPU, and the planner calls this every simulated step."""
    weights = (logits - logits.amax(-1, keepdim=True)).exp()
    return weights / weights.sum(-1, keepdim=True)


def sample_categorical(
    probs: torch.Tensor, generator: torch.Generator | None = None, draws: int | None = None
) -> torch.Tensor:
    """One draw per row of ``probs[..., K]`` by inverting the CDF: -> [...] long,
    or ``draws`` independent ones: -> [draws, ...].

    Cheaper than ``torch.multinomial`` for many small distributions.
    """
    leading = () if draws is None else (draws,)
    u = torch.rand((*leading, *probs.shape[:-1], 1), generator=generator, device=probs.device, dtype=probs.dtype)
    return (probs.cumsum(-1) < u).sum(-1).clamp_max(probs.shape[-1] - 1)
