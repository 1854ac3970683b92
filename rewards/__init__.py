"""Reward terms and their weighted sum. See rewards/terms.py for the terms."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Iterable

import numpy as np

from config_error import ConfigError
from envs.events import EVENT_NAMES, Events
from rewards.terms import TERMS, Term


@dataclass
class TermConfig:
    weight: float = 1.0  # a term's options (rewards/terms.py) sit beside it, e.g. gate: all_touched


@dataclass
class RewardConfig:
    name: str = "shaped"
    # term name -> {weight: w}; untyped so that `+reward.terms.<new>.weight=w` can add a term
    terms: Dict[str, Any] = field(default_factory=dict)


class Reward:
    """Weighted terms. `__call__` gives per-term rewards (N, T) already weighted;
    their row sum is the step reward every attacker receives."""

    def __init__(self, cfg: RewardConfig, emits: Iterable[str] = EVENT_NAMES):
        emits = set(emits)
        self.terms: list[Term] = []
        self.weights, self.options = [], []
        if not cfg.terms:
            raise ConfigError(f"reward.terms is empty: add at least one of {', '.join(TERMS)}")
        for name, tcfg in cfg.terms.items():
            if name not in TERMS:
                raise ConfigError(f"reward.terms.{name}: unknown term; known terms: {', '.join(TERMS)}")
            weight = tcfg.get("weight") if isinstance(tcfg, dict) else getattr(tcfg, "weight", None)
            if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not np.isfinite(weight):
                raise ConfigError(f"reward.terms.{name}.weight={weight!r}: must be a finite number")
            missing = [e for e in TERMS[name].needs if e not in emits]
            if missing:
                raise ConfigError(f"reward.terms.{name} needs event(s) {', '.join(missing)} that the "
                                  f"scenario does not emit (it emits {', '.join(sorted(emits))})")
            self.terms.append(TERMS[name])
            self.weights.append(float(weight))
            self.options.append(_options(name, tcfg))
        self.names = [t.name for t in self.terms]
        self.weights = np.array(self.weights)
        self.shaping_mask = np.array([t.kind == "shaping" for t in self.terms])

    def __call__(self, events: Events) -> np.ndarray:
        return np.stack([t.fn(events, **o) for t, o in zip(self.terms, self.options)], axis=1) * self.weights

    def split(self, per_term: np.ndarray):
        """(extrinsic, shaping) sums of weighted per-term rewards along the last axis."""
        return (per_term[..., ~self.shaping_mask].sum(-1), per_term[..., self.shaping_mask].sum(-1))


def _options(name: str, tcfg) -> dict:
    """The term's options from its config beside `weight`, checked against rewards/terms.py."""
    given = {k: v for k, v in (tcfg.items() if isinstance(tcfg, dict) else vars(tcfg).items()) if k != "weight"}
    allowed = TERMS[name].options
    out = {k: default for k, (default, _) in allowed.items()}
    for key, value in given.items():
        if key not in allowed:
            listed = ", ".join(["weight", *allowed])
            raise ConfigError(f"reward.terms.{name}.{key}: not an option of term {name!r}; its options: {listed}")
        choices = allowed[key][1]
        if choices is None:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
                raise ConfigError(f"reward.terms.{name}.{key}={value!r}: must be a number in [0, 1]")
        elif str(value) not in choices:
            raise ConfigError(f"reward.terms.{name}.{key}={value!r}: allowed {', '.join(choices)}")
        else:
            value = str(value)
        out[key] = value
    return out


class TaskRewards:
    """The rewards of a stage's tasks (one Reward each) over the union of their terms: an
    environment is paid by the reward of the task its episode plays (Events.task)."""

    def __init__(self, rewards: list):
        self.rewards = rewards
        self.names = list(dict.fromkeys(n for r in rewards for n in r.names))
        self.cols = [np.array([self.names.index(n) for n in r.names]) for r in rewards]

    def __call__(self, events: Events) -> np.ndarray:
        if len(self.rewards) == 1:
            return self.rewards[0](events)
        out = np.zeros((len(events.task), len(self.names)))
        for k in np.unique(events.task):
            rows = events.task == k
            out[np.ix_(rows, self.cols[k])] = self.rewards[k](events)[rows]
        return out

    def extrinsic(self, per_term: np.ndarray) -> np.ndarray:
        """(N,) each step's extrinsic reward (the task's terms, no shaping) from per_term (N, terms)."""
        mask = np.array([TERMS[n].kind == "extrinsic" for n in self.names], bool)
        return per_term[:, mask].sum(1)

    def split(self, per_term: np.ndarray, task: int = 0):
        """(extrinsic, shaping) of one episode's per-term sums, by its task's terms."""
        return self.rewards[task].split(per_term[self.cols[task]])
