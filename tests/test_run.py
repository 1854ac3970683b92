"""run.py end to end on the real scenarios: files, resume after SIGKILL, bad input."""
import csv
import hashlib
import json
from pathlib import Path

import pytest

from tests import forkserver
from tests.cli import FEW_EPOCHS, ROOT, kill_when, run, start

TINY = ["env.time_limit=1.0", "sim.num_envs=4", "eval.every=8", "eval.episodes=2", "checkpoint_every=4",
        "curriculum.stages.no_defenders.episodes=10", "curriculum.stages.one_defender.episodes=9",
        "curriculum.stages.two_defenders.episodes=11", "progress=false"]


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def without_wall(table):
    return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in table]


def finished_run(tmp_path_factory, name: str, overrides: list):
    """A tiny run that must succeed: its directory and the finished process."""
    out = tmp_path_factory.mktemp("runs") / name
    res = run(TINY + overrides + [f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    return out, res


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    return finished_run(tmp_path_factory, "tiny", REINFORCE)


def test_a_tiny_three_stage_run_writes_every_file_consistently(tiny_run):
    out, res = tiny_run
    for name in (".hydra/config.yaml", "metrics.csv", "eval.csv", "stages.json", "summary.json",
                 "checkpoints/last.pt"):
        assert (out / name).exists(), name
    metrics = rows(out / "metrics.csv")
    assert [int(r["episode"]) for r in metrics] == list(range(1, 31))
    stages = json.loads((out / "stages.json").read_text())
    assert [(s["name"], s["first_episode"], s["last_episode"], s["promoted_by"]) for s in stages] == [
        ("no_defenders", 1, 10, "episodes"), ("one_defender", 11, 19, "episodes"),
        ("two_defenders", 20, 30, "episodes")]
    for s in stages:
        mine = [r for r in metrics if r["stage_name"] == s["name"]]
        assert [int(r["stage_episode"]) for r in mine] == list(range(1, s["episodes"] + 1))
    for r in metrics:
        assert float(r["return"]) == pytest.approx(float(r["extrinsic"]) + float(r["shaping"]))
        terms = float(r["r_goal_after_all_touched"]) + float(r["r_first_touch"]) + float(r["r_second_touch"])
        assert float(r["return"]) == pytest.approx(terms)
        assert 1 <= int(r["length"]) <= 10  # 1 s at 0.1 s a decision
        # with throw-ins an episode ends by a goal or the time limit; a stage's first episodes
        # (staggered) may time out before 10 steps
        assert int(r["timeout"]) == (not int(r["goal"]) and not int(r["own_goal"]))
        assert float(r["sim_seconds"]) == pytest.approx(int(r["env_steps"]) * 0.1)
    for s in stages:  # staggered starts: a stage's environments do not end their first episodes together
        first = [int(r["length"]) for r in metrics if r["stage_name"] == s["name"]][:4]
        assert len(set(first)) > 1, first
    env_steps = [int(r["env_steps"]) for r in metrics]
    assert env_steps == sorted(env_steps)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 30 and summary["status"] == "finished"
    assert summary["env_steps"] >= sum(int(r["length"]) for r in metrics)
    evals = rows(out / "eval.csv")
    # an evaluation runs after the control step in which a multiple of eval.every was crossed
    assert [int(e["episode"]) // 8 for e in evals] == [1, 2, 3]
    assert all(int(e["episode"]) - 8 * (k + 1) < 4 for k, e in enumerate(evals))
    assert summary["objective"] == pytest.approx(float(evals[-1]["success_rate"]))


def test_the_eval_objective_is_the_mean_of_the_last_final_evals_evaluations():
    from types import SimpleNamespace
    from curriculum.orchestrator import Orchestrator
    orch = object.__new__(Orchestrator)  # objective() reads only the config and the progress
    orch.cfg = SimpleNamespace(objective="auto", eval=SimpleNamespace(every=500, final_evals=3))
    orch.state = {"last_eval": 0.75, "recent_evals": [0.25, 0.5, 0.75], "final_window": [1, 0]}
    assert orch.objective() == pytest.approx(0.5)
    del orch.state["recent_evals"]  # a checkpoint written before eval.final_evals: its last evaluation
    assert orch.objective() == 0.75
    orch.cfg.objective = "train"
    assert orch.objective() == 0.5


PPO = ["agent=ppo", "agent.rollout_steps=6", *FEW_EPOCHS]
REINFORCE = ["agent.episodes_per_update=2"]  # stages of 9-11 episodes: several updates in each


@pytest.fixture(scope="module")
def tiny_ppo_run(tmp_path_factory):
    return finished_run(tmp_path_factory, "tiny_ppo", PPO)


def test_a_ppo_run_writes_its_updates_and_differs_from_reinforce(tiny_run, tiny_ppo_run):
    ppo, ref = tiny_ppo_run[0], tiny_run[0]
    updates = rows(ppo / "updates.csv")
    # 4 envs, 6-step rollouts, 10-step episodes, 3 stages: several updates, each after 24 env
    # steps of its stage (a stage's partial rollout is dropped, so stages shift the grid)
    assert len(updates) >= 10
    steps = [int(u["env_steps"]) for u in updates]
    gaps = [b - a for a, b in zip(steps, steps[1:])]
    assert steps[0] == 24 and all(g >= 24 for g in gaps) and gaps.count(24) >= len(gaps) - 2
    assert {"approx_kl", "clipfrac", "entropy", "explained_variance"} <= set(updates[0])
    assert [int(r["episode"]) for r in rows(ppo / "metrics.csv")] == list(range(1, 31))
    assert without_wall(rows(ppo / "metrics.csv")) != without_wall(rows(ref / "metrics.csv"))


def tensorboard_scalars(run_dir: Path) -> dict:
    """tag -> [(step, value)] as TensorBoard's own reader sees the run's event files."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    acc = EventAccumulator(str(run_dir / "tensorboard"), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


@pytest.mark.parametrize("agent,logger", [("reinforce", "csv"), ("ppo", "csv"), ("reinforce", "tensorboard")])
def test_kill_and_resume_matches_the_uninterrupted_run_row_for_row(agent, logger, tiny_run, tiny_ppo_run, tmp_path):
    ref, extra = (tiny_run[0], REINFORCE) if agent == "reinforce" else (tiny_ppo_run[0], PPO)
    extra = extra + [f"logger={logger}"]
    out = tmp_path / "killed"
    proc = start([*TINY, *extra, f"hydra.run.dir={out}"])
    # kill after a mid-stage checkpoint in the second stage
    kill_when(proc, out / "checkpoints" / "last.pt", lambda s: (out / "stages.json").exists()
              and s["mid_stage"] and s["progress"]["stage"] >= 1)
    assert len(rows(out / "metrics.csv")) < 30, "the run finished before it was killed"
    res = run([f"resume={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert without_wall(rows(out / "metrics.csv")) == without_wall(rows(ref / "metrics.csv"))
    assert rows(out / "eval.csv") == rows(ref / "eval.csv")
    assert len(rows(ref / "updates.csv")) >= 10  # the learner's state was resumed, not only the envs'
    assert rows(out / "updates.csv") == rows(ref / "updates.csv")
    assert json.loads((out / "stages.json").read_text()) == json.loads((ref / "stages.json").read_text())
    sittings = json.loads((out / "provenance.json").read_text())["sittings"]  # each sitting says what made it
    assert len(sittings) == 2 and sittings[0]["time"] <= sittings[1]["time"]
    if logger == "tensorboard":  # the view holds every row once, as the CSV files after the resume
        tb, metrics = tensorboard_scalars(out), rows(out / "metrics.csv")
        assert tb["train/success"] == [(i, float(r["success"])) for i, r in enumerate(metrics, 1)]
        assert [s for s, _ in tb["curriculum/stage"]] == list(range(1, 31))
        assert [v for _, v in tb["curriculum/stage"]] == [float(r["stage"]) for r in metrics]
        assert [s for s, _ in tb["eval/success_rate"]] == [int(e["episode"]) for e in rows(out / "eval.csv")]
        n_updates = len(rows(out / "updates.csv"))
        assert [s for s, _ in tb["agent/policy_loss"]] == list(range(1, n_updates + 1))
        for tag in ("train/return", "train/shaping", "train/extrinsic", "train/length",
                    "curriculum/success_over_window", "eval/success_rate_final_stage", "agent/std"):
            steps = [s for s, _ in tb[tag]]
            assert steps == sorted(set(steps)), f"{tag}: a step twice"
        assert "perf/env_steps_per_s" in tb or len(metrics) < 100


LONG = ["curriculum.stages.one_defender.episodes=120", "checkpoint_every=1000"]
LONG_STAGE = {"reinforce": REINFORCE + LONG, "ppo": PPO + ["agent.rollout_steps=40"] + LONG}


@pytest.fixture(scope="module")
def long_stage_run(tmp_path_factory, agent):
    return finished_run(tmp_path_factory, f"long_stage_{agent}", LONG_STAGE[agent])[0]


@pytest.mark.parametrize("signame,status,agent", [("SIGTERM", -15, "reinforce"), ("SIGINT", 130, "reinforce"),
                                                  ("SIGTERM", -15, "ppo")], scope="module")
def test_sigterm_or_ctrl_c_stops_a_run_with_a_checkpoint_at_its_last_row_and_resume_matches(
        signame, status, agent, long_stage_run, tmp_path):
    import signal
    import time
    out = tmp_path / "stopped"
    # no scheduled mid-stage checkpoint (checkpoint_every=1000): resume finds the one the signal wrote
    proc = start([*TINY, *LONG_STAGE[agent], f"hydra.run.dir={out}"])
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not (
            (out / "metrics.csv").exists() and len(rows(out / "metrics.csv")) >= 40):  # well into stage 1
        time.sleep(0.05)
    proc.send_signal(getattr(signal, signame))
    stderr = proc.communicate(timeout=60)[1]
    assert proc.returncode == status, stderr[-2000:]
    assert not (out / "summary.json").exists()
    from curriculum.checkpoint import read as read_checkpoint
    ck = read_checkpoint(out / "checkpoints" / "last.pt", "test")
    kept = len(rows(out / "metrics.csv"))
    assert 40 <= kept < 130 and ck["mid_stage"] and ck["progress"]["episodes"] == kept  # nothing lost
    if agent == "ppo":  # it went on to its rollout's end: the checkpoint holds no partial rollout
        assert ck["agent"]["cursor"] == 0 and all(len(v) == 0 for v in ck["agent"]["buf"].values())
    assert f"stepwise: stopped by {signame} at episode {kept}; python run.py resume={out}" in stderr
    assert "Traceback" not in stderr
    res = run([f"resume={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert without_wall(rows(out / "metrics.csv")) == without_wall(rows(long_stage_run / "metrics.csv"))
    assert rows(out / "updates.csv") == rows(long_stage_run / "updates.csv")
    assert rows(out / "eval.csv") == rows(long_stage_run / "eval.csv")


def snapshot(d: Path):
    return {p.relative_to(d): hashlib.sha256(p.read_bytes()).hexdigest() for p in d.rglob("*") if p.is_file()}


def test_corrupt_checkpoint_is_a_clear_error_and_changes_nothing(tiny_run, tmp_path):
    import shutil
    out = tmp_path / "corrupt"
    shutil.copytree(tiny_run[0], out)
    (out / "checkpoints" / "last.pt").write_bytes(b"not a checkpoint")
    before = snapshot(out)
    res = run([f"resume={out}"])
    assert res.returncode == 2
    assert "checkpoint" in res.stderr and "corrupt" in res.stderr
    assert snapshot(out) == before


def test_missing_run_directory_is_a_clear_error(tmp_path):
    res = run([f"resume={tmp_path / 'nope'}"])
    assert res.returncode == 2 and "no such run directory" in res.stderr
    assert not (tmp_path / "nope").exists()


def test_episodes_scale_shrinks_every_stage_and_keeps_the_shape(tmp_path):
    out = tmp_path / "scaled"
    res = run(TINY + ["curriculum.episodes_scale=0.5", f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    stages = json.loads((out / "stages.json").read_text())
    # 10, 9, 11 episodes at scale 0.5: round(5.0), round(4.5) (to even), round(5.5) (to even)
    assert [(s["name"], s["episodes"]) for s in stages] == [("no_defenders", 5), ("one_defender", 4),
                                                           ("two_defenders", 6)]
    assert len(rows(out / "metrics.csv")) == 15
    assert json.loads((out / "summary.json").read_text())["episodes"] == 15


@pytest.mark.parametrize("override,needle", [
    (["curriculum=empty"], "curriculum.stages is empty"),
    (["+curriculum.stages.no_defenders.patience=3"], "patience"),
    (["curriculum=threshold", "curriculum.stages.no_defenders.threshold=1.5"],
     "curriculum.stages.no_defenders.threshold=1.5: must be in [0, 1]"),
    (["curriculum=threshold", "curriculum.stages.one_defender.min_episodes=20000"],
     "curriculum.stages.one_defender.min_episodes=20000 is above max_episodes=10000"),
    (["+curriculum.stages.one_defender.env.goalkeepers=1"],
     "curriculum.stages.one_defender.env.goalkeepers: the scenario has no option 'goalkeepers'"),
    (["+curriculum.stages.one_defender.env.defenders=5"], "env.defenders=5"),
    (["reward.terms.first_touch.weight=abc"], "first_touch.weight"),
    (["+reward.terms.kick.weight=1"], "reward.terms.kick: unknown term"),
    (["agent=ppo", "+agent.policy_lr=1e-3"], "agent.policy_lr: not an option of agent 'ppo'; its options: "),
    (["agent=ppo", "agent.clip_coef=-1"], "agent.clip_coef=-1.0: must be > 0"),
    (["curriculum.episodes_scale=0"], "curriculum.episodes_scale=0.0: must be > 0"),
    (["eval.final_evals=0"], "eval.final_evals=0: must be >= 1"),
    (["hydra.output_subdir=.hydra"], "hydra.output_subdir=.hydra: run.py writes .hydra/ itself"),
    (["env.control_timestep=-0.1"], "env.control_timestep=-0.1: must be > 0"),
    (["env.control_timestep=0.0123"], "env.control_timestep=0.0123: must be a whole multiple of env.physics_timestep"),
    (["+reward.terms.ball_progress.weight=1", "+reward.terms.ball_progress.gate=after_goal"],
     "reward.terms.ball_progress.gate='after_goal': allowed none, all_touched"),
    (["env.opponents=goalie"], "env.opponents='goalie': unknown opponent; registered: still, chase, keeper, mark"),
    (["env=env4", "env.opponent_speed=1.5"], "env.opponent_speed=1.5: must be a number in [0, 1]"),
    (["env=env4", "env.opponents=[keeper,chase,mark]"], "env.opponents has 3 entries and there are 2 defender slots"),
    (["env=env4", "env.opponents=[keeper,{name:chase,speed:-1}]"], "env.opponents[1].speed=-1: must be a number in [0, 1]"),
    (["eval.opponents=[still,{opponents:chase,speed:0.5}]"],
     "eval.opponents[1].speed: unknown panel key; allowed: name, opponents, opponent_speed"),
    (["+reward.terms.ball_progress.weight=1", "+reward.terms.ball_progress.speed=2"],
     "reward.terms.ball_progress.speed: not an option of term 'ball_progress'; its options: weight, gate"),
])
def test_bad_config_fails_before_training_with_one_clear_message(override, needle, tmp_path):
    (tmp_path / "curriculum").mkdir()
    (tmp_path / "curriculum" / "empty.yaml").write_text("name: empty\nstages: {}\n")
    res = run(override + [f"hydra.run.dir={tmp_path / 'bad'}", "--config-dir", str(tmp_path)], timeout=120)
    assert res.returncode != 0
    assert needle in res.stderr, res.stderr[-1500:]
    assert not (tmp_path / "bad" / "metrics.csv").exists()


@pytest.mark.parametrize("diverge", [["agent.policy_lr=1e12", "agent.value_lr=1e12", "agent.max_grad_norm=1e30"],
                                     ["agent=ppo", "agent.lr=1e12", "agent.max_grad_norm=1e30",
                                      "agent.rollout_steps=8"]])
def test_a_diverging_learner_stops_with_a_clear_message_and_a_failed_summary(diverge, tmp_path):
    out = tmp_path / "nan"
    res = run([*diverge, "curriculum=single",
               "curriculum.stages.train.episodes=200", "sim.num_envs=4", "env.time_limit=0.5",
               "eval.every=0", "checkpoint_every=8", "progress=false", f"hydra.run.dir={out}"])
    assert res.returncode == 2
    assert "NaN in the learner" in res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "NaN in the learner" in summary["reason"]
    assert len(rows(out / "metrics.csv")) < 200


def test_evaluations_of_two_seeds_share_one_episode_grid(tiny_run, tmp_path):
    other = tmp_path / "seed1"
    res = run(TINY + ["seed=1", f"hydra.run.dir={other}"])
    assert res.returncode == 0, res.stderr[-2000:]
    grid = [[int(r["episode"]) for r in rows(d / "eval.csv")] for d in (tiny_run[0], other)]
    assert grid[0] == grid[1] == [8, 16, 24]  # eval.every=8 over 30 episodes
    finals = [int(r["final_stage_episode"]) for r in rows(other / "eval.csv")]
    assert finals == [0, 0, 5]  # the final stage starts at episode 20: 24 is its 5th


def test_a_published_run_reruns_from_its_own_config_row_for_row(tmp_path):
    import gzip
    from tests.cli import TINY_SINGLE
    src = tmp_path / "runs" / "tiny"
    assert run(TINY_SINGLE + ["seed=2", f"hydra.run.dir={src}"]).returncode == 0
    pub = tmp_path / "published"
    assert forkserver.run(["-m", "results.publish", str(tmp_path / "runs"), str(pub)], cwd=ROOT,
                          capture_output=True).returncode == 0
    # today's defaults would differ; the rerun reads the run's own config, for 5 of its 8 episodes
    again = tmp_path / "again"
    res = run([f"rerun={pub / 'tiny'}", "curriculum.stages.train.episodes=5", f"hydra.run.dir={again}"])
    assert res.returncode == 0, res.stderr[-2000:]
    published = list(csv.DictReader(gzip.open(pub / "tiny" / "metrics.csv.gz", "rt")))
    rerun = rows(again / "metrics.csv")
    assert len(published) == 8 and len(rerun) == 5
    assert without_wall(rerun) == without_wall(published[:5])
    assert rows(again / "eval.csv")[0] == rows(pub / "tiny" / "eval.csv")[0]  # the evaluation at episode 4
    assert json.loads((again / "rerun.json").read_text())["source"] == str(pub / "tiny")
    # a config naming an option this version lacks: one line, exit 2, nothing written
    odd = tmp_path / "odd"
    (odd / ".hydra").mkdir(parents=True)
    text = (src / ".hydra" / "config.yaml").read_text().replace("env:\n", "env:\n  goalkeepers: 1\n", 1)
    (odd / ".hydra" / "config.yaml").write_text(text)
    res = run([f"rerun={odd}", f"hydra.run.dir={tmp_path / 'none'}"])
    assert res.returncode == 2 and "env.goalkeepers" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "none").exists()
    res = run([f"rerun={tmp_path / 'missing'}"])
    assert res.returncode == 2 and "no such run directory" in res.stderr
    # a directory another process holds (another rerun into it): one line, exit 2, nothing written
    from curriculum.run_dir import claimed
    busy = tmp_path / "busy"
    busy.mkdir()
    with claimed(busy):
        res = run([f"rerun={pub / 'tiny'}", f"hydra.run.dir={busy}"])
    assert res.returncode == 2 and "is being run by another process" in res.stderr
    assert sorted(p.name for p in busy.iterdir()) == [".lock"]
