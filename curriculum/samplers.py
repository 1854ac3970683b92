"""Task samplers: which of a stage's tasks an environment plays at its next reset.

A stage's `sampler` is a name or a mapping {name: <sampler>, <option>: value, ...}:

  fixed              the stage's one task (the sequential curriculum's stage; the default
                     when the stage declares no `tasks`)
  mixture            the declared task weights, normalised (the default with `tasks`)
  learning_progress  weights where success is changing fastest (Kanitscheider et al. 2021):
                     every `every` own-task episodes, each task played since the last time
                     gets its mean success m folded into a fast and a slow moving average
                     (fast += fast_rate (m - fast), slow likewise; both start at the first m),
                     progress = |fast - slow|, and the weights become
                     epsilon / n + (1 - epsilon) progress / sum(progress) (uniform while no
                     task has progress)

A new sampler is one class here (and a yaml that names it). `observe` returns True when the
weights were recomputed (the orchestrator then writes a curriculum.csv row).
"""
from __future__ import annotations

from typing import Dict, List

import numpy as np

from config_error import ConfigError

SAMPLERS: Dict[str, type] = {}


def sampler(name: str):
    def wrap(cls):
        cls.name = name
        SAMPLERS[name] = cls
        return cls
    return wrap


def _rate(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and 0.0 < v <= 1.0


class Sampler:
    name = ""
    options: Dict[str, tuple] = {}  # option -> (default, test of a value, what is allowed)

    def __init__(self, tasks: List[str], weights: List[float], **options):
        self.tasks = tasks
        self.weights = np.asarray(weights, float) / np.sum(weights)
        for key, (default, _, _) in self.options.items():
            setattr(self, key, options.get(key, default))

    def probabilities(self) -> np.ndarray:
        return self.weights

    def observe(self, task: int, success: bool) -> bool:
        return False

    def columns(self) -> dict:
        """This sampler's state for curriculum.csv: weight_<task> (and more), per task."""
        return {f"weight_{t}": float(w) for t, w in zip(self.tasks, self.probabilities())}

    def state_dict(self) -> dict:
        return {"weights": self.weights.tolist()}

    def load_state_dict(self, state: dict) -> None:
        self.weights = np.asarray(state["weights"], float)


@sampler("fixed")
class Fixed(Sampler):
    pass


@sampler("mixture")
class Mixture(Sampler):
    pass


@sampler("learning_progress")
class LearningProgress(Sampler):
    options = {"every": (200, lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1, "an integer >= 1"),
               "fast_rate": (0.25, _rate, "a number in (0, 1]"),
               "slow_rate": (0.05, _rate, "a number in (0, 1]"),
               "epsilon": (0.2, lambda v: _rate(v) or v == 0, "a number in [0, 1]")}

    def __init__(self, tasks, weights, **options):
        super().__init__(tasks, weights, **options)
        n = len(tasks)
        self.weights = np.full(n, 1.0 / n)  # uniform until progress is measured
        self.fast, self.slow = np.zeros(n), np.zeros(n)
        self.seen = np.zeros(n, bool)
        self.sums, self.counts = np.zeros(n), np.zeros(n, int)
        self.since = 0

    def observe(self, task, success):
        self.sums[task] += success
        self.counts[task] += 1
        self.since += 1
        if self.since < self.every:
            return False
        played = self.counts > 0
        m = np.where(played, self.sums / np.maximum(self.counts, 1), 0.0)
        first = played & ~self.seen
        self.fast[first] = self.slow[first] = m[first]
        later = played & self.seen
        self.fast[later] += self.fast_rate * (m[later] - self.fast[later])
        self.slow[later] += self.slow_rate * (m[later] - self.slow[later])
        self.seen |= played
        progress = np.abs(self.fast - self.slow)
        n = len(self.tasks)
        share = progress / progress.sum() if progress.sum() > 0 else np.full(n, 1.0 / n)
        self.weights = self.epsilon / n + (1.0 - self.epsilon) * share
        self.sums[:], self.counts[:], self.since = 0.0, 0, 0
        return True

    def columns(self):
        out = super().columns()
        for t, f, s in zip(self.tasks, self.fast, self.slow):
            out[f"fast_{t}"], out[f"slow_{t}"] = float(f), float(s)
        return out

    def state_dict(self):
        return {"weights": self.weights.tolist(), "fast": self.fast.tolist(), "slow": self.slow.tolist(),
                "seen": self.seen.tolist(), "sums": self.sums.tolist(), "counts": self.counts.tolist(),
                "since": self.since}

    def load_state_dict(self, state):
        for key in ("weights", "fast", "slow", "sums"):
            setattr(self, key, np.asarray(state[key], float))
        self.seen, self.counts = np.asarray(state["seen"], bool), np.asarray(state["counts"], int)
        self.since = state["since"]


def sampler_options(spec, where: str):
    """(name, options) of a stage's `sampler` (a name or a mapping with `name`), checked."""
    spec = {"name": spec} if isinstance(spec, str) else dict(spec)
    name = spec.pop("name", None)
    if name not in SAMPLERS:
        raise ConfigError(f"{where}.sampler={name!r}: unknown sampler; allowed: {', '.join(SAMPLERS)}")
    allowed = SAMPLERS[name].options
    for key, value in spec.items():
        if key not in allowed:
            listed = ", ".join(["name", *allowed]) if allowed else "name (it has no options)"
            raise ConfigError(f"{where}.sampler.{key}: not an option of sampler {name!r}; its options: {listed}")
        if not allowed[key][1](value):
            raise ConfigError(f"{where}.sampler.{key}={value!r}: must be {allowed[key][2]}")
    return name, spec
