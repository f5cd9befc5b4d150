"""What the protocol drives in predator 0's slot: the ``Agent`` interface, ``AdHocAgent``
(an agent that acts through a policy on one generator) and the simple policies."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from adhoc_torchrl.envs.teams import TeamPolicy
from adhoc_torchrl.envs.torus import NUM_MOVES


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


@dataclass(frozen=True)
class PlannedModels:
    """The learned models an agent's planner samples from, as the planner runs them
    (``planner_models``: the model or its lower-precision copy): a teammate model and a
    world model, None where the planner uses the truth (``plastic_nn``'s dynamics,
    ``mcts_true_team``'s team) or the agent learns none."""

    teammates: Any = None
    world: Any = None

    def __bool__(self) -> bool:
        return self.teammates is not None or self.world is not None


class Agent(ABC):
    """Everything the protocol asks of the agent in predator 0's slot.

    ``policy`` acts in evaluations, ``explore`` in training episodes; ``learn`` is
    handed each finished training episode. ``state_dict`` holds everything that
    moves (a resumed run goes on exactly); ``random_state`` only the random streams
    its acting draws from, which a snapshot taken part-way through an evaluation keeps.
    """

    learns: bool  # whether it learns: a run of an agent that does not trains nothing
    policy: TensorDictModuleBase
    explore: TensorDictModuleBase

    @abstractmethod
    def learn(self, rollout: TensorDictBase) -> dict[str, float]:
        """Update from one finished training episode; returns metrics to log."""

    @abstractmethod
    def state_dict(self) -> dict[str, Any]: ...

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None: ...

    @abstractmethod
    def random_state(self) -> dict[str, Any]: ...

    @abstractmethod
    def set_random_state(self, state: dict[str, Any]) -> None: ...

    def planned_models(self) -> PlannedModels:
        """The learned models its planner samples from now, for the evaluation to measure
        against the true ones (``experiment/truth.py``); none unless an agent says so."""
        return PlannedModels()


class AdHocAgent(Agent):
    """An agent whose acting draws from one ``generator``; as it is, it learns nothing:
    ``policy`` is all it is."""

    learns = False

    def __init__(self, policy: TensorDictModuleBase, generator: torch.Generator, epsilon: float = 0.0):
        self.policy = policy
        self.generator = generator
        self.explore = EpsilonGreedy(policy, epsilon, generator)

    def learn(self, rollout: TensorDictBase) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return self.random_state()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.set_random_state(state)

    def random_state(self) -> dict[str, Any]:
        return {"generator": self.generator.get_state()}

    def set_random_state(self, state: dict[str, Any]) -> None:
        self.generator.set_state(state["generator"])
