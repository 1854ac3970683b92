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
  learnability       weights where success is nearest one half (p (1 - p), the learnability
                     score of Rutherford et al. 2024): every `every` own-task episodes each
                     played task's mean success is folded into a moving average p (p += rate
                     (m - p), starting at the first m), and the weights become
                     epsilon / n + (1 - epsilon) p (1 - p) / sum(p (1 - p)) (a task not yet
                     played scores 0; uniform while no task scores)

A new sampler is one class here (and a yaml that names it); its `kinds` name the per-task
columns it adds to curriculum.csv (and TensorBoard). `observe` returns True when the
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
    kinds = ("weight",)  # the <kind>_<task> columns `columns` gives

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


EVERY = (200, lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1, "an integer >= 1")
EPSILON = (0.2, lambda v: _rate(v) or v == 0, "a number in [0, 1]")


class Adaptive(Sampler):
    """Weights from a score per task, recomputed every `every` own-task episodes from each task's
    mean success m since the last time (tasks not played then get m = nan), mixed with a
    uniform floor: epsilon / n + (1 - epsilon) score / sum(score), uniform while no task scores."""

    def __init__(self, tasks, weights, **options):
        super().__init__(tasks, weights, **options)
        n = len(tasks)
        self.weights = np.full(n, 1.0 / n)  # uniform until a task scores
        self.sums, self.counts = np.zeros(n), np.zeros(n, int)
        self.since = 0

    def score(self, m: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def observe(self, task, success):
        self.sums[task] += success
        self.counts[task] += 1
        self.since += 1
        if self.since < self.every:
            return False
        played = self.counts > 0
        score = self.score(np.where(played, self.sums / np.maximum(self.counts, 1), np.nan))
        n = len(self.tasks)
        share = score / score.sum() if score.sum() > 0 else np.full(n, 1.0 / n)
        self.weights = self.epsilon / n + (1.0 - self.epsilon) * share
        self.sums[:], self.counts[:], self.since = 0.0, 0, 0
        return True

    def state_dict(self):
        return {"weights": self.weights.tolist(), "sums": self.sums.tolist(), "counts": self.counts.tolist(),
                "since": self.since}

    def load_state_dict(self, state):
        self.weights, self.sums = np.asarray(state["weights"], float), np.asarray(state["sums"], float)
        self.counts, self.since = np.asarray(state["counts"], int), state["since"]


@sampler("learning_progress")
class LearningProgress(Adaptive):
    options = {"every": EVERY, "fast_rate": (0.25, _rate, "a number in (0, 1]"),
               "slow_rate": (0.05, _rate, "a number in (0, 1]"), "epsilon": EPSILON}
    kinds = ("weight", "fast", "slow")

    def __init__(self, tasks, weights, **options):
        super().__init__(tasks, weights, **options)
        self.fast, self.slow = np.zeros(len(tasks)), np.zeros(len(tasks))
        self.seen = np.zeros(len(tasks), bool)

    def score(self, m):
        played = ~np.isnan(m)
        first = played & ~self.seen
        self.fast[first] = self.slow[first] = m[first]
        later = played & self.seen
        self.fast[later] += self.fast_rate * (m[later] - self.fast[later])
        self.slow[later] += self.slow_rate * (m[later] - self.slow[later])
        self.seen |= played
        return np.abs(self.fast - self.slow)

    def columns(self):
        out = super().columns()
        for t, f, s in zip(self.tasks, self.fast, self.slow):
            out[f"fast_{t}"], out[f"slow_{t}"] = float(f), float(s)
        return out

    def state_dict(self):
        return {**super().state_dict(), "fast": self.fast.tolist(), "slow": self.slow.tolist(),
                "seen": self.seen.tolist()}

    def load_state_dict(self, state):
        super().load_state_dict(state)
        self.fast, self.slow = np.asarray(state["fast"], float), np.asarray(state["slow"], float)
        self.seen = np.asarray(state["seen"], bool)


@sampler("learnability")
class Learnability(Adaptive):
    options = {"every": EVERY, "rate": (0.25, _rate, "a number in (0, 1]"), "epsilon": EPSILON}
    kinds = ("weight", "success")

    def __init__(self, tasks, weights, **options):
        super().__init__(tasks, weights, **options)
        self.success = np.full(len(tasks), np.nan)  # moving average of each task's success

    def score(self, m):
        played = ~np.isnan(m)
        first = played & np.isnan(self.success)
        self.success[first] = m[first]
        later = played & ~first
        self.success[later] += self.rate * (m[later] - self.success[later])
        p = np.nan_to_num(self.success, nan=0.0)  # never played yet: no score until it is
        return p * (1.0 - p)

    def columns(self):
        out = super().columns()
        out.update({f"success_{t}": float(p) for t, p in zip(self.tasks, self.success)})
        return out

    def state_dict(self):
        return {**super().state_dict(), "success": self.success.tolist()}

    def load_state_dict(self, state):
        super().load_state_dict(state)
        self.success = np.asarray(state["success"], float)


def column_kinds() -> list:
    """Every sampler's column kinds, in registration order: curriculum.csv's per-task columns."""
    return list(dict.fromkeys(k for cls in SAMPLERS.values() for k in cls.kinds))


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
