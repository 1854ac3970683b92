"""Promotion rules: when a stage ends. Each rule is a registered class, like rewards/terms.py's
terms; its options are stage keys (curriculum/stages.py builds StageConfig from RULES), and
the first option switches it on (a stage that sets `threshold` uses the threshold rule).

  episodes      promote after this many episodes in the stage
  threshold     promote when the success rate over the last `window` episodes of the stage's
                own tasks reaches it, once at least max(min_episodes, window) episodes were played
  max_episodes  promote anyway after this many (a cap: it holds whatever `combine` says)
  total_episodes  promote when the run has played this many episodes in all, earlier stages'
                included: a final stage with it fills a fixed budget whenever earlier ones promote

`combine: any` promotes on the first rule that holds; `combine: all` needs every rule that is
on and not a cap. A new rule is one class here (and a yaml that sets its key).
"""
from __future__ import annotations

from collections import deque
from typing import Dict, Optional

from config_error import ConfigError
from curriculum.registry import registrar

RULES: Dict[str, type] = {}
COMBINE = ("any", "all")


rule = registrar(RULES)


class Rule:
    name = ""
    options: Dict[str, tuple] = {}  # stage key -> (type, default); the first key switches the rule on
    counts: tuple = ()  # options that count episodes (times curriculum.episodes_scale)
    ends = False  # on its own it is sure to end a stage
    cap = False

    @classmethod
    def on(cls, stage) -> bool:
        return getattr(stage, next(iter(cls.options))) is not None

    @staticmethod
    def holds(stage, p: "Promotion") -> bool:
        raise NotImplementedError

    @staticmethod
    def check(stage, where: str) -> None:
        """Raise ConfigError naming a bad option value."""


def _at_least_one(stage, where, *keys):
    for key in keys:
        v = getattr(stage, key)
        if v is not None and v < 1:
            raise ConfigError(f"{where}.{key}={v}: must be >= 1")


@rule("threshold")
class Threshold(Rule):
    options = {"threshold": (Optional[float], None), "window": (int, 100), "min_episodes": (int, 0)}
    counts = ("min_episodes",)

    @staticmethod
    def holds(stage, p):
        return p.count >= max(stage.min_episodes, stage.window) and p.success_rate() >= stage.threshold

    @staticmethod
    def check(stage, where):
        _at_least_one(stage, where, "window")
        if not 0.0 <= stage.threshold <= 1.0:
            raise ConfigError(f"{where}.threshold={stage.threshold}: must be in [0, 1]")


@rule("episodes")
class Episodes(Rule):
    options = {"episodes": (Optional[int], None)}
    counts = ("episodes",)
    ends = True

    @staticmethod
    def holds(stage, p):
        return p.count >= stage.episodes

    @staticmethod
    def check(stage, where):
        _at_least_one(stage, where, "episodes")


@rule("max_episodes")
class MaxEpisodes(Rule):
    options = {"max_episodes": (Optional[int], None)}
    counts = ("max_episodes",)
    ends = cap = True

    @staticmethod
    def holds(stage, p):
        return p.count >= stage.max_episodes

    @staticmethod
    def check(stage, where):
        _at_least_one(stage, where, "max_episodes")
        if stage.min_episodes > stage.max_episodes:
            raise ConfigError(f"{where}.min_episodes={stage.min_episodes} is above max_episodes={stage.max_episodes}")


@rule("total_episodes")
class TotalEpisodes(Rule):
    options = {"total_episodes": (Optional[int], None)}
    counts = ("total_episodes",)
    ends = True

    @staticmethod
    def holds(stage, p):
        return p.before + p.count >= stage.total_episodes

    @staticmethod
    def check(stage, where):
        _at_least_one(stage, where, "total_episodes")


def active(stage) -> list:
    return [r for r in RULES.values() if r.on(stage)]


class Promotion:
    """A stage's promotion state: episodes counted (all of the stage's, rehearsal included:
    they are its budget) and the success window (its own tasks' episodes only)."""

    def __init__(self, stage, before: int = 0):
        self.stage = stage
        self.rules = active(stage)
        self.window = deque(maxlen=stage.window)
        self.count = 0
        self.before = before  # the run's episodes before this stage (total_episodes counts from 0)

    def success_rate(self) -> float:
        return sum(self.window) / len(self.window) if self.window else 0.0

    def add(self, success: bool, own: bool = True) -> Optional[str]:
        """Count one finished episode; return the rule(s) that promote now, or None."""
        self.count += 1
        if own:
            self.window.append(bool(success))
        held = [r.name for r in self.rules if not r.cap and r.holds(self.stage, self)]
        wanted = [r.name for r in self.rules if not r.cap]
        if self.stage.combine == "all" and len(wanted) > 1:
            if len(held) == len(wanted):
                return "+".join(sorted(held))
        elif held:
            return held[0]
        for r in self.rules:
            if r.cap and r.holds(self.stage, self):
                return r.name
        return None

    def state_dict(self) -> dict:
        return {"window": list(self.window), "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.window.extend(state["window"])
        self.count = state["count"]
