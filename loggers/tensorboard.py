"""TensorBoard event files in <run dir>/tensorboard/, written with torch's SummaryWriter.

Tags (x axis in brackets):
  train/success, train/return, train/shaping, train/extrinsic, train/length  [episode]
  curriculum/stage (index), curriculum/success_over_window (the promotion rule's state)  [episode]
  curriculum/stage_name (text, at each stage's first episode)  [episode]
  perf/env_steps_per_s (every `steps_per_s_every` episodes)  [episode]
  eval/success_rate, eval/mean_return  [episode];  eval/success_rate_final_stage  [final-stage episode]
  agent/<stat> for every column of updates.csv  [update number]
  curriculum/weight_<task> (and fast_/slow_ of learning_progress, success_ of learnability)
      per curriculum.csv row  [episode]
  hparams: the run's config with the final objective (at the end)
"""
from __future__ import annotations

import math
import shutil
from collections import deque
from pathlib import Path
from typing import Dict, List

from curriculum.samplers import column_kinds
from loggers.base import Logger, LoggerConfig, register

EPISODE_TAGS = {"success": "train/success", "return": "train/return", "shaping": "train/shaping",
                "extrinsic": "train/extrinsic", "length": "train/length"}
HPARAM_TYPES = (int, float, str, bool)


@register("tensorboard")
class TensorBoardLogger(Logger):

    def __init__(self, cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict):
        super().__init__(cfg, run_dir, stages, config)
        self.dir = self.run_dir / "tensorboard"
        self.windows = [w for _, w in stages]
        self.last_stage = len(stages) - 1
        self.config = {k: v for k, v in config.items() if isinstance(v, HPARAM_TYPES)}
        self._open()

    def _open(self) -> None:
        from torch.utils.tensorboard import SummaryWriter  # imported here: only this view needs it
        self.writer = SummaryWriter(log_dir=str(self.dir), flush_secs=30)
        self.stage, self.window, self.rate_from = None, deque(), None

    def episode(self, row: Dict) -> None:
        step, w = int(row["episode"]), self.writer
        for key, tag in EPISODE_TAGS.items():
            w.add_scalar(tag, float(row[key]), step)
        stage = int(row["stage"])
        if stage != self.stage:  # a new stage: its own promotion window
            self.stage, self.window = stage, deque(maxlen=self.windows[stage])
            w.add_text("curriculum/stage_name", f"stage {stage}: {row['stage_name']}", step)
        self.window.append(float(row["success"]))
        w.add_scalar("curriculum/stage", stage, step)
        w.add_scalar("curriculum/success_over_window", sum(self.window) / len(self.window), step)
        if self.rate_from is None:
            self.rate_from = (step, float(row["env_steps"]), float(row["wall_seconds"]))
        elif step - self.rate_from[0] >= self.cfg.steps_per_s_every:
            seconds = float(row["wall_seconds"]) - self.rate_from[2]
            if seconds > 0:
                w.add_scalar("perf/env_steps_per_s", (float(row["env_steps"]) - self.rate_from[1]) / seconds, step)
            self.rate_from = (step, float(row["env_steps"]), float(row["wall_seconds"]))

    def evaluation(self, row: Dict) -> None:
        step = int(row["episode"])
        self.writer.add_scalar("eval/success_rate", float(row["success_rate"]), step)
        self.writer.add_scalar("eval/mean_return", float(row["mean_return"]), step)
        if int(row["stage"]) == self.last_stage:
            self.writer.add_scalar("eval/success_rate_final_stage", float(row["success_rate"]),
                                   int(row["final_stage_episode"]))

    def update(self, row: Dict) -> None:
        step = int(row["update"])
        for key, value in row.items():
            if key not in ("update", "episode", "env_steps"):
                self.writer.add_scalar(f"agent/{key}", float(value), step)

    def curriculum(self, row: Dict) -> None:
        per_task = tuple(f"{k}_" for k in column_kinds())
        for key, value in row.items():
            # a learnability average is nan until its task is played: no point then
            if key.startswith(per_task) and value not in ("", None) and not math.isnan(float(value)):
                self.writer.add_scalar(f"curriculum/{key}", float(value), int(row["episode"]))

    def rebuild(self, metrics, evals, updates, curriculum=()) -> None:
        """Write the view again from the rows the checkpoint kept: nothing from the run's
        lost tail remains, nothing is written twice."""
        self.writer.close()
        shutil.rmtree(self.dir, ignore_errors=True)
        self._open()
        for row in metrics:
            self.episode(row)
        for row in evals:
            self.evaluation(row)
        for row in updates:
            self.update(row)
        for row in curriculum:
            self.curriculum(row)
        self.writer.flush()

    def stop(self) -> None:
        self.writer.flush()

    def close(self, summary: Dict) -> None:
        metrics = {f"result/{k}": float(summary[k]) for k in ("objective", "final_success_rate", "episodes")
                   if isinstance(summary.get(k), (int, float))}
        self.writer.add_hparams(self.config, metrics, run_name=".")
        self.writer.close()
