"""Play for the tests and benchmarks: episodes of a uniformly random ad hoc agent (data for
the models), the states a team visits (where its rule is put to the test) and steps from
them (what a model of the step is scored on)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from adhoc_torchrl.envs.adhoc_env import AdHocEnv
from adhoc_torchrl.envs.rules import sample_start_positions, transition
from adhoc_torchrl.envs.torus import NUM_MOVES


def random_play(
    team: str, size: int, episodes: int, seed: int, max_steps: int = 500, prey_can_stay: bool = True,
    team_options: dict | None = None,
) -> TensorDictBase:
    """``episodes`` episodes of a uniformly random ad hoc agent with ``team``: batch [episodes, T].

    They run side by side in one batched env; each row is one episode (steps
    after its end are dropped by ``rollout_transitions``). Seeded throughout.
    """
    env = AdHocEnv(team, team_options, size=size, batch_size=episodes, seed=seed, max_steps=max_steps,
                   prey_can_stay=prey_can_stay)
    generator = torch.Generator().manual_seed(seed)

    def policy(tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict.set("action", torch.randint(NUM_MOVES, tensordict.batch_size, generator=generator))

    return env.rollout(max_steps, policy, break_when_any_done=False)


def team_states(team, size: int, generator: torch.Generator, batch: int = 300, steps: int = 12) -> torch.Tensor:
    """Random starts plus the states ``team`` itself then visits ([batch * (steps + 1), 5, 2]):
    those crowd the prey, where blocked steps, detours and the rules' randomness happen."""
    positions = sample_start_positions(batch, size, generator)
    seen = [positions]
    for _ in range(steps):
        positions, _ = transition(positions, team(positions, size, generator), size, generator)
        seen.append(positions)
    return torch.cat(seen)


def team_joint_actions(team, size: int, generator: torch.Generator, batch: int = 300,
                       steps: int = 12) -> tuple[torch.Tensor, torch.Tensor]:
    """``team_states`` and a joint action on each ([B, 5, 2], [B, 4]): the team's moves, with
    predator 0's drawn uniformly, as the ad hoc agent's are in training. Where a model of
    the step is scored against the rules, these are the steps it is asked about."""
    positions = team_states(team, size, generator, batch=batch, steps=steps)
    joint = team(positions, size, generator).clone()
    joint[:, 0] = torch.randint(0, NUM_MOVES, (positions.shape[0],), generator=generator)
    return positions, joint
