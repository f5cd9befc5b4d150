"""The ``learner`` settings (torch-free, so a config is checked before torch loads)."""
from __future__ import annotations

from dataclasses import dataclass

from adhoc_torchrl.settings import Settings, choice, integer, number

WORLD_MODEL_KINDS = ("mse", "categorical")  # learning/world_models.py's WORLD_MODELS, by name
WORLD_INPUT_KINDS = ("absolute", "relative", "egocentric")  # learning/features.py's WORLD_INPUTS, by name
TEAMMATE_MODEL_KINDS = ("shared", "per_slot")  # TeammateModel's slots (learning/teammate_model.py reads them here)
TEAMMATE_INPUT_KINDS = ("thesis", "targets")  # learning/features.py's TEAMMATE_INPUTS, by name


@dataclass(frozen=True)
class LearnerConfig(Settings):
    """The ``learner`` section: the world and teammate models of the learning agents."""

    world_model: str = choice("mse", WORLD_MODEL_KINDS, doc="mse: the thesis's regression of the state change; categorical: a distribution per entity")
    world_inputs: str = choice("absolute", WORLD_INPUT_KINDS, doc="absolute: the 10 coordinates (the thesis); relative: each predator's offset from the prey (the torus's dynamics do not depend on where the prey stands); egocentric: each entity's own view (a predator's: its move, its offsets to the others, their moves; the prey's: its offsets to the predators), one network for the prey and one shared by the predators")
    teammate_model: str = choice("shared", TEAMMATE_MODEL_KINDS, doc="shared: one network for every teammate (the thesis); per_slot: one per teammate")
    teammate_inputs: str = choice("thesis", TEAMMATE_INPUT_KINDS, doc="thesis: a teammate's offsets to the prey and to the others, nearest first; targets: those, then each predator's distance to each cell around the prey, how many others are nearer to each cell than the teammate and as near, and which others have a lower index")
    hidden: int = integer(128, minimum=1, doc="units of each hidden layer")
    prey_hidden: int = integer(0, minimum=0, doc="egocentric world inputs: units of each hidden layer of the prey's network; 0: learner.hidden")
    lr: float = number(1e-3, low=0, low_open=True, doc="Adam learning rate")
    lr_decay: int = integer(0, minimum=0, doc="0: lr throughout (the thesis); h > 0: the updates after k earlier episodes take lr / (1 + k / h), half of lr after h")
    batch_size: int = integer(64, minimum=1, doc="transitions per gradient step")
    epochs: int = integer(1, minimum=1, doc="passes over the data after each training episode")
    data: str = choice("buffer", ("buffer", "episode"), doc="buffer: every transition so far; episode: the last episode only (the thesis text)")
    capacity: int = integer(100_000, minimum=1, doc="replay buffer transitions")
    capture_weight: float = number(30.0, low=0, low_open=True, doc="BCE pos_weight of the capture head: a capture is about one step in a hundred")


@dataclass(frozen=True)
class LibraryConfig(Settings):
    """``agent=mcts_library``'s settings (``agent.*``): its belief over its teammate models
    and when it spawns one (``learning/library.py``)."""

    belief: str = choice("bayes", ("bayes", "polynomial"), doc="bayes: w <- w p for each observed joint teammate action; polynomial: PLASTIC's polynomial weights")
    eta: float = number(0.2, 0, 1, low_open=True, doc="polynomial weights: w <- w (1 - eta (1 - p))")
    floor: float = number(0.01, 0, 0.5, low_open=True, doc="no belief falls below this, so a team met long ago can be recognised again")
    margin: float = number(0.5, low=0, doc="nats per teammate action: a model refuses an episode it explains this much worse than its own")
    min_episodes: int = integer(5, minimum=1, doc="a model judges episodes only after learning from this many")
    patience: int = integer(2, minimum=1, doc="episodes in a row that no model accepts before a new one is spawned")
    fit_decay: float = number(0.8, 0, 1, high_open=True, doc="weight of the past in a model's running mean log-likelihood")
