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

  plr                Prioritized Level Replay (Jiang et al. 2021) over the stage's tasks: each
                     episode is scored by the learner's positive value loss (curriculum/scores.py,
                     `gamma`, `gae_lambda`); every `every` own-task episodes each played task's
                     mean score is folded into a moving average S (`rate`; 1 keeps the latest),
                     the tasks are ranked by S (a task never scored ranks first), and the weights
                     become (1 - staleness) h^(1/temperature) / sum + staleness * (episodes since
                     the task was last played) / sum, h = 1 / rank, then the epsilon floor

A new sampler is one class here (and a yaml that names it); its `kinds` name the per-task
columns it adds to curriculum.csv (and TensorBoard). `observe` returns True when the
weights were recomputed (the orchestrator then writes a curriculum.csv row).
"""
from __future__ import annotations

from typing import Dict, List

import numpy as np

from config_error import ConfigError
from curriculum.registry import registrar

SAMPLERS: Dict[str, type] = {}


sampler = registrar(SAMPLERS)


def _rate(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and 0.0 < v <= 1.0


def _fraction(v) -> bool:
    return _rate(v) or (v == 0 and not isinstance(v, bool))


class Sampler:
    name = ""
    options: Dict[str, tuple] = {}  # option -> (default, test of a value, what is allowed)
    kinds = ("weight",)  # the <kind>_<task> columns `columns` gives
    uses_scores = False  # True: observe() needs each episode's score (curriculum/scores.py)

    def __init__(self, tasks: List[str], weights: List[float], **options):
        self.tasks = tasks
        self.weights = np.asarray(weights, float) / np.sum(weights)
        for key, (default, _, _) in self.options.items():
            setattr(self, key, options.get(key, default))

    def probabilities(self) -> np.ndarray:
        return self.weights

    def observe(self, task: int, success: bool, score: float = None) -> bool:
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
EPSILON = (0.2, _fraction, "a number in [0, 1]")


class Adaptive(Sampler):
    """Weights from a score per task, recomputed every `every` own-task episodes from each task's
    mean success (or, with uses_scores, mean episode score) m since the last time (tasks not
    played then get m = nan), mixed with a uniform floor: epsilon / n + (1 - epsilon) share,
    share = score / sum(score), uniform while no task scores."""

    def __init__(self, tasks, weights, **options):
        super().__init__(tasks, weights, **options)
        n = len(tasks)
        self.weights = np.full(n, 1.0 / n)  # uniform until a task scores
        self.sums, self.counts = np.zeros(n), np.zeros(n, int)
        self.since = 0

    def score(self, m: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def share(self, m: np.ndarray) -> np.ndarray:
        """The distribution the floor is mixed into."""
        score = self.score(m)
        return score / score.sum() if score.sum() > 0 else np.full(len(self.tasks), 1.0 / len(self.tasks))

    def observe(self, task, success, score=None):
        self.sums[task] += score if self.uses_scores else success
        self.counts[task] += 1
        self.since += 1
        if self.since < self.every:
            return False
        played = self.counts > 0
        share = self.share(np.where(played, self.sums / np.maximum(self.counts, 1), np.nan))
        self.weights = self.epsilon / len(self.tasks) + (1.0 - self.epsilon) * share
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


def fold(avg: np.ndarray, m: np.ndarray, rate: float) -> None:
    """Fold each played task's m (nan: not played) into its moving average avg, in place:
    avg += rate (m - avg), a task's first m starting it (avg nan until then)."""
    played = ~np.isnan(m)
    first = played & np.isnan(avg)
    avg[first] = m[first]
    later = played & ~first
    avg[later] += rate * (m[later] - avg[later])


@sampler("learnability")
class Learnability(Adaptive):
    options = {"every": EVERY, "rate": (0.25, _rate, "a number in (0, 1]"), "epsilon": EPSILON}
    kinds = ("weight", "success")

    def __init__(self, tasks, weights, **options):
        super().__init__(tasks, weights, **options)
        self.success = np.full(len(tasks), np.nan)  # moving average of each task's success

    def score(self, m):
        fold(self.success, m, self.rate)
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


def _positive(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and v > 0


@sampler("plr")
class PrioritizedReplay(Adaptive):
    options = {"every": EVERY, "temperature": (0.1, _positive, "a number > 0"),
               "staleness": (0.1, _fraction, "a number in [0, 1]"),
               "rate": (1.0, _rate, "a number in (0, 1]"), "gamma": (0.99, _rate, "a number in (0, 1]"),
               "gae_lambda": (0.95, _fraction, "a number in [0, 1]"), "epsilon": (0.0, *EPSILON[1:])}
    kinds = ("weight", "score")
    uses_scores = True

    def __init__(self, tasks, weights, **options):
        super().__init__(tasks, weights, **options)
        self.score_avg = np.full(len(tasks), np.nan)  # moving average of each task's mean episode score
        self.clock, self.last_played = 0, np.zeros(len(tasks), int)  # own-task episodes

    def observe(self, task, success, score=None):
        self.clock += 1
        self.last_played[task] = self.clock
        return super().observe(task, success, score)

    def share(self, m):
        fold(self.score_avg, m, self.rate)
        # rank 1 = highest score; a task never scored ranks first, so it gets played
        order = np.argsort(-np.nan_to_num(self.score_avg, nan=np.inf), kind="stable")
        rank = np.empty(len(order))
        rank[order] = np.arange(1, len(order) + 1)
        h = (1.0 / rank) ** (1.0 / self.temperature)
        stale = (self.clock - self.last_played).astype(float)
        by_age = stale / stale.sum() if stale.sum() > 0 else np.full(len(stale), 1.0 / len(stale))
        return (1.0 - self.staleness) * h / h.sum() + self.staleness * by_age

    def columns(self):
        out = super().columns()
        out.update({f"score_{t}": float(v) for t, v in zip(self.tasks, self.score_avg)})
        return out

    def state_dict(self):
        return {**super().state_dict(), "score_avg": self.score_avg.tolist(), "clock": self.clock,
                "last_played": self.last_played.tolist()}

    def load_state_dict(self, state):
        super().load_state_dict(state)
        self.score_avg = np.asarray(state["score_avg"], float)
        self.clock, self.last_played = state["clock"], np.asarray(state["last_played"], int)


def column_kinds() -> list:
    """Every sampler's column kinds, in registration order: curriculum.csv's per-task columns."""
    return list(dict.fromkeys(k for cls in SAMPLERS.values() for k in cls.kinds))


def sampler_options(spec, where: str):
    """(name, options) of a stage's `sampler` (a name or a mapping with `name`), checked."""
    return checked_sampler(spec, where, {n: cls.options for n, cls in SAMPLERS.items()})


def checked_sampler(spec, where: str, known: Dict[str, Dict[str, tuple]]):
    """(name, the options given) of `<where>.sampler` (a name or a mapping with `name`), checked
    against known: sampler name -> {option: (default, test of a value, what is allowed)}; also
    the opponents' snapshot samplers (curriculum/pool.py)."""
    spec = {"name": spec} if isinstance(spec, str) else dict(spec or {})
    name = spec.pop("name", None)
    if name not in known:
        raise ConfigError(f"{where}.sampler={name!r}: unknown sampler; allowed: {', '.join(known)}")
    allowed = known[name]
    for key, value in spec.items():
        if key not in allowed:
            listed = ", ".join(["name", *allowed]) if allowed else "name (it has no options)"
            raise ConfigError(f"{where}.sampler.{key}: not an option of sampler {name!r}; its options: {listed}")
        if not allowed[key][1](value):
            raise ConfigError(f"{where}.sampler.{key}={value!r}: must be {allowed[key][2]}")
    return name, spec
