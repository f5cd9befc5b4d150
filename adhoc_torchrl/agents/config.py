"""``agent=dqn``'s settings (torch-free, so a config is checked before torch loads)."""
from __future__ import annotations

from dataclasses import dataclass

from adhoc_torchrl.settings import Settings, choice, flag, integer, integer_or, number


@dataclass
class DQNConfig(Settings):
    """``agent=dqn``'s hyperparameters. Steps are environment steps (transitions) unless
    said otherwise; it learns after each training episode of the protocol."""

    hidden: int = integer(128, minimum=1, doc="units per hidden layer of the Q network (ReLU)")
    layers: int = integer(2, minimum=1, doc="hidden layers")
    lr: float = number(1e-3, low=0, low_open=True, doc="Adam learning rate")
    gamma: float = number(0.95, 0, 1, high_open=True, doc="TD(0) discount; reward is -1 a step, so Q ~ -(1 - gamma^T)/(1 - gamma)")
    batch_size: int = integer(64, minimum=1, doc="transitions per gradient step, sampled uniformly with replacement")
    capacity: int = integer(100_000, minimum=1, doc="replay capacity: the whole 200 x 500-step run, so nothing is overwritten")
    learning_starts: int = integer(256, minimum=0, doc="no gradient steps before the buffer holds this many transitions")
    updates_per_step: float = number(1.0, low=0, low_open=True, doc="gradient steps per environment step, taken after each episode")
    target_update: int | str = integer_or(100, ["soft"], minimum=1, doc="HardUpdate interval in gradient steps (TorchRL copies on "
                                          "the step after it counts this far: every 101 steps), or soft: SoftUpdate (Polyak averaging with tau)")
    tau: float = number(0.01, 0, 1, low_open=True, doc="soft-update rate, read only when target_update is soft")
    eps_init: float = number(0.9, 0, 1, doc="exploration at the start: the protocol's training epsilon (conf/agent/dqn.yaml ties them)")
    eps_end: float = number(0.05, 0, 1, doc="exploration after eps_steps, annealed linearly from eps_init")
    eps_steps: int = integer(4000, minimum=1, doc="environment steps of the annealing (about 100 episodes at 5x5)")
    loss_function: str = choice("l2", ("l2", "l1", "smooth_l1"), doc="TD-error loss; smooth_l1 is Huber")
    double_dqn: bool = flag(False, doc="Double DQN targets (online argmax, target value)")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.eps_end > self.eps_init:
            raise ValueError(f"eps_end={self.eps_end!r} is invalid: must be <= agent.eps_init={self.eps_init!r}")
