"""Curriculum config: an ordered mapping of named stages, validated before training."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

from config_error import ConfigError

from envs.config import EnvConfig, validate_env

STAGE_KEYS = ("env", "reward", "episodes", "threshold", "window", "min_episodes", "max_episodes", "combine")


@dataclass
class StageConfig:
    env: Dict[str, Any] = field(default_factory=dict)  # overrides of the env config
    reward: Dict[str, float] = field(default_factory=dict)  # term name -> weight overrides
    episodes: Optional[int] = None
    threshold: Optional[float] = None
    window: int = 100
    min_episodes: int = 0
    max_episodes: Optional[int] = None
    combine: str = "any"


@dataclass
class CurriculumConfig:
    name: str = "three_stage"
    stages: Dict[str, StageConfig] = field(default_factory=dict)
    reset_optimizer: bool = False  # between stages; weights always carry over
    episodes_scale: float = 1.0  # every stage's episode counts times this: a study at a fraction of its budget


def scaled_stages(cfg: CurriculumConfig):
    """(name, stage) pairs with episodes, min_episodes and max_episodes times episodes_scale
    (rounded, at least 1), so conditions of equal budget stay equal."""
    def scale(n):
        return n if n is None else max(1, int(round(n * cfg.episodes_scale)))
    return [(name, dataclasses.replace(s, episodes=scale(s.episodes), max_episodes=scale(s.max_episodes),
                                       min_episodes=scale(s.min_episodes) if s.min_episodes else 0))
            for name, s in cfg.stages.items()]


def apply_overrides(base, overrides: Dict[str, Any], where: str):
    """A copy of dataclass `base` with nested `overrides`; unknown keys are errors."""
    changes = {}
    names = [f.name for f in dataclasses.fields(base)]
    for key, value in overrides.items():
        if key not in names:
            raise ConfigError(f"{where}.{key}: the scenario has no option {key!r}; it has: {', '.join(names)}")
        current = getattr(base, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            value = apply_overrides(current, value, f"{where}.{key}")
        changes[key] = value
    return dataclasses.replace(base, **changes)


def stage_env(base: EnvConfig, stage: StageConfig, name: str) -> EnvConfig:
    cfg = apply_overrides(base, dict(stage.env), f"curriculum.stages.{name}.env")
    try:
        return validate_env(cfg)
    except ConfigError as e:
        raise ConfigError(f"curriculum.stages.{name}: {e}") from None


def check_stage_keys(stages) -> None:
    """Stage keys as written (a mapping of mappings): typed configs drop unknown ones silently."""
    for name, stage in stages.items():
        unknown = sorted(set(stage) - set(STAGE_KEYS))
        if unknown:
            raise ConfigError(f"curriculum.stages.{name}.{unknown[0]}: unknown stage key; "
                              f"allowed: {', '.join(STAGE_KEYS)}")


def validate_curriculum(cfg: CurriculumConfig, base_env: EnvConfig) -> None:
    if not cfg.stages:
        raise ConfigError("curriculum.stages is empty: a curriculum needs at least one stage")
    if not cfg.episodes_scale > 0:
        raise ConfigError(f"curriculum.episodes_scale={cfg.episodes_scale}: must be > 0")
    for name, s in cfg.stages.items():
        where = f"curriculum.stages.{name}"
        if s.episodes is None and s.max_episodes is None:
            raise ConfigError(f"{where}: set episodes or max_episodes, so the stage is sure to end")
        for key in ("episodes", "max_episodes", "window"):
            v = getattr(s, key)
            if v is not None and v < 1:
                raise ConfigError(f"{where}.{key}={v}: must be >= 1")
        if s.threshold is not None and not 0.0 <= s.threshold <= 1.0:
            raise ConfigError(f"{where}.threshold={s.threshold}: must be in [0, 1]")
        if s.max_episodes is not None and s.min_episodes > s.max_episodes:
            raise ConfigError(f"{where}.min_episodes={s.min_episodes} is above max_episodes={s.max_episodes}")
        if s.combine not in ("any", "all"):
            raise ConfigError(f"{where}.combine={s.combine!r}: allowed any, all")
        stage_env(base_env, s, name)
