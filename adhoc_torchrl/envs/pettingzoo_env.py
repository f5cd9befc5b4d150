"""A PettingZoo ``ParallelEnv`` view of the pursuit world, for users outside TorchRL.

Agents ``predator_0`` .. ``predator_3`` each observe the 10 positions (prey first,
then predators 0..3) and act with ``Discrete(4)`` in the library's action order.
The reward is shared. One world, stepped by the same ``PursuitEnv`` rules.
"""
from __future__ import annotations

import functools

import numpy as np
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv
from tensordict import TensorDict

from adhoc_torchrl.envs.torus import NUM_MOVES
from adhoc_torchrl.envs.pursuit_env import PursuitEnv
from adhoc_torchrl.envs.rules import NUM_ENTITIES, NUM_PREDATORS


class PursuitParallelEnv(ParallelEnv):
    metadata = {"name": "pursuit_adhoc_v0", "render_modes": ["ansi"]}

    def __init__(self, size: int = 5, max_steps: int = 500, prey_can_stay: bool = True, render_mode: str | None = None):
        self.world = PursuitEnv(size=size, batch_size=1, max_steps=max_steps, prey_can_stay=prey_can_stay)
        self.size = size
        self.render_mode = render_mode
        self.possible_agents = [f"predator_{i}" for i in range(NUM_PREDATORS)]
        self.agents: list[str] = []
        self._state: TensorDict | None = None

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Space:
        return spaces.Box(0, self.size - 1, shape=(2 * NUM_ENTITIES,), dtype=np.int64)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Space:
        return spaces.Discrete(NUM_MOVES)

    def _observations(self) -> dict[str, np.ndarray]:
        flat = self._state["positions"][0].reshape(-1).numpy()  # [5, 2] -> [10]
        return {agent: flat.copy() for agent in self.agents}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self.world.set_seed(seed)
        self.agents = list(self.possible_agents)
        self._state = self.world.reset()
        return self._observations(), {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, int]):
        joint = torch.tensor([[int(actions[a]) for a in self.possible_agents]], dtype=torch.long)
        self._state.set(("agents", "action"), joint)
        out = self.world.step(self._state)["next"]
        self._state = out.select("positions", "step_count")
        reward = float(out["reward"])
        terminated, truncated = bool(out["terminated"]), bool(out["truncated"])
        observations = self._observations()
        rewards = {a: reward for a in self.agents}
        terminations = {a: terminated for a in self.agents}
        truncations = {a: truncated for a in self.agents}
        infos = {a: {} for a in self.agents}
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        return self._state["positions"][0].reshape(-1).numpy()

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        grid = [["." for _ in range(self.size)] for _ in range(self.size)]
        for entity, (x, y) in enumerate(self._state["positions"][0].tolist()):
            grid[self.size - 1 - y][x] = "P" if entity == 0 else str(entity - 1)
        return "\n".join("".join(row) for row in grid)
