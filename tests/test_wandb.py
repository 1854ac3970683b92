"""logger=wandb, offline: wandb's own reader (`wandb leet inspect --json`) reads back the files of
every sitting; after kill -9 and a resume from an earlier checkpoint the group's sittings hold every
row once, with the CSV values."""
import csv
import json

from loggers.wandb import history, records
from tests.cli import TINY_SINGLE, killed_and_resumed, run

RUN = [*[a for a in TINY_SINGLE if not a.startswith("curriculum.stages")], "curriculum.stages.train.episodes=64",
       "checkpoint_every=8", "logger=wandb"]


def rows(path):
    return list(csv.DictReader(open(path)))


def test_each_sitting_is_a_run_of_one_group_and_together_they_hold_every_row_once(tmp_path):
    out, temp = tmp_path / "run", tmp_path / "temp"
    temp.mkdir()  # where wandb's temporary folders go: a killed sitting cannot remove its own
    # back to 8 episodes: the first sitting's file holds rows beyond it (wandb writes it every second)
    res = killed_and_resumed(RUN, out, keep_below=16, kill_at=40, env={"TMPDIR": str(temp)})
    assert any(temp.glob("*wandb-media")), "wandb's temporary folder is not under TMPDIR"
    assert res.returncode == 0, res.stderr[-2000:]
    state = json.loads((out / "wandb.json").read_text())
    assert set(state) == {"group", "sittings"}
    assert [s["id"] for s in state["sittings"]] == [f"{state['group']}-1", f"{state['group']}-2"]
    sittings = [records(out / "wandb" / s["dir"]) for s in state["sittings"]]
    for n, recs in enumerate(sittings, 1):
        run_rec = next(r["run"] for r in recs if r["type"] == "run")
        assert run_rec["run_group"] == state["group"] and run_rec["display_name"] == f"run-{n}"
    assert [r["exit"].get("exit_code", 0) for r in sittings[1] if r["type"] == "exit"] == [0]
    first, second = history(sittings[0]), history(sittings[1])
    assert max(s for s, _ in first["train/success"]) > 8, "the killed sitting's file held nothing past the checkpoint"
    metrics, evals, updates = rows(out / "metrics.csv"), rows(out / "eval.csv"), rows(out / "updates.csv")
    assert len(metrics) == 64
    both = {tag: first.get(tag, []) + second.get(tag, []) for tag in {*first, *second}}
    for tag, pts in both.items():
        steps = [s for s, _ in pts]
        assert steps == sorted(set(steps)), f"{tag}: a step twice or out of order across the sittings"
    assert both["train/success"] == [(int(r["episode"]), float(r["success"])) for r in metrics]
    assert both["train/return"] == [(int(r["episode"]), float(r["return"])) for r in metrics]
    assert both["eval/success_rate"] == [(int(r["episode"]), float(r["success_rate"])) for r in evals]
    assert [s for s, _ in both["agent/policy_loss"]] == [int(r["update"]) for r in updates]
    config = next(r["run"]["config"] for r in sittings[0] if r["type"] == "run")
    assert config["update"]["agent.name"] == "reinforce" and config["update"]["seed"] == 0
    files = out / "wandb" / state["sittings"][1]["dir"] / "files"
    assert json.loads((files / "summary.json").read_text())["status"] == "finished"


def test_a_wrong_mode_is_one_line_before_anything_is_written(tmp_path):
    out = tmp_path / "run"
    res = run([*RUN, "logger.mode=cloud", f"hydra.run.dir={out}"])
    assert res.returncode == 2, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert lines[-1] == "stepwise: error: logger.mode='cloud': allowed offline, online", lines
    assert not (out / "metrics.csv").exists() and not (out / "wandb").exists()
