"""hydra/launcher=ray (hydra-ray-launcher) on a Ray cluster started here: the same rows as a local run, a
cluster stopped mid-study then started again continues the study from its checkpoints, and an Optuna
sweep's trials on the cluster report to its storage."""
import csv
import hashlib
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from curriculum.checkpoint import read as read_checkpoint
from tests.cli import FEW_EPOCHS, TINY_SINGLE, run, start

STUDY = ["-m", "+experiment=paper_env2", "agent=ppo", *FEW_EPOCHS, "reward=sparse", "env.time_limit=1.0", "sim.num_envs=4",
         "eval.every=50", "eval.episodes=2", "checkpoint_every=4", "progress=false", "sim.nthread=1"]
# token authentication off: a cluster of this machine only (a real cluster keeps it: docs/reference/launcher.md)
ENV = {**os.environ, "MUJOCO_GL": "disable", "RAY_AUTH_MODE": "disabled", "RAY_USAGE_STATS_ENABLED": "0"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ray(*args, tmp):
    exe = Path(sys.executable).with_name("ray")
    return subprocess.run([str(exe), *args], env=ENV, cwd=tmp, capture_output=True, text=True, timeout=180)


@pytest.fixture
def cluster(tmp_path):
    port, temp = free_port(), Path(f"/tmp/ray{os.getpid()}")  # Ray's socket paths must be short

    def start():
        res = ray("start", "--head", f"--port={port}", "--num-cpus=1", "--include-dashboard=false",
                  f"--temp-dir={temp}", tmp=tmp_path)
        assert res.returncode == 0, res.stderr[-2000:]

    def stop():
        ray("stop", "--force", tmp=tmp_path)

    start()
    yield f"127.0.0.1:{port}", start, stop
    stop()
    shutil.rmtree(temp, ignore_errors=True)  # ray stop leaves its session files behind


def on_ray(address):
    # connecting to a running cluster: the plugin's object_store_memory default must not be sent
    return ["hydra/launcher=ray", f"hydra.launcher.ray.init.address={address}",
            "+hydra.launcher.ray.init.object_store_memory=null"]


def study(args, sweep):
    return run([*STUDY, *args, f"hydra.sweep.dir={sweep}"], timeout=900, env=ENV)


def rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in csv.DictReader(f)]


def digest(d: Path) -> str:
    return hashlib.sha256(b"".join((d / n).read_bytes() for n in ("metrics.csv", "eval.csv", "summary.json"))).hexdigest()


def test_a_study_on_ray_gives_a_local_runs_rows_continues_after_the_cluster_stops_and_optuna_sweeps_on_it(cluster, tmp_path):
    """Seeds 0 and 1 on a one-CPU cluster (one job at a time): the first runs to its end, and the
    cluster stops with the second under way; started again, the same command skips the finished
    job and resumes the other; both equal the same jobs run locally. Then an Optuna sweep on the
    same cluster (one test, one cluster: `ray stop --force` stops every cluster on the machine,
    so two tests on two pytest workers would stop each other's)."""
    address, start_cluster, stop_cluster = cluster
    # 300 episodes: at 100 the second job ran to its end while `ray stop` took effect (idle AMD EPYC, 2026-12-24)
    sweep, ref, length = tmp_path / "ray", tmp_path / "joblib", "curriculum.stages.train.episodes=300"
    # the same jobs run here, one after the other, while the cluster's starts and stops leave a core idle
    local = start([*STUDY, "seed=0,1", length, f"hydra.sweep.dir={ref}"], env=ENV)
    proc = start([*STUDY, *on_ray(address), "seed=0,1", length, f"hydra.sweep.dir={sweep}"], env=ENV)

    def episodes(job):
        try:
            return read_checkpoint(job / "checkpoints" / "last.pt", "test")["progress"]["episodes"]
        except Exception:  # none yet, or caught mid-write
            return 0
    deadline, caught = time.time() + 600, False
    while time.time() < deadline and not caught:
        jobs = sorted(sweep.glob("*seed=*"), key=lambda d: not (d / "summary.json").exists())
        caught = len(jobs) == 2 and (jobs[0] / "summary.json").exists() and episodes(jobs[1]) >= 8
        time.sleep(0.05)
    assert caught, "no job finished with the other checkpointed at 8 episodes within 10 minutes"
    stop_cluster()
    proc.kill()  # the driver would give up on the cluster only after Ray's reconnect timeout (about a minute)
    proc.wait()
    done, killed = jobs
    assert not (killed / "summary.json").exists(), "the second job finished before the cluster stopped"
    before = digest(done)
    start_cluster()
    res = study([*on_ray(address), "seed=0,1", length], sweep)
    assert res.returncode == 0, res.stderr[-3000:]
    assert digest(done) == before  # finished: not run again
    assert "resuming from its checkpoint" in (killed / "run.log").read_text()
    stderr = local.communicate(timeout=600)[1]
    assert local.returncode == 0, stderr[-3000:]
    for job in (done, killed):
        for name in ("metrics.csv", "eval.csv", "updates.csv"):
            assert rows(job / name) == rows(ref / job.name / name), (job.name, name)
    optuna_sweep_reports_from_the_cluster(address, tmp_path)


def optuna_sweep_reports_from_the_cluster(address, tmp_path):
    """hydra/sweeper=optuna through hydra/launcher=ray: each trial runs on the cluster and reports
    its evaluations to the study's SQLite storage itself, as a pruner needs."""
    url = f"sqlite:///{tmp_path / 'study.db'}"
    res = run(["-m", "hydra/sweeper=optuna", *on_ray(address), "hydra.sweeper.n_trials=2", "hydra.sweeper.n_jobs=2",
               f"hydra.sweeper.storage={url}", "reward.terms.first_touch.weight=interval(0,2)", *TINY_SINGLE,
               "sim.nthread=1", f"hydra.sweep.dir={tmp_path / 'sweep'}"], timeout=600, env=ENV)
    assert res.returncode == 0, res.stderr[-3000:]
    import optuna
    study = optuna.load_study(study_name="stepwise", storage=url)
    assert sorted(t.number for t in study.trials) == [0, 1]
    for t in study.trials:
        assert t.state == optuna.trial.TrialState.COMPLETE
        assert sorted(t.intermediate_values) == [4, 8]  # eval.every=4 of 8 episodes, told from the cluster
        assert t.user_attrs["run_dir"] == str(tmp_path / "sweep" / f"trial_{t.number}")
        assert (tmp_path / "sweep" / f"trial_{t.number}" / "summary.json").exists()
