"""Curriculum config: an ordered mapping of named stages, validated before training."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Dict

from config_error import ConfigError

from curriculum.promotion import COMBINE, RULES, active
from curriculum.samplers import sampler_options
from envs.config import TASK_KEYS as ENV_TASK_KEYS, EnvConfig, model_config, validate_env

# a stage's keys besides its promotion rules' options (curriculum/promotion.py adds those)
BASE_FIELDS = [
    ("env", Dict[str, Any], field(default_factory=dict)),  # overrides of the env config
    ("reward", Dict[str, float], field(default_factory=dict)),  # term name -> weight overrides
    # name -> {env: overrides, reward: weight overrides, weight: w}: a stage of several tasks
    ("tasks", Dict[str, Any], field(default_factory=dict)),
    ("sampler", Any, None),  # curriculum/samplers.py; null: fixed (one task) or mixture (tasks)
    ("rehearse", float, 0.0),  # share of resets that play the earlier stages' tasks instead
    ("combine", str, "any"),
]
TASK_KEYS = ("env", "reward", "weight")
StageConfig = dataclasses.make_dataclass(
    "StageConfig", BASE_FIELDS + [(k, typ, default) for r in RULES.values() for k, (typ, default) in r.options.items()])
StageConfig.__module__ = __name__  # pickled by reference (joblib's workers import it from here)
STAGE_KEYS = tuple(f.name for f in dataclasses.fields(StageConfig))
# keys a stage gained after runs were published; at their default they are not part of a run's
# identity (curriculum/restart.py), so those runs still resume and skip as before
LATER_STAGE_KEYS = {"tasks": {}, "sampler": None, "rehearse": 0.0, "total_episodes": None}


@dataclass
class Task:
    """One task of a stage, resolved: its name, scenario, reward overrides and weight."""
    name: str
    env: EnvConfig
    reward: Dict[str, float]
    weight: float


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
        return n if not n else max(1, int(round(n * cfg.episodes_scale)))
    counts = [k for r in RULES.values() for k in r.counts]
    return [(name, dataclasses.replace(s, **{k: scale(getattr(s, k)) for k in counts}))
            for name, s in cfg.stages.items()]


def ends_by(cfg: CurriculumConfig) -> list:
    """(name, stage, most) per stage: `most` is the run's episodes when the stage has ended at the
    latest (its `episodes`, else `max_episodes`, after the stages before; `total_episodes` caps it)."""
    out, most = [], 0
    for name, s in scaled_stages(cfg):
        own = s.episodes if s.episodes is not None else s.max_episodes
        if s.total_episodes is not None:
            most = s.total_episodes if own is None else min(s.total_episodes, most + own)
        else:
            most += own
        out.append((name, s, most))
    return out


def planned_episodes(cfg: CurriculumConfig) -> int:
    """Episodes the curriculum runs at most: a stage ended by a threshold may end sooner."""
    return ends_by(cfg)[-1][2]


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


def stage_tasks(base: EnvConfig, stage, name: str) -> list:
    """The stage's own tasks, in declared order (the last is what evaluation plays when this
    is the final stage); a stage without `tasks` is one task named after the stage."""
    where = f"curriculum.stages.{name}"
    if not stage.tasks:
        return [Task(name, stage_env(base, stage, name), dict(stage.reward), 1.0)]
    common = apply_overrides(base, dict(stage.env), f"{where}.env")
    out = []
    for tname, spec in stage.tasks.items():
        spec = dict(spec or {})
        unknown = sorted(set(spec) - set(TASK_KEYS))
        if unknown:
            raise ConfigError(f"{where}.tasks.{tname}.{unknown[0]}: unknown task key; allowed: {', '.join(TASK_KEYS)}")
        weight = spec.get("weight", 1.0)
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight >= 0:
            raise ConfigError(f"{where}.tasks.{tname}.weight={weight!r}: must be a number >= 0")
        env = apply_overrides(common, dict(spec.get("env") or {}), f"{where}.tasks.{tname}.env")
        try:
            env = validate_env(env)
        except ConfigError as e:
            raise ConfigError(f"{where}.tasks.{tname}: {e}") from None
        out.append(Task(tname, env, {**dict(stage.reward), **dict(spec.get("reward") or {})}, float(weight)))
    if not sum(t.weight for t in out) > 0:
        raise ConfigError(f"{where}.tasks: the weights sum to {sum(t.weight for t in out)}; they must sum to a positive number")
    return out


def same_model(tasks: list, where: str) -> None:
    """The tasks an environment of one stage may play share one compiled model."""
    try:
        model_config([t.env for t in tasks])
    except ValueError as e:
        raise ConfigError(f"{where}: tasks of one stage (rehearsed ones included) may differ only in "
                          f"{', '.join(k for k in ENV_TASK_KEYS if k != 'name')}; env.{e} differs") from None


def external(tasks: list, where: str) -> tuple:
    """(kind, count) for these tasks (a stage's, rehearsed ones included): kind is the opponent
    run.py plays their defenders with from the defenders' own observations (`learn`: the away
    learner, `saved`: a finished run's), None for scripted ones; count how many defenders it
    plays. That player acts in every environment of the stage (its actions count only in its own
    tasks; scripted tasks may sit beside them), so its tasks have one kind and one defender
    count, and every slot of a task is alike."""
    from opponents import resolve
    learned, names = {}, set()
    for t in tasks:
        slots = resolve(t.env.opponents, t.env.opponent_speed, t.env.defenders, t.env.max_defenders, where)
        kinds = {s.learned for s in slots}
        if len(kinds) > 1:
            raise ConfigError(f"{where}: task {t.name!r} has learned and scripted defenders; `learn` plays "
                              "every defender of a task (give env.opponents: learn)")
        learned[t.name] = (True in kinds, t.env.defenders)
        names |= {s.name for s in slots if s.learned}
    if len(names) > 1:
        raise ConfigError(f"{where}: `learn` and `saved` defenders in one stage; a stage plays one of them")
    counts = {d for k, d in learned.values() if k}
    if len(counts) > 1:
        raise ConfigError(f"{where}: learned defenders in tasks of {sorted(counts)} defenders; in one stage "
                          "the away learner plays one defender count")
    return (names.pop(), counts.pop()) if names else (None, 0)


def learned_count(tasks: list, where: str) -> int:
    """How many defenders the away learner (`learn`) plays in these tasks; 0: none."""
    kind, count = external(tasks, where)
    return count if kind == "learn" else 0


def learned_counts(cfg: CurriculumConfig, base: EnvConfig) -> list:
    """Per stage (its own tasks), how many defenders the away learner plays (0: none)."""
    return [learned_count(stage_tasks(base, s, n), f"curriculum.stages.{n}") for n, s in scaled_stages(cfg)]


def stage_sampler(stage, where: str):
    """(name, options) of the stage's sampler; null means fixed for one task, else mixture."""
    spec = stage.sampler if stage.sampler is not None else ("mixture" if stage.tasks else "fixed")
    return sampler_options(spec, where)


def validate_curriculum(cfg: CurriculumConfig, base_env: EnvConfig) -> None:
    if not cfg.stages:
        raise ConfigError("curriculum.stages is empty: a curriculum needs at least one stage")
    if not cfg.episodes_scale > 0:
        raise ConfigError(f"curriculum.episodes_scale={cfg.episodes_scale}: must be > 0")
    earlier = []
    for name, s in cfg.stages.items():
        where = f"curriculum.stages.{name}"
        rules = active(s)
        if not any(r.ends for r in rules):
            ending = [r.name for r in RULES.values() if r.ends]
            raise ConfigError(f"{where}: set {' or '.join(ending)}, so the stage is sure to end")
        for r in rules:
            r.check(s, where)
        if s.combine not in COMBINE:
            raise ConfigError(f"{where}.combine={s.combine!r}: allowed {', '.join(COMBINE)}")
        tasks = stage_tasks(base_env, s, name)
        sampler = stage_sampler(s, where)[0]
        if sampler == "fixed" and len(tasks) > 1:
            raise ConfigError(f"{where}.sampler=fixed plays one task; the stage has {len(tasks)} (use mixture)")
        if isinstance(s.rehearse, bool) or not isinstance(s.rehearse, (int, float)) or not 0.0 <= s.rehearse < 1.0:
            raise ConfigError(f"{where}.rehearse={s.rehearse!r}: must be in [0, 1) (the share of resets "
                              "that play an earlier stage's task)")
        if s.rehearse > 0 and not earlier:
            raise ConfigError(f"{where}.rehearse={s.rehearse}: the first stage has no earlier tasks to rehearse")
        same_model(tasks + (earlier if s.rehearse > 0 else []), where)
        learned_count(tasks + (earlier if s.rehearse > 0 else []), where)
        earlier += tasks
    before = 0
    for name, s, most in ends_by(cfg):
        if s.total_episodes is not None and before >= s.total_episodes:
            raise ConfigError(f"curriculum.stages.{name}.total_episodes={s.total_episodes}: the stages before it "
                              f"may take {before} episodes (their episodes or max_episodes, times episodes_scale); "
                              f"it must be above that, so the budget leaves this stage episodes to play")
        before = most
