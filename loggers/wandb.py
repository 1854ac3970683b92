"""Weights & Biases beside the CSV files (logger=wandb): one W&B run per sitting, grouped.

W&B keeps one step counter per run and drops a point logged below it, and it cannot resume an
offline run (their issues #2423, #4624). So every sitting of a run (its start, each resume) is
its own W&B run, `<run dir name>-<n>`, and all of a run's sittings share one group (an id kept
in `<run dir>/wandb.json`); each tag is plotted against its own counter with `define_metric`
(`episode`, `update` for agent/*, `final_stage_episode`), never W&B's `_step`, so the group's
sittings lay end to end on one axis. wandb writes a sitting's file (`<run dir>/wandb/offline-run-
<time>-<id>/run-<id>.wandb`, online runs too) once a second here, so kill -9 loses at most the last
second of what was sent. A resumed sitting reads every earlier sitting's file back with wandb's own
reader (`python -m wandb leet inspect --json`) and sends, of the rows the checkpoint kept and those
the resume replays, only each tag's steps above the highest one those files hold: across the group
every row is there once, in order. Offline by default (`logger.mode=offline`; upload later with
`wandb sync <run dir>/wandb/offline-run-*`); `logger.mode=online` logs live.
"""
from __future__ import annotations

import json
import os
import secrets
import subprocess
import sys
from pathlib import Path
from typing import Dict, List

from loggers.base import LoggerConfig, register
from loggers.scalars import ScalarView

FILE = "wandb.json"
AXES = {"agent/": "update", "eval/success_rate_final_stage": "final_stage_episode"}  # else: episode
SAVED = (".hydra/config.yaml", "summary.json", "stages.json")
COUNTERS = ("episode", "update", "final_stage_episode")
FLUSH_SECONDS = 1.0  # wandb's default, 15 s, would lose 15 s of rows to kill -9 (sent again, but later)


def axis(tag: str) -> str:
    return next((a for prefix, a in AXES.items() if tag.startswith(prefix)), "episode")


def records(sitting_dir: Path) -> List[dict]:
    """A sitting's .wandb file, record by record, as wandb's own reader prints it."""
    out = subprocess.run([sys.executable, "-m", "wandb", "leet", "inspect", "--json", str(sitting_dir)],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def history(recs: List[dict]) -> Dict[str, List[tuple]]:
    """tag -> [(its counter's value, value)] over a sitting's history records, in the order logged."""
    tags: Dict[str, List[tuple]] = {}
    for r in recs:
        if r["type"] == "history":
            item = r["history"]["item"]
            counter = next(c for c in COUNTERS if c in item)
            for tag, value in item.items():
                if not tag.startswith("_") and tag not in COUNTERS:
                    tags.setdefault(tag, []).append((item[counter], value))
    return tags


def held(wandb_dir: Path, sittings: List[dict]) -> Dict[str, int]:
    """Each tag's highest step in the files of the sittings so far (a file kill -9 cut short included)."""
    top: Dict[str, int] = {}
    for s in sittings:
        if (wandb_dir / s["dir"]).is_dir():
            for tag, pts in history(records(wandb_dir / s["dir"])).items():
                top[tag] = max(top.get(tag, -1), *(int(step) for step, _ in pts))
    return top


@register("wandb")
class WandbLogger(ScalarView):

    def __init__(self, cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict, per_task: tuple = ()):
        import wandb
        super().__init__(cfg, run_dir, stages, config, per_task)
        saved = self.run_dir / FILE
        self.state = json.loads(saved.read_text()) if saved.exists() else {"group": secrets.token_hex(4), "sittings": []}
        self.logged = held(self.run_dir / "wandb", self.state["sittings"])  # tag -> the highest step sent
        sitting = len(self.state["sittings"]) + 1
        run_id = f"{self.state['group']}-{sitting}"
        os.environ.update(WANDB_SILENT="true", WANDB_MODE=cfg.mode)  # wandb's own set-up reads these too
        self.run = wandb.init(
            mode=cfg.mode, dir=str(self.run_dir), project=cfg.experiment, entity=cfg.entity,
            group=self.state["group"], job_type="sitting", name=f"{self.run_dir.name}-{sitting}", id=run_id,
            config=config, settings=wandb.Settings(silent=True, console="off", x_disable_stats=True, save_code=False,
                                                   x_transaction_log_flush_interval=FLUSH_SECONDS))
        for counter in COUNTERS:
            self.run.define_metric(counter, hidden=True)
        self.run.define_metric("agent/*", step_metric="update")
        self.run.define_metric("eval/success_rate_final_stage", step_metric="final_stage_episode")
        for prefix in ("train", "curriculum", "perf", "eval"):
            self.run.define_metric(f"{prefix}/*", step_metric="episode")
        self.state["sittings"].append({"id": run_id, "dir": Path(self.run.dir).parent.name})
        self._save()
        self.pending: Dict[tuple, dict] = {}  # (axis, step) -> {tag: value}, in the order logged

    def _save(self) -> None:
        tmp = self.run_dir / (FILE + ".tmp")
        tmp.write_text(json.dumps(self.state, indent=1) + "\n")
        tmp.replace(self.run_dir / FILE)

    def scalar(self, tag: str, value: float, step: int) -> None:
        if step > self.logged.get(tag, -1):
            self.pending.setdefault((axis(tag), int(step)), {})[tag] = float(value)
            self.logged[tag] = int(step)

    def text(self, tag: str, text: str, step: int) -> None:
        self.run.summary[f"{tag}/{step}"] = text

    def flush(self) -> None:
        for (counter, step), values in self.pending.items():
            self.run.log({counter: step, **values})
        self.pending = {}

    def rebuild(self, metrics, evals, updates, curriculum=()) -> None:
        """After a resume: the kept rows again, of which only steps above the earlier sittings' go out."""
        self.replay(metrics, evals, updates, curriculum)
        self.flush()

    def stop(self) -> None:
        self.flush()
        self.run.summary["status"] = "stopped"
        self.run.finish()

    def close(self, summary: Dict) -> None:
        self.flush()
        for key in ("objective", "final_success_rate", "episodes"):
            if isinstance(summary.get(key), (int, float)):
                self.run.summary[f"result/{key}"] = float(summary[key])
        self.run.summary["status"] = summary.get("status", "finished")
        for name in SAVED:
            if (self.run_dir / name).exists():
                self.run.save(str(self.run_dir / name), base_path=str(self.run_dir), policy="now")
        self.run.finish(exit_code=1 if summary.get("status") == "failed" else 0)
