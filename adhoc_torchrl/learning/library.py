"""A library of learned teammate models, one per team the ad hoc agent has met.

PLASTIC keeps models of past teammates and recognises which one
the current team acts like; here the models are learned online, and a new one is
spawned when none explains the team. After each training episode, with ``T`` the
episode's steps and ``p_i(t)`` the probability model ``i`` gives the teammates'
observed joint action at step ``t`` (the product over the three teammates):

- **Belief**: Bayes, ``w_i <- w_i * prod_t p_i(t)`` (``belief=bayes``), or PLASTIC's
  polynomial weights, ``w_i <- w_i * prod_t (1 - eta (1 - p_i(t)))``
  (``belief=polynomial``), normalised, then no belief below ``floor`` (``floored``, so
  that a team met long ago can win back the belief). The planner uses the most
  believed model. Polynomial weights bound each step's loss, which suits a library
  that holds the true team; but it favours a sharp model that is often right over a
  calibrated one (after a switch to aware teammates it went back to the greedy team's
  model while the new model explained the episodes better), hence Bayes by default.
- **Who explains the episode.** ``ll_i``: the mean log probability model ``i``
  gives a teammate's observed action (held out: before anything learns from the
  episode). A model that has learned from ``min_episodes`` episodes *accepts* the
  episode when ``ll_i >= fit_i - margin``, ``fit_i`` being its running mean of
  ``ll`` on its own episodes; a younger model accepts every episode (it is still
  learning its team). The episode goes to the accepting model with the highest
  ``ll``, which learns from it (its own replay buffer, its own Adam). When no model
  accepts ``patience`` episodes in a row, the team is new: a model is spawned for
  them, a copy of the model that explained the last one best (what the teams share
  carries over), and takes the belief (the others at ``floor``). One odd episode
  alone spawns nothing.

Nothing here reads the team's name: only the observed actions.
"""
from __future__ import annotations

import copy
from typing import Any

import torch
from tensordict import TensorDictBase

from adhoc_torchrl.learning.buffer import buffer_contents, make_transition_buffer, restore_buffer
from adhoc_torchrl.learning.config import LearnerConfig, LibraryConfig
from adhoc_torchrl.learning.learner import epoch_batches, fit, set_learning_rate
from adhoc_torchrl.learning.losses import TeammateLoss
from adhoc_torchrl.learning.teammate_model import TeammateModel
from adhoc_torchrl.learning.precision import planner_models


class LibraryEntry:
    """One teammate model with what it learns from: its episodes, its Adam."""

    def __init__(self, model: TeammateModel, config: LearnerConfig, generator: torch.Generator, precision: str):
        self.model = model
        self.loss = TeammateLoss(model)
        self.optimizer = torch.optim.Adam(model.parameters(), lr=config.lr)
        self.generator = generator
        device = next(model.parameters()).device
        self.buffer = make_transition_buffer(config.capacity, config.batch_size, generator, device)
        (self.planner_model,) = planner_models(precision, model)
        self.episodes = 0
        self.fit: float | None = None  # running mean held-out log-likelihood on its own episodes

    def learn(self, episode: TensorDictBase, config: LearnerConfig) -> dict[str, float]:
        self.buffer.extend(episode)
        set_learning_rate(self.optimizer, config, self.episodes)
        self.episodes += 1
        epochs = (epoch_batches(config, self.buffer, episode, self.generator) for _ in range(config.epochs))
        return fit([self.loss], self.optimizer, epochs)

    def state_dict(self) -> dict[str, Any]:
        return {
            "model": self.model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "transitions": buffer_contents(self.buffer),
            "generator": self.generator.get_state(),
            "episodes": self.episodes,
            "fit": self.fit,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        restore_buffer(self.buffer, state["transitions"])
        self.generator.set_state(state["generator"])
        self.episodes, self.fit = int(state["episodes"]), state["fit"]


@torch.no_grad()
def joint_log_likelihood(model: TeammateModel, transitions: TensorDictBase) -> torch.Tensor:
    """[n]: log probability of the three teammates' observed actions at each transition."""
    log_probs = model.logits(transitions.get("positions")).log_softmax(-1)  # [n, 3, 4]
    actions = transitions.get(("next", "teammate_action")).unsqueeze(-1)  # [n, 3, 1]
    return log_probs.gather(-1, actions).squeeze(-1).sum(-1)


def updated_belief(belief: torch.Tensor, joint_ll: torch.Tensor, rule: LibraryConfig) -> torch.Tensor:
    """The belief after an episode: belief [k], joint_ll [k, T] -> belief [k], floored
    at ``rule.floor`` and normalised (module docstring)."""
    if rule.belief == "bayes":
        log_w = belief.log() + joint_ll.sum(-1)
    else:
        log_w = belief.log() + torch.log1p(-rule.eta * (1 - joint_ll.exp())).sum(-1)
    return floored((log_w - log_w.max()).exp(), rule.floor)


def floored(weights: torch.Tensor, floor: float) -> torch.Tensor:
    """Normalised weights [k], none below ``floor``: the floored ones sit at ``floor``
    and the rest share what is left in proportion (with more than ``0.5 / floor``
    weights the floor is lowered to ``0.5 / k``, leaving room for all)."""
    floor = min(floor, 0.5 / weights.shape[0])
    belief = weights / weights.sum()
    low = torch.zeros_like(belief, dtype=torch.bool)
    while True:  # at most k rounds: each adds an entry to the floored ones
        rest = belief.masked_fill(low, 0)
        scaled = torch.where(low, torch.full_like(belief, floor), rest * (1 - floor * low.sum()) / rest.sum())
        newly = (scaled < floor) & ~low
        if not newly.any():
            return scaled
        low |= newly


class TeammateLibrary:
    """The teammate models the agent has met, its belief over them, and the rule that
    assigns each episode to a model or spawns one (module docstring).

    ``first`` is the first model (the single-model agent's initial weights, so that
    until the first refused episode the library agent learns and plays as ``mcts``
    does); spawned models draw their batch order from ``generator``.
    """

    def __init__(
        self, first: TeammateModel, first_batches: torch.Generator, config: LearnerConfig, rule: LibraryConfig,
        precision: str, generator: torch.Generator,
    ):
        self.config, self.rule, self.precision, self.generator = config, rule, precision, generator
        self.entries = [LibraryEntry(first, config, first_batches, precision)]
        self.belief = torch.ones(1)
        self.unexplained: list[TensorDictBase] = []  # the latest episodes, in a row, that no model accepted

    @property
    def current(self) -> LibraryEntry:
        """The most believed model: the one the planner uses."""
        return self.entries[int(self.belief.argmax())]

    def sample_actions(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        return self.current.planner_model.sample_actions(positions, generator)

    def sample_as_team(self, positions: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        return self.current.planner_model.sample_as_team(positions, generator)

    def _spawn(self, source: LibraryEntry) -> LibraryEntry:
        """A new model starting from ``source``'s weights (the team is new, but what the
        known teams share, chasing the prey, carries over), with its own buffer and Adam."""
        (batches_seed,) = torch.randint(2**62, (1,), generator=self.generator).tolist()
        model = copy.deepcopy(source.model)
        entry = LibraryEntry(model, self.config, torch.Generator().manual_seed(batches_seed), self.precision)
        self.entries.append(entry)
        return entry

    def observe(self, episode: TensorDictBase) -> dict[str, float]:
        """One training episode's transitions: the belief moves, the episode goes to the
        model that it teaches (or is held, or a model is spawned for the held ones), and
        that model learns (the world model learns from every episode all the same).
        -> ``library/*`` metrics, and the owner's ``loss/teammate`` when a model learned."""
        explained = self._update_belief(episode)
        owner, learned, spawned = self._assign(episode, explained)
        metrics = {
            "library/models": float(len(self.entries)),
            "library/owner": float(-1 if owner is None else self.entries.index(owner)),
            "library/current": float(self.belief.argmax()),
            "library/spawned": float(spawned),
            "library/explained": float(explained.max()),
            **{f"library/belief_{i}": float(b) for i, b in enumerate(self.belief)},
        }
        if owner is not None:
            ll = float(explained.max() if spawned else explained[self.entries.index(owner)])
            metrics["loss/teammate"] = self._teach(owner, learned, ll)
        return metrics

    def _update_belief(self, episode: TensorDictBase) -> torch.Tensor:
        """Move the belief by the episode's observed joint actions; -> how well each model
        explains the episode, ``ll_i`` [k] (mean log probability per teammate action,
        held out: before any model learns from it)."""
        joint_ll = torch.stack([joint_log_likelihood(e.model, episode) for e in self.entries]).cpu()  # [k, T]
        self.belief = updated_belief(self.belief, joint_ll, self.rule)
        return joint_ll.mean(-1) / episode.get(("next", "teammate_action")).shape[-1]

    def _assign(
        self, episode: TensorDictBase, explained: torch.Tensor
    ) -> tuple[LibraryEntry | None, list[TensorDictBase], bool]:
        """Which model the episode teaches: the accepting model that explains it best; with
        none accepting, the episode is held, and the ``patience``-th held in a row spawns a
        model for them all. -> (owner or None, the episodes it learns from, whether it was spawned)."""
        rule = self.rule
        accepts = [
            e.episodes < rule.min_episodes or float(ll) >= e.fit - rule.margin for e, ll in zip(self.entries, explained)
        ]
        if any(accepts):
            self.unexplained.clear()
            index = max((i for i, ok in enumerate(accepts) if ok), key=lambda i: float(explained[i]))
            return self.entries[index], [episode], False
        self.unexplained.append(episode)
        if len(self.unexplained) < rule.patience:
            return None, [], False
        held = list(self.unexplained)
        self.unexplained.clear()
        return self._spawn_for_new_team(explained), held, True

    def _spawn_for_new_team(self, explained: torch.Tensor) -> LibraryEntry:
        """A model for a team none explains: a copy of the one that explained the last
        episode best, which takes the belief (the others at ``floor``)."""
        entry = self._spawn(self.entries[int(explained.argmax())])
        weights = torch.full((len(self.entries),), self.rule.floor)
        weights[-1] = 1.0
        self.belief = floored(weights, self.rule.floor)
        return entry

    def _teach(self, owner: LibraryEntry, episodes: list[TensorDictBase], ll: float) -> float:
        """``owner``'s running fit moves to ``ll`` and it learns from ``episodes``; -> its last loss."""
        decay = self.rule.fit_decay
        owner.fit = ll if owner.fit is None else decay * owner.fit + (1 - decay) * ll
        for episode in episodes:
            losses = owner.learn(episode, self.config)
        return losses["loss/teammate"]

    def state_dict(self) -> dict[str, Any]:
        return {
            "entries": [entry.state_dict() for entry in self.entries],
            "belief": self.belief.clone(),
            "unexplained": [episode.clone() for episode in self.unexplained],
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a library, first rebuilding the models spawned after this one's start."""
        while len(self.entries) < len(state["entries"]):
            self._spawn(self.entries[0])  # its weights, streams and buffer are loaded next
        for entry, saved in zip(self.entries, state["entries"]):
            entry.load_state_dict(saved)
        self.belief = state["belief"].clone()
        self.unexplained = list(state["unexplained"])
        self.generator.set_state(state["generator"])  # after the rebuilding spawns, which drew from it
