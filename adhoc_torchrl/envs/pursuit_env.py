"""``PursuitEnv``: the pursuit world as a batched, stateless TorchRL ``EnvBase``."""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from adhoc_torchrl.envs.rules import NUM_ENTITIES, NUM_PREDATORS, check_size, sample_start_positions, transition
from adhoc_torchrl.envs.torus import NUM_MOVES


class PursuitEnv(EnvBase):
    """Batched, stateless pursuit on an ``size`` x ``size`` torus.

    Every tensordict carries the whole state (``positions`` and ``step_count``),
    so one env steps any batch of states it is handed. Actions are the joint
    action of the four predators at ``("agents", "action")`` ([B, 4], TorchRL's
    multi-agent layout); the reward is shared: -1 per step, 0 on capture.
    ``reset(td, set_state=True)`` starts from the ``positions`` in ``td``.
    """

    batch_locked = False
    _supports_set_state = True

    def __init__(
        self,
        size: int = 5,
        batch_size: int | torch.Size | tuple = 1,
        max_steps: int = 500,
        prey_can_stay: bool = True,
        device: torch.device | str = "cpu",
        seed: int | None = None,
    ):
        if isinstance(batch_size, int):
            batch_size = (batch_size,)
        super().__init__(device=device, batch_size=torch.Size(batch_size))
        if len(self.batch_size) != 1:
            raise ValueError(f"batch_size {tuple(self.batch_size)} is invalid: must be one-dimensional")
        if max_steps < 1:
            raise ValueError(f"max_steps={max_steps} is invalid: must be >= 1")
        self.size = check_size(size)
        self.max_steps = int(max_steps)
        self.prey_can_stay = bool(prey_can_stay)
        self._make_specs()
        self.set_seed(seed if seed is not None else int(torch.empty((), dtype=torch.int64).random_()))

    def _make_specs(self) -> None:
        shape = self.batch_size
        self.observation_spec = Composite(
            positions=Bounded(0, self.size - 1, (*shape, NUM_ENTITIES, 2), dtype=torch.long, device=self.device),
            step_count=Bounded(0, self.max_steps, (*shape, 1), dtype=torch.long, device=self.device),
            shape=shape,
        )
        self.state_spec = self.observation_spec.clone()
        self.action_spec = Composite(
            agents=Composite(
                action=Categorical(NUM_MOVES, (*shape, NUM_PREDATORS), dtype=torch.long, device=self.device),
                shape=(*shape, NUM_PREDATORS),
            ),
            shape=shape,
        )
        self.reward_spec = Unbounded((*shape, 1), device=self.device)
        self.done_spec = Composite(
            done=Categorical(2, (*shape, 1), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, (*shape, 1), dtype=torch.bool, device=self.device),
            truncated=Categorical(2, (*shape, 1), dtype=torch.bool, device=self.device),
            shape=shape,
        )

    def _set_seed(self, seed: int | None) -> None:
        self.rng = torch.Generator(device=self.device)
        self.rng.manual_seed(int(seed))

    def _reset(self, tensordict: TensorDictBase | None, **kwargs) -> TensorDictBase:
        """Fresh random starts; ``set_state=True`` starts from the given ``positions``
        (and ``step_count``, if given: an episode carried on where it was left).

        Under a partial reset (``"_reset"`` in ``tensordict``) only the flagged
        worlds get new starts; the others keep the state they were handed.
        """
        batch_size = tensordict.batch_size if tensordict is not None and tensordict.batch_dims else self.batch_size
        given = tensordict.get("positions", None) if tensordict is not None else None
        partial = tensordict.get("_reset", None) if tensordict is not None else None
        if kwargs.get("set_state") and given is not None and partial is None:
            positions = given.to(self.device, torch.long)
            if (positions < 0).any() or (positions >= self.size).any():
                raise ValueError(f"start positions must lie in [0, {self.size}) on this {self.size}x{self.size} world")
        else:
            positions = sample_start_positions(batch_size[0], self.size, self.rng, self.device)
        step_count = torch.zeros((*batch_size, 1), dtype=torch.long, device=self.device)
        if kwargs.get("set_state") and given is not None and partial is None and "step_count" in tensordict.keys():
            step_count = tensordict.get("step_count").to(self.device, torch.long).reshape(step_count.shape)
        if partial is not None and given is not None:
            keep = ~partial.view(-1)
            positions = torch.where(keep.view(-1, 1, 1), given.to(self.device), positions)
            step_count = torch.where(keep.view(-1, 1), tensordict.get("step_count"), step_count)
        return TensorDict(positions=positions, step_count=step_count, batch_size=batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        positions = tensordict.get("positions")
        actions = tensordict.get(("agents", "action"))
        next_positions, capture = transition(positions, actions, self.size, self.rng, self.prey_can_stay)
        step_count = tensordict.get("step_count") + 1
        terminated = capture.unsqueeze(-1)
        truncated = (step_count >= self.max_steps) & ~terminated
        return TensorDict(
            positions=next_positions,
            step_count=step_count,
            reward=terminated.float() - 1.0,
            done=terminated | truncated,
            terminated=terminated,
            truncated=truncated,
            batch_size=tensordict.batch_size,
            device=self.device,
        )
