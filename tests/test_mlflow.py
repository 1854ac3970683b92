"""logger=mlflow: MLflow's own client reads back what a run logged, once per step, after kill -9 too."""
import csv
import json

from tests.cli import TINY_SINGLE, killed_and_resumed, run

RUN = [*[a for a in TINY_SINGLE if not a.startswith("curriculum.stages")], "curriculum.stages.train.episodes=40",
       "checkpoint_every=8", "logger=mlflow", "logger.views=[tensorboard]"]


def history(run_dir):
    from mlflow.tracking import MlflowClient
    client = MlflowClient(tracking_uri=f"sqlite:///{run_dir / 'mlflow.db'}")
    run_id = json.loads((run_dir / "mlflow.json").read_text())["run_id"]
    tags = client.get_run(run_id).data.metrics
    return client.get_run(run_id), {t: [(m.step, m.value) for m in client.get_metric_history(run_id, t)] for t in tags}


def rows(path):
    return list(csv.DictReader(open(path)))


def test_kill_9_resumed_from_an_earlier_checkpoint_logs_every_step_once_with_the_csv_values(tmp_path):
    out = tmp_path / "run"
    # back to 8 episodes: MLflow already holds the rows up to 24, which replay
    res = killed_and_resumed(RUN, out, keep_below=16, kill_at=24)
    assert res.returncode == 0, res.stderr[-2000:]
    mlrun, tags = history(out)
    metrics, evals = rows(out / "metrics.csv"), rows(out / "eval.csv")
    assert len(metrics) == 40 and mlrun.info.status == "FINISHED"
    for tag, points in tags.items():
        steps = [s for s, _ in points]
        assert steps == sorted(set(steps)), f"{tag}: a step twice or out of order"
    assert tags["train/success"] == [(int(r["episode"]), float(r["success"])) for r in metrics]
    assert tags["train/return"] == [(int(r["episode"]), float(r["return"])) for r in metrics]
    assert tags["eval/success_rate"] == [(int(r["episode"]), float(r["success_rate"])) for r in evals]
    assert [s for s, _ in tags["agent/policy_loss"]] == [int(r["update"]) for r in rows(out / "updates.csv")]
    assert mlrun.data.params["agent.name"] == "reinforce" and mlrun.data.params["seed"] == "0"
    assert {"config.yaml", "summary.json", "stages.json"} <= {a.path for a in __import__("mlflow").tracking.MlflowClient(
        tracking_uri=f"sqlite:///{out / 'mlflow.db'}").list_artifacts(mlrun.info.run_id)}
    assert (out / "tensorboard").is_dir()  # the other view of the list ran beside it


def test_a_bad_tracking_uri_is_one_line_before_training(tmp_path):
    out = tmp_path / "run"
    res = run([*RUN[:-2], "logger=mlflow", "logger.tracking_uri=nosuchstore://x", f"hydra.run.dir={out}"])
    assert res.returncode == 2, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert lines[-1].startswith("stepwise: error: logger=mlflow: cannot start") and "nosuchstore" in lines[-1], lines
    assert "Traceback" not in res.stderr and not (out / "metrics.csv").exists()
