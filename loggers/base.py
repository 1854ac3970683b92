"""The logger seam: what the orchestrator tells a view of the run, and the registry.

metrics.csv, eval.csv and updates.csv are the source of truth; a logger is a view fed
the same rows as they are written:

    log.episode(row)        # one metrics.csv row
    log.evaluation(row)     # one eval.csv row
    log.update(row)         # one updates.csv row
    log.curriculum(row)     # one curriculum.csv row (a stage's task weights)
    log.close(summary)      # the run ended (finished, failed or pruned)
    log.stop()              # the run was stopped by a signal and will resume: flush the view

After a resume the orchestrator calls `rebuild(metrics, evals, updates, curriculum)` with the rows the
checkpoint kept, so a view holds every row exactly once (no step written twice).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List

from config_error import ConfigError


@dataclass
class LoggerConfig:
    name: str = "csv"  # csv | tensorboard
    steps_per_s_every: int = 100  # episodes between env-steps/s points


class Logger:
    """The CSV files are written by the orchestrator itself; this view adds nothing."""

    def __init__(self, cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict):
        self.cfg, self.run_dir = cfg, Path(run_dir)

    def episode(self, row: Dict) -> None: ...

    def evaluation(self, row: Dict) -> None: ...

    def update(self, row: Dict) -> None: ...

    def curriculum(self, row: Dict) -> None: ...

    def rebuild(self, metrics: List[Dict], evals: List[Dict], updates: List[Dict],
                curriculum: List[Dict] = ()) -> None: ...

    def close(self, summary: Dict) -> None: ...

    def stop(self) -> None: ...


LOGGERS: Dict[str, type] = {"csv": Logger}


def register(name: str):
    def wrap(cls):
        LOGGERS[name] = cls
        return cls
    return wrap


def validate_logger(cfg: LoggerConfig) -> LoggerConfig:
    if cfg.name not in LOGGERS:
        raise ConfigError(f"logger.name={cfg.name!r}: allowed {', '.join(sorted(LOGGERS))}")
    if cfg.steps_per_s_every < 1:
        raise ConfigError(f"logger.steps_per_s_every={cfg.steps_per_s_every}: must be >= 1")
    return cfg


def make_logger(cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict) -> Logger:
    """stages: (name, promotion window) of each stage, in order; config: the run's, flat."""
    return LOGGERS[validate_logger(cfg).name](cfg, run_dir, stages, config)
