"""Scenario configuration: what conf/env/*.yaml holds, validated at start-up."""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any, List, Optional

from config_error import ConfigError

SUCCESS_RULES = ("goal", "goal_after_all_touched")
BALL_OUT_RULES = ("throw_in", "end")


@dataclass
class Region:
    """An axis-aligned box on the pitch (metres) and a heading range (radians, 0 = +x,
    towards the opponents' goal)."""
    x: List[float] = field(default_factory=lambda: [-1.0, 1.0])
    y: List[float] = field(default_factory=lambda: [-1.0, 1.0])
    heading: List[float] = field(default_factory=lambda: [0.0, 0.0])


@dataclass
class StartConfig:
    attackers: Region = field(default_factory=Region)
    # A region of its own for attacker 1 (e.g. set up for a pass); null: `attackers`.
    second_attacker: Optional[Region] = None
    defenders: Region = field(default_factory=Region)
    ball: Region = field(default_factory=Region)
    # Put the ball in front of attacker 0 instead of sampling it from `ball`.
    ball_at_attacker: bool = False
    ball_offset: float = 0.9  # metres in front of attacker 0 when ball_at_attacker
    min_separation: float = 1.6  # metres between any two walkers' centres


@dataclass
class EnvConfig:
    name: str = "env3"
    defenders: int = 2
    # Observation slots for defenders: the same in every stage so weights carry over.
    max_defenders: int = 2
    success: str = "goal_after_all_touched"
    pin_defenders: bool = False
    ball_out: str = "throw_in"
    time_limit: float = 10.0
    control_timestep: float = 0.1  # one decision held for 20 physics steps (dm_control: 0.025)
    physics_timestep: float = 0.005
    # the observation ends with own touched flag, teammate's, and the time limit's fraction left;
    # false: the 77-number layout of the first published runs
    history_obs: bool = True
    pitch_size: List[float] = field(default_factory=lambda: [12.0, 9.0])
    # the defenders' policy (opponents/): one name for all, or one entry per defender slot
    opponents: Any = "still"
    opponent_speed: float = 1.0  # scales every opponent's roll and steer that sets no speed of its own
    start: StartConfig = field(default_factory=StartConfig)

    @property
    def max_steps(self) -> int:
        return int(round(self.time_limit / self.control_timestep))

    @property
    def substeps(self) -> int:
        return int(round(self.control_timestep / self.physics_timestep))


def _check_range(key: str, pair, lo=None) -> None:
    if len(pair) != 2 or pair[0] > pair[1]:
        raise ConfigError(f"env.{key}={list(pair)}: expected [low, high] with low <= high")


def validate_env(cfg: EnvConfig) -> EnvConfig:
    """Raise ConfigError naming the first bad value."""
    if cfg.success not in SUCCESS_RULES:
        raise ConfigError(f"env.success={cfg.success!r}: allowed {', '.join(SUCCESS_RULES)}")
    if cfg.ball_out not in BALL_OUT_RULES:
        raise ConfigError(f"env.ball_out={cfg.ball_out!r}: allowed {', '.join(BALL_OUT_RULES)}")
    if not 0 <= cfg.max_defenders <= 4:
        raise ConfigError(f"env.max_defenders={cfg.max_defenders}: allowed 0..4")
    if not 0 <= cfg.defenders <= cfg.max_defenders:
        raise ConfigError(
            f"env.defenders={cfg.defenders}: allowed 0..env.max_defenders ({cfg.max_defenders})")
    for key in ("time_limit", "control_timestep", "physics_timestep"):
        if not getattr(cfg, key) > 0:
            raise ConfigError(f"env.{key}={getattr(cfg, key)}: must be > 0 (seconds)")
    ratio = cfg.control_timestep / cfg.physics_timestep
    if abs(ratio - round(ratio)) > 1e-6:
        raise ConfigError(
            f"env.control_timestep={cfg.control_timestep}: must be a whole multiple of "
            f"env.physics_timestep={cfg.physics_timestep} (e.g. 0.025, 0.05, 0.1)")
    if len(cfg.pitch_size) != 2 or min(cfg.pitch_size) <= 0:
        raise ConfigError(f"env.pitch_size={list(cfg.pitch_size)}: expected [half_length, half_width] > 0")
    from opponents import resolve
    resolve(cfg.opponents, cfg.opponent_speed, cfg.defenders, cfg.max_defenders)
    for who in ("attackers", "second_attacker", "defenders", "ball"):
        region = getattr(cfg.start, who)
        if region is None:
            continue
        for axis in ("x", "y", "heading"):
            _check_range(f"start.{who}.{axis}", getattr(region, axis))
    return cfg


# What the tasks of one stage may set differently: one compiled model serves them all (it has
# the most defenders any of them has; envs/scene.py takes an absent one off the pitch).
TASK_KEYS = ("name", "defenders", "start", "opponents", "opponent_speed")


def model_config(tasks: List[EnvConfig]) -> EnvConfig:
    """The scenario compiled for a stage's tasks: the first task with the most defenders any
    task has. The tasks must agree on every key but TASK_KEYS; a ValueError names the first."""
    first = tasks[0]
    for t in tasks[1:]:
        for f in fields(EnvConfig):
            if f.name not in TASK_KEYS and getattr(t, f.name) != getattr(first, f.name):
                raise ValueError(f.name)
    return replace(first, defenders=max(t.defenders for t in tasks))


BACKENDS = ("batch", "composer")


@dataclass
class SimConfig:
    backend: str = "batch"
    num_envs: int = 32
    nthread: int = 2  # MuJoCo's threads across environments
    torch_threads: int = 1  # the learner's; more fight MuJoCo's threads for the cores
    # a new stage's environments start their first episode at random points of the time limit,
    # so episodes do not all end in the same step (lockstep rollouts, evaluations off the grid)
    stagger: bool = True
    # the cross-CPU mode: MKL's cross-vendor branch (curriculum/kernels.py); with agent.fused=true
    # a run's rows are the same on Intel and AMD CPUs (docs/reference/run.md, "Across machines")
    cross_cpu: bool = False


def validate_sim(cfg: SimConfig) -> SimConfig:
    if cfg.backend not in BACKENDS:
        raise ConfigError(f"sim.backend={cfg.backend!r}: allowed {', '.join(BACKENDS)}")
    if cfg.num_envs < 1:
        raise ConfigError(f"sim.num_envs={cfg.num_envs}: must be >= 1")
    if cfg.nthread < 1 or cfg.torch_threads < 1:
        raise ConfigError(f"sim.nthread={cfg.nthread}, sim.torch_threads={cfg.torch_threads}: must be >= 1")
    return cfg
