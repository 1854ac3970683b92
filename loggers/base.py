"""The logger seam: what the orchestrator tells a view of the run, and the registry.

metrics.csv, eval.csv and updates.csv are the source of truth; a logger is a view fed
the same rows as they are written:

    log.episode(row)        # one metrics.csv row
    log.evaluation(row)     # one eval.csv row
    log.update(row)         # one updates.csv row
    log.curriculum(row)     # one curriculum.csv row (a stage's task weights)
    log.flush()             # a checkpoint is being written: what the view buffers goes out now
    log.close(summary)      # the run ended (finished, failed or pruned)
    log.stop()              # the run was stopped by a signal and will resume: flush the view

Several views at once: `logger.views=[tensorboard,mlflow]` (beside `logger.name`'s), fed alike by `Views`.

After a resume the orchestrator calls `rebuild(metrics, evals, updates, curriculum)` with the rows the
checkpoint kept, so a view holds every row exactly once (no step written twice).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from config_error import ConfigError


@dataclass
class LoggerConfig:
    name: str = "csv"  # csv | tensorboard | mlflow | wandb: the view (the logger=... preset)
    views: List[str] = field(default_factory=list)  # more views beside it: logger.views=[tensorboard,mlflow]
    steps_per_s_every: int = 100  # episodes between env-steps/s points
    tracking_uri: Optional[str] = None  # mlflow: a server or database; null: sqlite in the run directory
    experiment: str = "stepwise"  # mlflow: the experiment the run is logged under; wandb: the project
    mode: str = "offline"  # wandb: offline (files in the run directory, `wandb sync` later) | online
    entity: Optional[str] = None  # wandb: the team or user (null: the logged-in user's default)


class Logger:
    """The CSV files are written by the orchestrator itself; this view adds nothing."""

    def __init__(self, cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict,
                 per_task: tuple = ()):
        self.cfg, self.run_dir = cfg, Path(run_dir)
        self.per_task = tuple(f"{k}_" for k in per_task)  # curriculum.csv's per-task column kinds

    def episode(self, row: Dict) -> None: ...

    def evaluation(self, row: Dict) -> None: ...

    def update(self, row: Dict) -> None: ...

    def curriculum(self, row: Dict) -> None: ...

    def rebuild(self, metrics: List[Dict], evals: List[Dict], updates: List[Dict],
                curriculum: List[Dict] = ()) -> None: ...

    def flush(self) -> None: ...

    def close(self, summary: Dict) -> None: ...

    def stop(self) -> None: ...


class Views(Logger):
    """Several views fed the same rows, in the order chosen."""

    def __init__(self, views: List[Logger]):
        self.views = views

    def episode(self, row):
        for v in self.views:
            v.episode(row)

    def evaluation(self, row):
        for v in self.views:
            v.evaluation(row)

    def update(self, row):
        for v in self.views:
            v.update(row)

    def curriculum(self, row):
        for v in self.views:
            v.curriculum(row)

    def rebuild(self, metrics, evals, updates, curriculum=()):
        for v in self.views:
            v.rebuild(metrics, evals, updates, curriculum)

    def flush(self):
        for v in self.views:
            v.flush()

    def close(self, summary):
        for v in self.views:
            v.close(summary)

    def stop(self):
        for v in self.views:
            v.stop()


LOGGERS: Dict[str, type] = {"csv": Logger}
MODES = ("offline", "online")  # logger.mode (wandb)


def register(name: str):
    def wrap(cls):
        LOGGERS[name] = cls
        return cls
    return wrap


def view_names(cfg: LoggerConfig) -> List[str]:
    """`name`'s view, then `views`', each once; csv only when nothing else (its files are always written)."""
    names = list(dict.fromkeys([cfg.name, *cfg.views]))
    return [n for n in names if n != "csv"] or ["csv"]


def validate_logger(cfg: LoggerConfig) -> LoggerConfig:
    if cfg.name not in LOGGERS:
        raise ConfigError(f"logger.name={cfg.name!r}: allowed {', '.join(sorted(LOGGERS))}")
    for name in cfg.views:
        if name not in LOGGERS:
            raise ConfigError(f"logger.views: {name!r}: allowed {', '.join(sorted(LOGGERS))}")
    if cfg.mode not in MODES:
        raise ConfigError(f"logger.mode={cfg.mode!r}: allowed {', '.join(MODES)}")
    if cfg.steps_per_s_every < 1:
        raise ConfigError(f"logger.steps_per_s_every={cfg.steps_per_s_every}: must be >= 1")
    return cfg


def make_logger(cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict, per_task: tuple = ()) -> Logger:
    """stages: (name, promotion window) of each stage, in order; config: the run's, flat;
    per_task: the kinds of curriculum.csv's per-task columns (weight, fast, ...: `<kind>_<task>`)."""
    validate_logger(cfg)
    views = []
    for name in view_names(cfg):
        try:
            views.append(LOGGERS[name](cfg, run_dir, stages, config, per_task))
        except ConfigError:
            raise
        except Exception as e:  # a view that cannot start says so before training, in one line
            first = (str(e).strip().splitlines() or [type(e).__name__])[0][:200]
            raise ConfigError(f"logger={name}: cannot start ({type(e).__name__}: {first})") from None
    return views[0] if len(views) == 1 else Views(views)
