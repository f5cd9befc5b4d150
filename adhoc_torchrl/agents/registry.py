"""``AGENTS``: each ``agent=`` name and its builder ``(cfg, env) -> Agent``."""
from __future__ import annotations

from typing import Any, Callable

from adhoc_torchrl.agents.base import AdHocAgent, Agent, HandCodedPolicy, RandomPolicy
from adhoc_torchrl.agents.dqn import build_dqn
from adhoc_torchrl.agents.planning import (
    build_mcts, build_mcts_library, build_mcts_true_team, build_plastic, build_plastic_nn,
)
from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.seeding import stream


def build_random(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = stream(cfg.seed, "agent", env.device)
    return AdHocAgent(RandomPolicy(generator), generator)


def build_handcoded(cfg, env: AdHocEnv) -> AdHocAgent:
    generator = stream(cfg.seed, "agent", env.device)
    return AdHocAgent(HandCodedPolicy(env.current_team, env.size, generator), generator)


AgentBuilder = Callable[[Any, AdHocEnv], Agent]

AGENTS: dict[str, AgentBuilder] = {
    "random": build_random,
    "handcoded": build_handcoded,
    "plastic": build_plastic,
    "plastic_nn": build_plastic_nn,
    "mcts": build_mcts,
    "mcts_plus": build_mcts,  # mcts with egocentric world inputs and targets teammate inputs (conf/agent/mcts_plus.yaml)
    "mcts_true_team": build_mcts_true_team,
    "mcts_library": build_mcts_library,
    "dqn": build_dqn,
}


def make_agent(cfg, env: AdHocEnv) -> Agent:
    name = cfg.agent.name
    if name not in AGENTS:
        raise ValueError(f"agent={name!r} is unknown: choose one of {', '.join(AGENTS)}")
    return AGENTS[name](cfg, env)
