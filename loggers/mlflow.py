"""MLflow beside the CSV files (logger=mlflow): one MLflow run per run directory.

Parameters: the run's config, flat (`agent.lr`, ...). Metrics: the scalars of loggers/scalars.py
(the same tags and steps TensorBoard gets; stage names as a tag per stage). At the end: the
summary's numbers as `result/...` metrics, and `.hydra/config.yaml`, `summary.json`,
`stages.json` and any `comparison/*.png` as artefacts; the run ends FINISHED, FAILED (failed)
or KILLED (pruned).

Store: `logger.tracking_uri`, or by default `sqlite:///<run dir>/mlflow.db` with artefacts in
`<run dir>/mlartifacts/` (MLflow 3 wants a database, not a plain file store). The MLflow run's id
is kept in `<run dir>/mlflow.json`, so a resumed run continues the same MLflow run. MLflow appends
a second point when a step is logged again, so rows are sent in batches when a checkpoint is
written, and after a resume (kill -9 included) each tag takes only steps above the highest one
already logged: the rows replayed from the checkpoint are the rows that were logged before,
so every tag's steps stay strictly increasing and equal to the CSV files' rows.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Dict, List

from loggers.base import LoggerConfig, register
from loggers.scalars import ScalarView

FILE = "mlflow.json"
BATCH = 1000  # MLflow's log_batch takes at most 1000 metrics a call
PARAM_LENGTH = 6000  # MLflow's longest parameter value


@register("mlflow")
class MLflowLogger(ScalarView):

    def __init__(self, cfg: LoggerConfig, run_dir: Path, stages: List[tuple], config: dict, per_task: tuple = ()):
        from mlflow.tracking import MlflowClient
        super().__init__(cfg, run_dir, stages, config, per_task)
        local = cfg.tracking_uri is None
        self.uri = f"sqlite:///{(self.run_dir / 'mlflow.db').resolve()}" if local else cfg.tracking_uri
        self.client = MlflowClient(tracking_uri=self.uri)
        saved = self.run_dir / FILE
        if saved.exists():
            self.run_id = json.loads(saved.read_text())["run_id"]
            self.client.get_run(self.run_id)  # it must still be there: an error names it otherwise
        else:
            exp = self.client.get_experiment_by_name(cfg.experiment)
            exp_id = exp.experiment_id if exp else self.client.create_experiment(
                cfg.experiment, artifact_location=(self.run_dir / "mlartifacts").resolve().as_uri() if local else None)
            self.run_id = self.client.create_run(exp_id, run_name=self.run_dir.name).info.run_id
            self._params(config)
            (self.run_dir / FILE).write_text(json.dumps({"tracking_uri": self.uri, "run_id": self.run_id}) + "\n")
        self.pending, self.logged = [], {}  # logged: tag -> the highest step MLflow already holds

    def _params(self, config: dict) -> None:
        from mlflow.entities import Param
        params = [Param(k[:250], str(v)[:PARAM_LENGTH]) for k, v in config.items()]
        for i in range(0, len(params), 100):  # MLflow takes at most 100 parameters a call
            self.client.log_batch(self.run_id, params=params[i:i + 100])

    def scalar(self, tag: str, value: float, step: int) -> None:
        if step > self.logged.get(tag, -1):
            self.pending.append((tag, float(value), int(step)))
            self.logged[tag] = step

    def text(self, tag: str, text: str, step: int) -> None:
        self.client.set_tag(self.run_id, f"{tag}/{step}", text)

    def flush(self) -> None:
        from mlflow.entities import Metric
        now = int(time.time() * 1000)
        metrics = [Metric(tag, value, now, step) for tag, value, step in self.pending]
        for i in range(0, len(metrics), BATCH):
            self.client.log_batch(self.run_id, metrics=metrics[i:i + BATCH])
        self.pending = []

    def rebuild(self, metrics, evals, updates, curriculum=()) -> None:
        """After a resume: the highest step of every tag MLflow holds, so that neither the kept
        rows nor the replayed ones are logged twice (and kept rows it never got are sent now)."""
        held = self.client.get_run(self.run_id).data.metrics
        self.logged = {tag: max(m.step for m in self.client.get_metric_history(self.run_id, tag)) for tag in held}
        self.replay(metrics, evals, updates, curriculum)
        self.flush()

    def stop(self) -> None:
        self.flush()

    def close(self, summary: Dict) -> None:
        self.flush()
        for key in ("objective", "final_success_rate", "episodes"):
            if isinstance(summary.get(key), (int, float)):
                self.client.log_metric(self.run_id, f"result/{key}", float(summary[key]))
        for name in (".hydra/config.yaml", "summary.json", "stages.json", *map(str, sorted(
                p.relative_to(self.run_dir) for p in self.run_dir.glob("comparison/*.png")))):
            if (self.run_dir / name).exists():
                self.client.log_artifact(self.run_id, str(self.run_dir / name))
        status = {"finished": "FINISHED", "failed": "FAILED", "pruned": "KILLED"}.get(summary.get("status"), "FINISHED")
        self.client.set_terminated(self.run_id, status)
