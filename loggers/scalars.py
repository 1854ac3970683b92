"""The scalars every plotting view shows, derived once from the rows (TensorBoard, MLflow).

Tags (x axis in brackets):
  train/success, train/return, train/shaping, train/extrinsic, train/length  [episode]
  curriculum/stage (index), curriculum/success_over_window (the promotion rule's state)  [episode]
  curriculum/stage_name (text, at each stage's first episode)  [episode]
  perf/env_steps_per_s (every `steps_per_s_every` episodes)  [episode]
  eval/success_rate, eval/mean_return  [episode];  eval/success_rate_final_stage  [final-stage episode]
  eval/success/<member> per eval.opponents member (eval/success_rate is then their mean)  [episode]
  agent/<stat> for every column of updates.csv  [update number]
  curriculum/weight_<task> (and fast_/slow_ of learning_progress, success_ of learnability)
      per curriculum.csv row  [episode]

A view implements `scalar(tag, value, step)` and `text(tag, text, step)`; `reset()` forgets
the derived state (the promotion window, the steps/s origin) before a rebuild replays the rows.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Dict

from loggers.base import Logger

EPISODE_TAGS = {"success": "train/success", "return": "train/return", "shaping": "train/shaping",
                "extrinsic": "train/extrinsic", "length": "train/length"}


class ScalarView(Logger):
    def __init__(self, cfg, run_dir, stages, config, per_task=()):
        super().__init__(cfg, run_dir, stages, config, per_task)
        self.windows = [w for _, w in stages]
        self.last_stage = len(stages) - 1
        self.reset()

    def scalar(self, tag: str, value: float, step: int) -> None: ...

    def text(self, tag: str, text: str, step: int) -> None: ...

    def reset(self) -> None:
        self.stage, self.window, self.rate_from = None, deque(), None

    def episode(self, row: Dict) -> None:
        step = int(row["episode"])
        for key, tag in EPISODE_TAGS.items():
            self.scalar(tag, float(row[key]), step)
        stage = int(row["stage"])
        if stage != self.stage:  # a new stage: its own promotion window
            self.stage, self.window = stage, deque(maxlen=self.windows[stage])
            self.text("curriculum/stage_name", f"stage {stage}: {row['stage_name']}", step)
        self.window.append(float(row["success"]))
        self.scalar("curriculum/stage", stage, step)
        self.scalar("curriculum/success_over_window", sum(self.window) / len(self.window), step)
        if self.rate_from is None:
            self.rate_from = (step, float(row["env_steps"]), float(row["wall_seconds"]))
        elif step - self.rate_from[0] >= self.cfg.steps_per_s_every:
            seconds = float(row["wall_seconds"]) - self.rate_from[2]
            if seconds > 0:
                self.scalar("perf/env_steps_per_s", (float(row["env_steps"]) - self.rate_from[1]) / seconds, step)
            self.rate_from = (step, float(row["env_steps"]), float(row["wall_seconds"]))

    def evaluation(self, row: Dict) -> None:
        step = int(row["episode"])
        self.scalar("eval/success_rate", float(row["success_rate"]), step)
        self.scalar("eval/mean_return", float(row["mean_return"]), step)
        for key, value in row.items():
            if key.startswith("success_") and key != "success_rate":
                self.scalar(f"eval/success/{key[len('success_'):]}", float(value), step)
            elif key.startswith("rating_"):  # self-play: the learners' Elo (ratings.csv has every player)
                self.scalar(f"ratings/{key[len('rating_'):]}", float(value), step)
        if int(row["stage"]) == self.last_stage:
            self.scalar("eval/success_rate_final_stage", float(row["success_rate"]), int(row["final_stage_episode"]))

    def update(self, row: Dict) -> None:
        step = int(row["update"])
        for key, value in row.items():
            if key not in ("update", "episode", "env_steps"):
                self.scalar(f"agent/{key}", float(value), step)

    def curriculum(self, row: Dict) -> None:
        for key, value in row.items():
            # a learnability average is nan until its task is played: no point then
            if key.startswith(self.per_task) and value not in ("", None) and not math.isnan(float(value)):
                self.scalar(f"curriculum/{key}", float(value), int(row["episode"]))

    def replay(self, metrics, evals, updates, curriculum=()) -> None:
        """Every kept row again, as it was first logged."""
        self.reset()
        for row in metrics:
            self.episode(row)
        for row in evals:
            self.evaluation(row)
        for row in updates:
            self.update(row)
        for row in curriculum:
            self.curriculum(row)
