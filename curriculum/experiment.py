"""The whole run's config (conf/config.yaml composes it) and its start-up validation."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from agents import agent_config
from curriculum.stages import CurriculumConfig, learned_counts, validate_curriculum
from config_error import ConfigError
from envs.config import EnvConfig, SimConfig, validate_env, validate_sim
from loggers.base import LoggerConfig, validate_logger
from curriculum.away import OpponentConfig, away_agent_config, validate_opponent
from rewards import RewardConfig

OBJECTIVES = ("auto", "eval", "train")
# Options added since runs were first published: a run whose saved config lacks the marker
# key predates them all, and these values reproduce what it did (today's defaults would not).
# A run made later but before agent.obs_norm existed used the stage-safe default, so that key
# is filled only when the marker is missing too.
INTRODUCED = [("env.history_obs", {"env.history_obs": False, "sim.stagger": False, "agent.obs_norm": "plain"})]


def fill_introduced(config) -> None:
    """Set, in a saved config (an OmegaConf node), the INTRODUCED values its run predates."""
    from omegaconf import OmegaConf
    absent = "<absent>"
    for marker, values in INTRODUCED:
        if OmegaConf.select(config, marker, default=absent) != absent:
            continue
        for key, value in values.items():
            if OmegaConf.select(config, key, default=absent) == absent:
                OmegaConf.update(config, key, value, force_add=True)


@dataclass
class EvalConfig:
    every: int = 500  # training episodes between evaluations; 0 turns evaluation off
    episodes: int = 32  # episodes per evaluation (run in parallel)
    greedy: bool = False  # true: the policy's mean action; false: sampled actions
    # the eval objective: the mean of the last this many evaluations (compare.py --final-evals),
    # so a search ranks trials on more than one noisy evaluation
    final_evals: int = 1
    # a fixed panel of defenders every evaluation plays on the final task (curriculum/evaluation.py):
    # entries {opponents: ..., opponent_speed: ..., name: ...}; [] = the final task as it is
    opponents: List[Any] = field(default_factory=list)


@dataclass
class TrialConfig:
    """Set by hydra/sweeper=optuna for each job (sweeps/trial_link.py); null outside sweeps."""
    study: Optional[str] = None
    storage: Optional[str] = None  # a journal file path or an RDB URL
    number: Optional[int] = None


@dataclass
class ExperimentConfig:
    env: EnvConfig = field(default_factory=EnvConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    # untyped here: each agent's own schema (agents/) checks it, so agent=ppo has PPO's keys
    agent: Dict[str, Any] = field(default_factory=lambda: {"name": "reinforce"})
    sim: SimConfig = field(default_factory=SimConfig)
    opponent: OpponentConfig = field(default_factory=OpponentConfig)  # the away learner (env.opponents: learn)
    eval: EvalConfig = field(default_factory=EvalConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    trial: TrialConfig = field(default_factory=TrialConfig)
    seed: int = 0
    checkpoint_every: int = 1000  # training episodes between checkpoints (and at each stage end)
    objective: str = "auto"  # auto: eval if evaluation is on, else train
    progress: bool = True  # the progress line on the terminal (never when not a TTY)
    resume: Optional[str] = None  # a run directory to continue (see README)


def register_schema() -> None:
    """conf/config.yaml's defaults start from this schema (stepwise_schema), so Hydra needs it
    registered before it composes: run.py at import, results/status.py before composing."""
    from hydra.core.config_store import ConfigStore
    ConfigStore.instance().store(name="stepwise_schema", node=ExperimentConfig)


def validate(cfg: ExperimentConfig) -> ExperimentConfig:
    validate_env(cfg.env)
    validate_sim(cfg.sim)
    attackers = agent_config(cfg.agent)
    validate_opponent(cfg.opponent)
    validate_logger(cfg.logger)
    validate_curriculum(cfg.curriculum, cfg.env)
    counts = set(learned_counts(cfg.curriculum, cfg.env)) - {0}
    away = away_agent_config(cfg.agent, cfg.opponent.agent)
    if len(counts) > 1 and (not away.shared_policy or getattr(away, "centralized_critic", False)):
        raise ConfigError(f"stages with {' and '.join(map(str, sorted(counts)))} learned defenders: the away learner "
                          "then needs one network for any number of them (opponent.agent.shared_policy true, "
                          "no centralized_critic)")
    if cfg.sim.cross_cpu:
        for key, agent in (("agent", attackers), ("opponent.agent", away if cfg.opponent.agent else None)):
            if agent is not None and not agent.fused:
                raise ConfigError(f"sim.cross_cpu=true needs {key}.fused=true: the unfused optimizers take "
                                  "their square roots from instructions each CPU maker approximates its own way")
    if cfg.objective not in OBJECTIVES:
        raise ConfigError(f"objective={cfg.objective!r}: allowed {', '.join(OBJECTIVES)}")
    if cfg.objective == "eval" and cfg.eval.every <= 0:
        raise ConfigError("objective=eval needs eval.every > 0")
    if cfg.eval.every < 0 or cfg.eval.episodes < 1:
        raise ConfigError(f"eval.every={cfg.eval.every}, eval.episodes={cfg.eval.episodes}: "
                          "every must be >= 0 and episodes >= 1")
    if cfg.eval.final_evals < 1:
        raise ConfigError(f"eval.final_evals={cfg.eval.final_evals}: must be >= 1 (the objective's "
                          "number of last evaluations)")
    from curriculum.evaluation import panel
    panel(cfg)
    if cfg.checkpoint_every < 1:
        raise ConfigError(f"checkpoint_every={cfg.checkpoint_every}: must be >= 1")
    return cfg


def saved_node(run_dir: Path, where: str):
    """The config a run directory was made with (.hydra/config.yaml) as a typed OmegaConf node,
    with the INTRODUCED options it predates; `where` starts the message when it is missing or
    names an option this version lacks."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from curriculum.run_dir import CONFIG_BYTES, RunDirError, inside
    saved = Path(run_dir) / ".hydra" / "config.yaml"
    if not saved.exists():
        raise RunDirError(f"{where}: {saved} is missing, so the run's config is unknown")
    config = load_yaml(inside(saved, run_dir, where, CONFIG_BYTES), where)
    fill_introduced(config)
    try:
        return OmegaConf.merge(OmegaConf.structured(ExperimentConfig), config)
    except OmegaConfBaseException as e:
        key = getattr(e, "full_key", None) or "?"
        raise ConfigError(f"{where}: its config has {key}, which this version of stepwise does not "
                          f"know; remove it from a copy of {saved} if the run did not depend on it") from None


def load_yaml(path: Path, where: str):
    """A config file as an OmegaConf mapping. OmegaConf's loader is YAML's safe loader (no tags
    that build objects); a file that is not a mapping of options is one RunDirError."""
    import yaml
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from curriculum.run_dir import RunDirError
    try:
        config = OmegaConf.load(path)
    except (yaml.YAMLError, OmegaConfBaseException, UnicodeDecodeError) as e:
        raise RunDirError(f"{where}: {path} is not a valid config file ({str(e).splitlines()[0][:120]})") from None
    if not isinstance(config, DictConfig):
        raise RunDirError(f"{where}: {path} is not a mapping of options")
    return config


def saved_config(run_dir: Path, where: str) -> ExperimentConfig:
    """saved_node as an ExperimentConfig (resume, replay)."""
    from omegaconf import OmegaConf
    return OmegaConf.to_object(saved_node(run_dir, where))
