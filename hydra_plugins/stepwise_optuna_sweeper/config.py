"""The sweeper's options (conf/hydra/sweeper/optuna.yaml extends this schema, so a wrong key is an error)."""
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore


@dataclass
class SamplerConf:
    name: str = "tpe"  # tpe | random | cmaes | grid | nsga2
    seed: Optional[int] = None
    options: Dict[str, Any] = field(default_factory=dict)  # keyword arguments of the Optuna sampler


@dataclass
class PrunerConf:
    name: str = "none"  # none | median | percentile | successive_halving | hyperband | threshold
    options: Dict[str, Any] = field(default_factory=dict)  # keyword arguments of the Optuna pruner


@dataclass
class OptunaSweeperConf:
    _target_: str = "hydra_plugins.stepwise_optuna_sweeper.optuna_sweeper.OptunaSweeper"
    study_name: str = "stepwise"
    storage: Optional[str] = None  # null: <sweep dir>/optuna.journal; a file path; or an RDB URL
    heartbeat: int = 60  # RDB only: seconds between running trials' heartbeats; silent for 2x this = failed
    direction: Any = "maximize"  # or a list, one per metric, for a multi-objective study
    metrics: List[str] = field(default_factory=lambda: ["objective"])  # summary.json keys
    n_trials: int = 20  # trials in the study in all, counting earlier sweeps and other processes
    n_jobs: int = 1  # trials launched together in one launcher batch
    workers: int = 1  # sweeper processes on this machine sharing the study: steady state (workers.py)
    sampler: SamplerConf = field(default_factory=SamplerConf)
    pruner: PrunerConf = field(default_factory=PrunerConf)
    params: Dict[str, str] = field(default_factory=dict)  # key -> search space in Hydra's grammar


ConfigStore.instance().store(group="hydra/sweeper", name="optuna_schema", node=OptunaSweeperConf,
                             provider="stepwise")
