"""TensorBoard event files in <run dir>/tensorboard/, written with torch's SummaryWriter: the
scalars of loggers/scalars.py, and the run's config as hparams with the final objective (at the end).
"""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Dict, List

from loggers.base import LoggerConfig, register
from loggers.scalars import ScalarView

HPARAM_TYPES = (int, float, str, bool)


@register("tensorboard")
class TensorBoardLogger(ScalarView):

    def __init__(self, cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict, per_task: tuple = ()):
        super().__init__(cfg, run_dir, stages, config, per_task)
        self.dir = self.run_dir / "tensorboard"
        self.config = {k: v for k, v in config.items() if isinstance(v, HPARAM_TYPES)}
        self._open()

    def _open(self) -> None:
        from torch.utils.tensorboard import SummaryWriter  # imported here: only this view needs it
        self.writer = SummaryWriter(log_dir=str(self.dir), flush_secs=30)

    def scalar(self, tag: str, value: float, step: int) -> None:
        self.writer.add_scalar(tag, value, step)

    def text(self, tag: str, text: str, step: int) -> None:
        self.writer.add_text(tag, text, step)

    def rebuild(self, metrics, evals, updates, curriculum=()) -> None:
        """Write the view again from the rows the checkpoint kept: nothing from the run's
        lost tail remains, nothing is written twice."""
        self.writer.close()
        shutil.rmtree(self.dir, ignore_errors=True)
        self._open()
        self.replay(metrics, evals, updates, curriculum)
        self.writer.flush()

    def flush(self) -> None:
        self.writer.flush()

    def stop(self) -> None:
        self.writer.flush()

    def close(self, summary: Dict) -> None:
        metrics = {f"result/{k}": float(summary[k]) for k in ("objective", "final_success_rate", "episodes")
                   if isinstance(summary.get(k), (int, float))}
        self.writer.add_hparams(self.config, metrics, run_name=".")
        self.writer.close()
