"""The ad hoc agents, as TorchRL policies that write predator 0's ``"action"``.

``AGENTS`` maps each ``agent=`` name to a builder ``(cfg, env) -> policy``.
"""
from __future__ import annotations

from typing import Callable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.adhoc_env import AdHocEnv
from adhoc_torchrl.teams import TeamPolicy
from adhoc_torchrl.torus import NUM_MOVES


class RandomAgent(TensorDictModuleBase):
    """Uniform over the four moves, from its own generator."""

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, generator: torch.Generator):
        super().__init__()
        self.generator = generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        batch = tensordict.batch_size
        return tensordict.set("action", torch.randint(NUM_MOVES, batch, generator=self.generator, device=tensordict.device))


class HandCodedAgent(TensorDictModuleBase):
    """Plays the team's own rule in the ad hoc slot: the all-hand-coded team baseline."""

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, team: TeamPolicy, size: int, generator: torch.Generator):
        super().__init__()
        self.team, self.size, self.generator = team, size, generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = self.team(tensordict["positions"], self.size, self.generator)
        return tensordict.set("action", actions[:, 0])


def _agent_generator(cfg, env: AdHocEnv) -> torch.Generator:
    # The agent's randomness is its own stream, split from the run seed.
    return torch.Generator(device=env.device).manual_seed(int(cfg.seed) * 1_000_003 + 17)


AgentBuilder = Callable[..., TensorDictModuleBase]

AGENTS: dict[str, AgentBuilder] = {
    "random": lambda cfg, env: RandomAgent(_agent_generator(cfg, env)),
    "handcoded": lambda cfg, env: HandCodedAgent(env.team, env.size, _agent_generator(cfg, env)),
}


def make_agent(cfg, env: AdHocEnv) -> TensorDictModuleBase:
    name = cfg.agent.name
    if name not in AGENTS:
        raise ValueError(f"agent={name!r} is unknown: choose one of {', '.join(AGENTS)}")
    return AGENTS[name](cfg, env)
