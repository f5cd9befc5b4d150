"""The ad hoc agents: what the protocol drives in predator 0's slot.

An ``AdHocAgent`` has a ``policy`` (greedy: used for evaluation), an ``explore``
policy (used in training episodes) and ``learn``, called after each training
episode. ``AGENTS`` maps each ``agent=`` name to a builder ``(cfg, env) -> agent``.
"""
from __future__ import annotations

from typing import Any, Callable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.adhoc_env import AdHocEnv
from adhoc_torchrl.teams import TeamPolicy
from adhoc_torchrl.torus import NUM_MOVES


class RandomPolicy(TensorDictModuleBase):
    """Uniform over the four moves, from its own generator."""

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, generator: torch.Generator):
        super().__init__()
        self.generator = generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = torch.randint(NUM_MOVES, tensordict.batch_size, generator=self.generator, device=tensordict.device)
        return tensordict.set("action", action)


class HandCodedPolicy(TensorDictModuleBase):
    """Plays the team's own rule in the ad hoc slot: the all-hand-coded team baseline."""

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, team: TeamPolicy, size: int, generator: torch.Generator):
        super().__init__()
        self.team, self.size, self.generator = team, size, generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = self.team(tensordict["positions"], self.size, self.generator)
        return tensordict.set("action", actions[:, 0])


class EpsilonGreedy(TensorDictModuleBase):
    """With probability ``epsilon`` a uniformly random move, else ``policy``'s.

    The policy only sees the entries that exploit, so a planner spends no time
    on the moves exploration throws away.
    """

    in_keys = ["positions"]
    out_keys = ["action"]

    def __init__(self, policy: TensorDictModuleBase, epsilon: float, generator: torch.Generator):
        super().__init__()
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon={epsilon} is invalid: must lie in [0, 1]")
        self.policy, self.epsilon, self.generator = policy, float(epsilon), generator

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        batch = tensordict.batch_size
        device = tensordict.device
        explore = torch.rand(batch, generator=self.generator, device=device) < self.epsilon
        action = torch.randint(NUM_MOVES, batch, generator=self.generator, device=device)
        exploit = ~explore
        if exploit.any():
            action[exploit] = self.policy(tensordict[exploit].exclude("action"))["action"]
        return tensordict.set("action", action)


class AdHocAgent:
    """An agent that learns nothing: ``policy`` is all it is."""

    learns = False

    def __init__(self, policy: TensorDictModuleBase, generator: torch.Generator, epsilon: float = 0.0):
        self.policy = policy
        self.generator = generator
        self.explore = EpsilonGreedy(policy, epsilon, generator)

    def learn(self, rollout: TensorDictBase) -> dict[str, float]:
        """Update from one finished training episode; returns metrics to log."""
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"generator": self.generator.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.generator.set_state(state["generator"])


def agent_generator(cfg, env: AdHocEnv) -> torch.Generator:
    """The agent's own random stream, split from the run seed."""
    return torch.Generator(device=env.device).manual_seed(int(cfg.seed) * 1_000_003 + 17)


def _random(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = agent_generator(cfg, env)
    return AdHocAgent(RandomPolicy(generator), generator)


def _handcoded(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = agent_generator(cfg, env)
    return AdHocAgent(HandCodedPolicy(env.team, env.size, generator), generator)


AgentBuilder = Callable[[Any, AdHocEnv], AdHocAgent]

def _dqn(cfg, env: AdHocEnv):
    from adhoc_torchrl.dqn import build_dqn  # torchrl's objectives load only when asked for

    return build_dqn(cfg, env)


AGENTS: dict[str, AgentBuilder] = {"random": _random, "handcoded": _handcoded, "dqn": _dqn}


def make_agent(cfg, env: AdHocEnv) -> AdHocAgent:
    name = cfg.agent.name
    if name not in AGENTS:
        raise ValueError(f"agent={name!r} is unknown: choose one of {', '.join(AGENTS)}")
    return AGENTS[name](cfg, env)
