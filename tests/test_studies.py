"""The paper's studies (conf/experiment/): they compose and run at a tiny budget, and a
study run again skips finished jobs, resumes a killed one exactly and starts missing ones."""
import csv
import hashlib
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

from curriculum.checkpoint import from_bytes, read as read_checkpoint
from results.checkpoint_store import Store
from tests import forkserver
from tests.cli import ROOT, doc_lines, kill_when, run, start
from tests.test_committed_tables import COMPARISONS

TINY = ["env.time_limit=0.5", "sim.num_envs=2", "eval.every=2", "eval.episodes=2", "progress=false"]


def finished_jobs(sweep: Path):
    jobs = {}
    for s in sweep.glob("*/summary.json"):
        jobs[s.parent.name] = json.loads(s.read_text())
    return jobs


@pytest.mark.parametrize("study,extra,conditions", [
    ("paper_env1", ["seed=0", "agent=reinforce", "curriculum.stages.train.episodes=3"], {("env1", "env1", "single")}),
    ("paper_env2", ["seed=0", "agent=reinforce", "curriculum.stages.train.episodes=3"],
     {("env2", "shaped", "single"), ("env2", "sparse", "single")}),
    ("paper_env3", ["seed=0", "agent=ppo", "curriculum=three_stage", "curriculum.stages.no_defenders.episodes=2",
                    "curriculum.stages.one_defender.episodes=2", "curriculum.stages.two_defenders.episodes=2"],
     {("env3", "shaped", "three_stage")}),
    ("paper_env3_progress", ["seed=0", "curriculum=none", "curriculum.stages.two_defenders.episodes=3"],
     {("env3", "progress", "none")}),
    ("curricula_env3", ["seed=0", "curriculum.episodes_scale=0.0001"],
     {("env3", "shaped", "three_stage_rehearsal"), ("env3", "shaped", "mixture"), ("env3", "shaped", "learning_progress")}),
    ("selfplay_env3", ["seed=0", "curriculum.episodes_scale=0.0002", "opponent.team_change=2"],
     {("env4", "shaped", c) for c in ("cones_only", "none", "selfplay", "to_selfplay")}),
])
def test_each_study_composes_and_runs_end_to_end_at_a_tiny_budget(study, extra, conditions, tmp_path):
    sweep = tmp_path / study
    res = run(["-m", f"+experiment={study}", *TINY, *extra, f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    jobs = finished_jobs(sweep)
    assert jobs and all(s["status"] == "finished" for s in jobs.values())
    found = set()
    for name in jobs:
        cfg = (sweep / name / ".hydra" / "config.yaml").read_text()
        found.add(tuple(line.split(": ")[1] for line in cfg.splitlines()
                        if line.startswith("  name: ") and not line.startswith("    ")))
    assert {c[:3] for c in found} == conditions  # env, reward, curriculum names (agent follows)
    if study == "selfplay_env3":  # the relay anchor reads the defender learners, where there are any
        for name in jobs:
            head = (sweep / name / "eval.csv").read_text().splitlines()[0].split(",")
            assert ("defended_relay" in head) == ("selfplay" in name), (name, head)


def test_the_full_study_configs_sweep_five_seeds_per_condition():
    from hydra import compose, initialize_config_dir

    import importlib
    importlib.import_module("run")
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        for study, swept in (("paper_env1", {"agent"}), ("paper_env2", {"agent", "reward"}),
                             ("paper_env3", {"agent", "curriculum"}), ("curricula_env3", {"curriculum"}),
                             ("selfplay_env3", {"curriculum"}), ("paper_env3_progress", {"curriculum"})):
            cfg = compose(config_name="config", overrides=[f"+experiment={study}"], return_hydra_config=True)
            params = cfg.hydra.sweeper.params
            assert params.seed == "range(5)"
            assert set(params) - {"seed"} == swept
            assert params.get("agent", "reinforce,ppo") == "reinforce,ppo"  # both learners where swept
            assert cfg.hydra.sweep.dir == f"runs/studies/{study}"
            if "env3" in study:
                for name in params.curriculum.split(","):  # every curriculum 30000 episodes in all
                    c = compose(config_name="config", overrides=[f"+experiment={study}", f"curriculum={name}"])
                    assert sum(s.episodes for s in c.curriculum.stages.values()) == 30000, name
    assert cfg.agent.name == "ppo" and cfg.reward.name == "progress"


def rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in csv.DictReader(f)]


def digests(d: Path):
    return {n: hashlib.sha256((d / n).read_bytes()).hexdigest()
            for n in ("metrics.csv", "eval.csv", "stages.json", "summary.json", "updates.csv")}


def hydra_files(d: Path) -> dict:
    """A run directory's .hydra/ files, as bytes."""
    return {q.name: q.read_bytes() for q in (d / ".hydra").iterdir()}


STUDY = ["-m", "+experiment=paper_env2", "agent=reinforce", "reward=sparse", "env.time_limit=1.0", "sim.num_envs=4",
         "curriculum.stages.train.episodes=12", "eval.every=4", "eval.episodes=2", "checkpoint_every=4",
         "agent.episodes_per_update=2", "progress=false", "sim.nthread=1"]


def status_rows(sweep: Path):
    """results.status on the study: its table's rows by seed, and its last line."""
    res = run(["results.status", *STUDY[1:], "seed=0,1,2", f"hydra.sweep.dir={sweep}"], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    lines = res.stdout.strip().splitlines()
    body = [line for line in lines if line.startswith("| ")][2:]  # after the header and its rule
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in body]
    return {int(c[0].split("seed=")[1].split(",")[0]): c[1:] for c in cells}, lines[-1]


def test_a_pause_does_not_read_as_a_slow_job():
    """A job paused for 10 minutes mid-window (SIGSTOP, a machine asleep) keeps its pace: 600
    episodes a minute, not the 86 its window's first and last rows alone would give."""
    from results.status import pace
    rows = [{"episode": float(e), "wall_seconds": e / 10 + (600.0 if e > 500 else 0.0)} for e in range(1, 1001)]
    assert pace(rows) == pytest.approx(600)
    assert pace(rows[:50]) == pytest.approx(600)  # fewer rows than a stretch: all of them
    assert pace(rows[:1]) is None and pace([]) is None


def test_a_searchs_unasked_trials_count_at_the_finished_ones_mean_wall_time():
    """One trial of four ran to its end (0.2 h), three were pruned early (0.02 h): 10 trials not yet
    asked are 10 x 0.065 h, not the 10 x 0.02 h the median would count, as if all were pruned."""
    from results.status import unasked_hours
    assert unasked_hours([0.2, 0.02, 0.02, 0.02], 10) == pytest.approx(0.65)
    assert unasked_hours([0.2, 0.02], 0) == 0.0


def check_status(sweep: Path, killed: Path) -> None:
    """A finished, a killed (its checkpoint mid-job) and a not yet started job, as status sees them."""
    from curriculum.run_dir import claimed
    kept = read_checkpoint(killed / "checkpoints" / "last.pt", "test")["progress"]["episodes"]
    played = int(rows(killed / "metrics.csv")[-1]["episode"])
    assert 0 < kept <= played < 12
    jobs, last = status_rows(sweep)
    assert sorted(jobs) == [0, 1, 2]
    # state, episodes, restart from, planned, last eval, pace, hours left
    assert jobs[0][:4] == ["finished", "12", "12", "12"] and jobs[0][6] == "-"
    assert jobs[1][:4] == ["stopped", str(played), str(kept), "12"] and float(jobs[1][5]) > 0
    assert float(jobs[1][4]) == float(rows(killed / "eval.csv")[-1]["success_rate"])
    assert jobs[2][:5] == ["not started", "0", "0", "12", "-"]
    pace = statistics.median([float(jobs[0][5]), float(jobs[1][5])])  # the other seeds' (one condition)
    assert float(jobs[2][6]) == pytest.approx(12 / pace / 60, rel=0.02)
    assert last.startswith(f"3 jobs: 1 finished, 1 stopped, 1 not started; {12 - kept + 12} episodes left, about")
    with claimed(killed):  # this test process holds it, as a running job does
        jobs, last = status_rows(sweep)
    assert jobs[1][0] == f"running (pid {os.getpid()})"  # and it goes on from where it is
    assert f"1 running, 1 not started; {12 - played + 12} episodes left" in last


def test_a_killed_study_run_again_skips_finished_jobs_resumes_the_killed_one_and_runs_the_rest_and_status_says_so(tmp_path):
    sweep = tmp_path / "study"
    cmd = [*STUDY, "seed=0,1,2", f"hydra.sweep.dir={sweep}"]
    proc = start(cmd)
    deadline = time.time() + 300
    killed_job = None
    while time.time() < deadline and killed_job is None:  # kill mid-job, after a mid-stage checkpoint
        for ck in sweep.glob("*seed=1*/checkpoints/last.pt"):
            try:
                state = read_checkpoint(ck, "test")
            except Exception:
                continue
            if state["mid_stage"] and not (ck.parent.parent / "summary.json").exists():
                killed_job = ck.parent.parent
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert killed_job is not None, "the study ended before it could be killed mid-job"
    first = next(sweep.glob("*seed=0*"))
    assert json.loads((first / "summary.json").read_text())["status"] == "finished"
    before, made_with = digests(first), hydra_files(first)
    assert sorted(made_with) == ["config.yaml", "hydra.yaml", "overrides.yaml"]
    assert not list(sweep.glob("*seed=2*/summary.json"))
    assert len(rows(killed_job / "metrics.csv")) < 12
    check_status(sweep, killed_job)

    # the same study again, now with the joblib launcher: both launchers continue a study
    res = run([*STUDY, "seed=0,1,2", f"hydra.sweep.dir={sweep}", "hydra/launcher=joblib",
               "hydra.launcher.n_jobs=2"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert digests(first) == before  # finished: untouched
    assert hydra_files(first) == made_with  # its config as it was made, not this sitting's launcher
    jobs = finished_jobs(sweep)
    assert len(jobs) == 3 and all(s["status"] == "finished" for s in jobs.values())
    resumed = rows(killed_job / "metrics.csv")
    assert [int(r["episode"]) for r in resumed] == list(range(1, 13))  # none lost, none twice
    # and exactly the rows of the same job never interrupted
    ref = tmp_path / "reference"
    res = run([*STUDY, "seed=1", f"hydra.sweep.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    reference = next(ref.glob("*seed=1*"))
    assert resumed == rows(reference / "metrics.csv")
    assert rows(killed_job / "eval.csv") == rows(reference / "eval.csv")
    assert len(rows(reference / "updates.csv")) >= 4
    assert rows(killed_job / "updates.csv") == rows(reference / "updates.csv")


def test_a_study_published_resumable_mid_job_restores_elsewhere_and_continues_row_for_row(tmp_path):
    """A study longer than one sitting: publish it with its checkpoints, restore it on
    another machine (here another directory), run the study again there."""
    sweep, pub, again = tmp_path / "study", tmp_path / "published", tmp_path / "again"
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)  # published into a repository's tree
    res = run([*STUDY, "seed=0", f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    proc = start([*STUDY, "seed=1", f"hydra.sweep.dir={sweep}"])
    done = next(sweep.glob("*seed=0*"))
    killed = sweep / done.name.replace("seed=0", "seed=1")
    kill_when(proc, killed / "checkpoints" / "last.pt", lambda st: st["mid_stage"] and st["progress"]["episodes"] >= 4)
    assert not (killed / "summary.json").exists(), "the job ended before it could be killed"
    res = forkserver.run(["-m", "results.publish", str(sweep), str(pub), "--resumable"], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    assert not list(pub.rglob("*.pt"))  # nothing for main's history: the checkpoints are in the store's ref
    # the unfinished job's whole checkpoint, and the finished one's policies
    both = sorted(f"published/{d.name}/checkpoints/last.pt" for d in (done, killed))
    assert stored(tmp_path) == both
    res = forkserver.run(["-m", "results.restore", str(pub), str(again)], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "restored 2 runs" in res.stdout and "(1 to resume from a checkpoint, 1 finished with their policies)" \
        in res.stdout and "warning" not in res.stderr
    # a fresh clone that has only main: the ref is not there; the restore says which job starts over
    res = forkserver.run(["-m", "results.restore", str(pub), str(tmp_path / "clone"), "--store", str(tmp_path / "none")],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0 and "0 to resume" in res.stdout, res.stderr
    assert f"1 unfinished runs have no checkpoint in {tmp_path / 'none'} and start over: {killed.name}" in res.stderr
    done = again / done.name
    assert rows(done / "metrics.csv") == rows(sweep / done.name / "metrics.csv")
    before = digests(done)
    res = run([*STUDY, "seed=0,1", f"hydra.sweep.dir={again}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert "resuming from its checkpoint" in res.stdout + res.stderr
    assert digests(done) == before  # skipped
    ref = tmp_path / "reference"
    res = run([*STUDY, "seed=1", f"hydra.sweep.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    for name in ("metrics.csv", "eval.csv", "updates.csv"):
        assert rows(again / killed.name / name) == rows(ref / killed.name / name), name
    # restoring again leaves the continued runs alone
    res = forkserver.run(["-m", "results.restore", str(pub), str(again)], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0 and "restored 0 runs" in res.stdout and "2 already there" in res.stdout
    assert len(rows(again / killed.name / "metrics.csv")) == 12
    # publishing the finished study keeps only the policies of its runs: probes play them elsewhere
    res = forkserver.run(["-m", "results.publish", str(again), str(pub), "--resumable"], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0 and not list(pub.rglob("*.pt")) and not list(pub.rglob("checkpoints"))
    assert stored(tmp_path) == both
    from curriculum.checkpoint import read as read_checkpoint
    for d in (done, again / killed.name):
        ck = read_checkpoint(d / "checkpoints" / "last.pt", "test")
        assert ck["policy_only"] and ck["agent"]["buf"] is None and ck["agent"]["policy_opt"]["state"] == {}
    elsewhere = tmp_path / "elsewhere"
    res = forkserver.run(["-m", "results.restore", str(pub), str(elsewhere)], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0 and "(0 to resume from a checkpoint, 2 finished with their policies)" in res.stdout
    probes = [run(["results.probe", str(d), "--episodes", "4"], script="-m") for d in (again, elsewhere)]
    assert probes[0].returncode == 0 and "| all runs | 2 |" in probes[0].stdout, probes[0].stderr[-2000:]
    assert probes[1].returncode == 0 and probes[1].stdout == probes[0].stdout, probes[1].stderr[-2000:]
    # a finished run's whole checkpoint (written before the trim) is not stored: megabytes for nothing
    ck = read_checkpoint(again / done.name / "checkpoints" / "last.pt", "test")
    ck.pop("policy_only")
    from curriculum.checkpoint import save as save_checkpoint
    save_checkpoint(again / done.name, ck)
    res = forkserver.run(["-m", "results.publish", str(again), str(pub), "--resumable"], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0 and stored(tmp_path) == [f"published/{killed.name}/checkpoints/last.pt"]


def stored(repo: Path) -> list:
    """The files the checkpoint store's ref holds in repo."""
    res = subprocess.run(["git", "-C", str(repo), "ls-tree", "-r", "--name-only", "refs/stepwise/checkpoints"],
                         capture_output=True, text=True, check=True)
    return res.stdout.split()


def test_a_run_directory_in_use_refuses_a_second_process_and_keeps_the_holders_files(tmp_path):
    from curriculum.run_dir import claimed
    out = tmp_path / "run"
    single = [a for a in STUDY if a != "-m"] + [f"hydra.run.dir={out}"]
    res = run([*single, "seed=0"])
    assert res.returncode == 0, res.stderr[-2000:]
    before, made_with = digests(out), hydra_files(out)
    with claimed(out):  # this test process is the holder, as a running job is
        res = run([*single, "seed=1"])  # another config into the same directory
        assert res.returncode == 2
        assert res.stderr.strip().splitlines()[-1] == (
            f"stepwise: error: {out} is being run by another process (pid {os.getpid()}); "
            "wait for it to end, or stop it first")
        assert hydra_files(out) == made_with  # the refused job wrote no config of its own
        res = run([f"resume={out}"])
        assert res.returncode == 2 and "is being run by another process" in res.stderr
    assert digests(out) == before and hydra_files(out) == made_with
    res = run([*single, "seed=0"])  # released: the finished run is found and skipped
    assert res.returncode == 0 and "already finished: skipped" in res.stdout + res.stderr


def test_a_study_leaves_a_job_another_process_is_running_to_it_and_runs_the_rest(tmp_path):
    from curriculum.run_dir import claimed
    sweep = tmp_path / "study"
    res = run([*STUDY, "seed=0", f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    held = next(sweep.glob("*seed=0*"))
    (held / "summary.json").unlink()  # as if still running
    metrics = (held / "metrics.csv").read_bytes()
    with claimed(held):
        res = run([*STUDY, "seed=0,1", f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"job 0 skipped: {held} is being run by another process (pid {os.getpid()})" in res.stdout + res.stderr
    assert not (held / "summary.json").exists() and (held / "metrics.csv").read_bytes() == metrics  # left alone
    other = sweep / held.name.replace("seed=0", "seed=1")
    assert json.loads((other / "summary.json").read_text())["status"] == "finished"


def test_continue_studies_runs_publishes_and_on_a_new_machine_skips_what_is_done(tmp_path):
    script = ROOT / "results" / "continue_studies.sh"
    spec = "tiny:" + ":".join(["paper_env2", *STUDY[2:], "seed=0,1"])
    env = {**os.environ, "RESULTS": str(tmp_path / "published"), "RUNS": str(tmp_path / "first"),
           "PY": forkserver.python(), "MUJOCO_GL": "disable"}
    res = subprocess.run([str(script), spec], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    pub = tmp_path / "published" / "tiny"
    summaries = [json.loads(p.read_text()) for p in pub.glob("*/summary.json")]
    assert len(summaries) == 2 and all(s["status"] == "finished" for s in summaries)
    assert not list(pub.rglob("*.pt"))
    assert "2 jobs: 2 finished; 0 episodes left" in res.stdout  # results.status at the end
    for job in (tmp_path / "first" / "paper_env2").glob("*seed=*"):  # two lanes, each job run once
        assert [int(r["episode"]) for r in rows(job / "metrics.csv")] == list(range(1, 13))
    # a new machine, the study given as two arguments (one per seed): restored and published once
    halves = [spec.replace("seed=0,1", f"seed={k}") for k in (0, 1)]
    res = subprocess.run([str(script), *halves], cwd=ROOT, env={**env, "RUNS": str(tmp_path / "second")},
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.count("restored 2 runs") == 1 and res.stdout.count("published 2 runs") == 1
    jobs = sorted((tmp_path / "first" / "paper_env2").glob("*seed=*"))
    assert len(jobs) == 2
    for job in jobs:
        assert digests(tmp_path / "second" / "paper_env2" / job.name) == digests(job)  # restored, then skipped


def test_continue_studies_runs_a_search_as_two_sweepers_of_one_study_and_continues_it_elsewhere(tmp_path):
    script = ROOT / "results" / "continue_studies.sh"
    tiny = ["hydra.sweeper.n_trials=3", "curriculum.stages.train.episodes=8", "env.time_limit=1.0", "sim.num_envs=4",
            "eval.every=4", "eval.episodes=2", "agent.epochs=2", "agent.minibatches=2"]
    spec = ":".join(["tiny_search", "search=ppo", *tiny])
    env = {**os.environ, "RESULTS": str(tmp_path / "published"), "RUNS": str(tmp_path / "first"),
           "PY": forkserver.python(), "MUJOCO_GL": "disable"}
    res = subprocess.run([str(script), spec], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    # results.status at the end: the trials from the storage, each with its run directory's episodes
    table = [line.split(" | ") for line in res.stdout.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert sorted(int(r[0][2:]) for r in table) == [0, 1, 2] and {r[1] for r in table} == {"complete"}
    assert all(r[3] == r[4] == "8" for r in table)  # episodes run = planned
    best = max(table, key=lambda r: float(r[2]))
    assert f"3 of 3 trials: 3 complete; best value {best[2]} (trial {best[0][2:]}); about 0.0 h" in res.stdout
    pub = tmp_path / "published" / "tiny_search"
    assert (pub / "optuna.journal.gz").exists() and len(list(pub.glob("trial_*/summary.json"))) == 3
    # a new machine: the search restored with its storage, nothing more asked
    res = subprocess.run([str(script), spec], cwd=ROOT, env={**env, "RUNS": str(tmp_path / "second")},
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "restored 3 runs" in res.stdout and "3 of 3 trials: 3 complete; best value" in res.stdout
    assert sorted(p.name for p in (tmp_path / "second" / "tiny_search").glob("trial_*")) == \
        ["trial_0", "trial_1", "trial_2"]


def test_sigterm_to_continue_studies_checkpoints_each_running_job_at_its_last_row_and_publishes_it(tmp_path):
    import signal
    import time
    script = ROOT / "results" / "continue_studies.sh"
    long = {"curriculum.stages.train.episodes=12": "curriculum.stages.train.episodes=400",
            "eval.every=4": "eval.every=100", "checkpoint_every=4": "checkpoint_every=1000"}
    spec = "tiny:" + ":".join(["paper_env2", *[long.get(a, a) for a in STUDY[2:]], "seed=0,1"])
    # real python processes (not forkserver.python()): what is left running is found by command line
    env = {**os.environ, "RESULTS": str(tmp_path / "published"), "RUNS": str(tmp_path / "runs"),
           "STORE": str(tmp_path / "carried"), "PY": sys.executable, "MUJOCO_GL": "disable"}
    proc = subprocess.Popen([str(script), spec], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    metrics = lambda: list((tmp_path / "runs" / "paper_env2").glob("*seed=*/metrics.csv"))
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not (
            len(metrics()) == 2 and all(len(rows(m)) >= 20 for m in metrics())):
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)  # to the script alone: it stops its lanes' runs itself
    out = proc.communicate(timeout=120)[0]
    assert proc.returncode == 143, out[-2000:]
    assert "continue_studies.sh: stopped; the same command continues every study" in out
    assert "Killed" not in out  # the publisher is disowned: bash reports nothing when it is killed
    published = sorted((tmp_path / "published" / "tiny").glob("*seed=*"))
    assert len(published) == 2
    store = Store(tmp_path / "published" / "tiny", tmp_path / "carried")  # STORE: the directory given
    assert not (tmp_path / "published" / ".stepwise-checkpoints").exists()
    for job in published:  # each run's own directory and its stored checkpoint end at its last row
        own = tmp_path / "runs" / "paper_env2" / job.name
        data = store.fetch(job / "checkpoints" / "last.pt")
        assert data == (own / "checkpoints" / "last.pt").read_bytes() and not (job / "checkpoints").exists()
        ck = from_bytes(data, job)
        kept = len(rows(own / "metrics.csv"))
        assert 20 <= kept < 400 and ck["progress"]["episodes"] == kept and ck["mid_stage"]
        assert not (own / "summary.json").exists()
    alive = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True).stdout.split()
    assert not alive, f"processes still running: {alive}"


def test_a_study_whose_config_changed_refuses_the_old_job_and_keeps_its_files(tmp_path):
    sweep = tmp_path / "study"
    res = run([*STUDY, "seed=0", f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    job = next(sweep.glob("*seed=0*"))
    before, made_with = digests(job), hydra_files(job)
    # the same job name, but the study's own yaml now evaluates differently
    conf = tmp_path / "conf" / "experiment"
    conf.mkdir(parents=True)
    text = (ROOT / "conf" / "experiment" / "paper_env2.yaml").read_text()
    (conf / "paper_env2b.yaml").write_text(text.replace("eval: {every: 500, episodes: 32}",
                                                        "eval: {every: 500, episodes: 32, greedy: true}"))
    res = run([*[a.replace("paper_env2", "paper_env2b") for a in STUDY], "seed=0", f"hydra.sweep.dir={sweep}",
               "--config-dir", str(tmp_path / "conf")])
    assert res.returncode != 0
    assert "holds a run with a different config (eval.greedy: False -> True)" in res.stderr
    assert digests(job) == before and hydra_files(job) == made_with


def test_published_results_compare_exactly_like_the_run_directories_and_stay_as_published(tmp_path):
    sweep, pub = tmp_path / "study", tmp_path / "published"
    res = run(["-m", "+experiment=paper_env2", "agent=reinforce", *TINY, "seed=0,1", "curriculum.stages.train.episodes=4",
               f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    from results.publish import publish
    assert len(publish(sweep, pub)) == 4
    assert not list(pub.rglob("*.pt")) and list(pub.rglob("metrics.csv.gz"))
    tables = []
    for d in (sweep, pub):
        res = forkserver.run(["compare.py", str(d), "--baseline", "reward=sparse",
                              "--out", str(tmp_path / f"cmp_{d.name}")], cwd=ROOT, capture_output=True, text=True)
        assert res.returncode == 0, res.stderr[-2000:]
        tables.append((tmp_path / f"cmp_{d.name}" / "results.csv").read_text())
        plots = sorted(p.name for p in (tmp_path / f"cmp_{d.name}").glob("*.png"))
        assert "success_vs_episodes.png" in plots
        tables.append(plots)  # the same plots from both (rewards.png only if a shaping reward came)
    assert tables[0] == tables[2] and tables[1] == tables[3]
    assert "diff_final_p" in tables[0]
    # a run directory whose .hydra/ changed since (Hydra rewrote it before each sitting, until
    # run.py wrote it itself) is left as published; a job redone is published anew
    first, second = sorted(p.parent.parent for p in sweep.glob("*/.hydra/config.yaml"))[:2]
    published = {q: q.read_bytes() for q in pub.rglob("*") if q.is_file()}
    for job in (first, second):
        config = job / ".hydra" / "config.yaml"
        config.write_text(config.read_text().replace("eval:\n", "eval:\n  added_later: 1\n", 1))
    summary = json.loads((second / "summary.json").read_text())
    (second / "summary.json").write_text(json.dumps({**summary, "wall_seconds": summary["wall_seconds"] + 1}))
    gone = [pub / first.name / "eval.csv", pub / first.name / "metrics.csv.gz"]
    for q in gone:
        q.unlink()  # deleted by hand: publishing again puts them back as they were
    publish(sweep, pub)
    changed = {q.relative_to(pub) for q, data in published.items() if q.read_bytes() != data}
    assert changed == {(second / name).relative_to(sweep) for name in (".hydra/config.yaml", "summary.json")}


def uncompared_studies():
    """Published studies that no committed table reads (tests/test_committed_tables.py compares those)."""
    read = " ".join(cmd for cmd, _ in COMPARISONS) + " "
    return sorted(p.name for p in (ROOT / "docs" / "results").iterdir()
                  if p.is_dir() and not p.name.startswith(".")  # .checkpoints: a store, no study
                  and not re.search(rf"docs/results/{p.name}[/\s]", read))


@pytest.mark.parametrize("study", uncompared_studies())
def test_compare_reads_the_committed_paper_results_as_they_are(study, tmp_path):
    # studies that compare (or search) decision rates compare different tasks on purpose
    mixed = ["--mixed-tasks"] if study in ("decision_rate", "search_ppo") else []
    res = forkserver.run(["compare.py", str(ROOT / "docs" / "results" / study), "--no-plots", *mixed,
                          "--out", str(tmp_path / study)], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    rows_ = list(csv.DictReader(open(tmp_path / study / "results.csv")))
    assert rows_ and all(int(r["seeds"]) >= 1 for r in rows_)


def test_every_published_study_is_compared_by_a_test():
    assert len(uncompared_studies()) >= 5 and {"env2_full", "env3_full"}.isdisjoint(uncompared_studies())


def test_compare_at_final_stage_episodes_picks_each_runs_evaluation_by_hand(tmp_path):
    # three_stage (4 + 4 + 4 episodes) against none (12) at equal budget, episodes_scale 0.0004
    sweep = tmp_path / "env3"
    res = run(["-m", "+experiment=paper_env3", "agent=reinforce", *TINY, "seed=0,1", "curriculum.episodes_scale=0.0004",
               f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    # the evaluations' success replaced by known numbers, so picking the wrong one shows
    want = {"none": [], "three_stage": []}
    for ev in sweep.glob("*/eval.csv"):
        table = rows(ev)
        seed = 0 if "seed=0" in ev.parent.name else 1
        for r in table:
            r["success_rate"] = str(int(r["final_stage_episode"]) / 10 + seed / 100 + int(r["episode"]) / 1000)
        with open(ev, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(table[0]))
            w.writeheader()
            w.writerows(table)
        at4 = [float(r["success_rate"]) for r in table if 0 < int(r["final_stage_episode"]) <= 4][-1]
        want["three_stage" if "three_stage" in ev.parent.name else "none"].append(at4)
    assert len(want["none"]) == len(want["three_stage"]) == 2
    out = tmp_path / "cmp"
    res = forkserver.run(["compare.py", str(sweep), "--no-plots", "--at-final-stage", "4",
                          "--baseline", "curriculum=none", "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    with open(out / "results.csv") as f:
        header = next(csv.reader(f))
    assert len(header) == len(set(header))  # every column once
    got = {r["condition"]: r for r in csv.DictReader(open(out / "results.csv"))}
    assert set(got) == {"curriculum=none", "curriculum=three_stage"}
    for c in want:
        assert float(got[f"curriculum={c}"]["success_at_final_stage_4_mean"]) == pytest.approx(sum(want[c]) / 2)
    diff = sum(want["three_stage"]) / 2 - sum(want["none"]) / 2
    assert float(got["curriculum=three_stage"]["diff_at_final_stage"]) == pytest.approx(diff)
    assert "success at final-stage 4" in res.stdout
    # beyond the curriculum's 4 final-stage episodes: one message, no table
    res = forkserver.run(["compare.py", str(sweep), "--no-plots", "--at-final-stage", "6",
                          "--baseline", "curriculum=none", "--out", str(tmp_path / "cmp6")],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 2 and "fewer final-stage episodes" in res.stderr


def test_a_baseline_named_by_comma_separated_pairs_needs_no_quotes(tmp_path):
    study = ROOT / "docs" / "results" / "decision_rate"
    ok = forkserver.run(["compare.py", str(study), "--mixed-tasks", "--no-plots", "--baseline",
                         "agent=ppo,env.control_timestep=0.1", "--out", str(tmp_path / "a")],
                        cwd=ROOT, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr[-1500:]
    rows_ = list(csv.DictReader(open(tmp_path / "a" / "results.csv")))
    base = [r for r in rows_ if not r.get("diff_final")]
    assert len(base) == 1 and "agent=ppo" in base[0]["condition"] and "control_timestep=0.1" in base[0]["condition"]
    bad = forkserver.run(["compare.py", str(study), "--mixed-tasks", "--no-plots", "--baseline",
                          "agent=sac", "--out", str(tmp_path / "b")], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "agent=sac" in bad.stderr and "agent=reinforce" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_sigterm_to_a_joblib_study_stops_its_workers_and_the_study_resumes(tmp_path):
    import signal
    import time
    args = ["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "sim.nthread=1",
            "seed=0,1", "curriculum=single", "curriculum.stages.train.episodes=96", "env.time_limit=1.0",
            "sim.num_envs=4", "eval.every=0", "checkpoint_every=8", "progress=false",
            f"hydra.sweep.dir={tmp_path}", "hydra.sweep.subdir=${hydra.job.override_dirname}"]
    parent = start(args)
    ckpts = lambda: list(tmp_path.glob("*/checkpoints/last.pt"))
    deadline = time.time() + 240
    while len(ckpts()) < 2 and time.time() < deadline and parent.poll() is None:
        time.sleep(0.5)
    assert len(ckpts()) == 2, "both jobs checkpointed"
    children = [int(p.parent.name) for p in Path("/proc").glob("[0-9]*/stat")
                if p.read_text().rsplit(")", 1)[1].split()[1] == str(parent.pid)]
    assert children, "the launcher's workers"
    parent.send_signal(signal.SIGTERM)
    parent.wait(timeout=30)
    time.sleep(3)
    alive = [pid for pid in children if Path(f"/proc/{pid}").exists()
             and Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]
    assert not alive, f"workers still running: {alive}"
    sizes = {p: p.stat().st_size for p in tmp_path.glob("*/metrics.csv")}
    time.sleep(2)
    assert sizes == {p: p.stat().st_size for p in tmp_path.glob("*/metrics.csv")}  # nobody writes on
    for metrics in tmp_path.glob("*/metrics.csv"):  # each worker checkpointed at its last row: nothing lost
        ck = read_checkpoint(metrics.parent / "checkpoints" / "last.pt", "test")
        assert ck["progress"]["episodes"] == len(list(csv.DictReader(open(metrics)))) < 96
    res = run(args)  # the same command again (forked from the test's server: no imports to pay)
    assert res.returncode == 0, res.stderr[-2000:]
    logs = "".join(p.read_text() for p in tmp_path.glob("*/run.log"))
    assert logs.count("resuming from its checkpoint") == 2, logs[-2000:]
    for metrics in tmp_path.glob("*/metrics.csv"):
        assert [int(r["episode"]) for r in csv.DictReader(open(metrics))] == list(range(1, 97))


def study_loop():
    """The docs' "study loop" commands (docs/reference/launcher.md), as a user's shell would split them."""
    lines, out, i = doc_lines(), [], 0
    while i < len(lines):
        cmd = lines[i].strip()
        while cmd.endswith("\\"):
            i += 1
            cmd = cmd[:-1].rstrip() + " " + lines[i].strip()
        if cmd.startswith("python ") and "# the study loop" in cmd:
            out.append(cmd.split("  #")[0].split())
        i += 1
    return out


def test_the_readme_study_loop_runs_publishes_compares_and_skips_finished_jobs_when_run_again(tmp_path):
    loop = study_loop()
    assert [c[1] for c in loop] == ["run.py", "-m", "compare.py"]
    for p in ROOT.iterdir():  # a scratch project: the code linked, runs/ and docs/ its own
        if p.name not in ("runs", "docs", ".git", ".venv") and not p.name.startswith("."):
            (tmp_path / p.name).symlink_to(p)
    env = {**os.environ, "MUJOCO_GL": "disable"}
    go = lambda args: forkserver.run([*args[1:]], cwd=tmp_path, env=env, capture_output=True,
                                     text=True, timeout=900)
    res = go(loop[0])
    assert res.returncode == 0, res.stderr[-2000:]
    sweep = tmp_path / "runs" / "studies" / "paper_env3"
    jobs = finished_jobs(sweep)
    assert len(jobs) == 4 and all(s["status"] == "finished" for s in jobs.values())  # 2 curricula x 2 seeds
    before = {name: digests(sweep / name) for name in jobs}
    for step in loop[1:]:
        res = go(step)
        assert res.returncode == 0, res.stderr[-2000:]
    out = tmp_path / "docs" / "results" / "my_env3" / "comparison"
    table = list(csv.DictReader(open(out / "results.csv")))
    assert sorted(r["condition"] for r in table) == ["curriculum=none", "curriculum=three_stage"]
    assert all(r["seeds"] == "2" for r in table)
    other = next(r for r in table if r["condition"] == "curriculum=three_stage")
    for key in ("diff_final", "diff_final_p", "diff_at_final_stage", "diff_at_final_stage_p",
                "success_at_final_stage_4_mean"):
        assert other[key] not in ("", "nan"), key
    assert {"success_vs_episodes.png", "success_vs_final_stage_episodes.png"} <= {p.name for p in out.glob("*.png")}
    assert "Δ success at final-stage 4" in (out / "results.md").read_text()  # the differences table
    # the study again: every job is finished, so nothing runs and nothing changes
    res = go(loop[0])
    assert res.returncode == 0, res.stderr[-2000:]
    assert {name: digests(sweep / name) for name in jobs} == before


@pytest.mark.parametrize("study", ["selfplay_env3", "validate_shaping_env2"])  # studies continued at newer commits
def test_a_running_studys_finished_jobs_compose_to_their_recorded_digest_with_todays_code(study):
    """An option added since a study began is, at its default, no new job (curriculum/restart.py
    LATER_KEYS): each finished job's overrides, composed with today's conf/, give the digest its
    summary recorded, so the study continues at a newer commit instead of refusing its own runs."""
    import yaml
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from curriculum.experiment import register_schema
    from curriculum.restart import digest
    register_schema()  # conf/config.yaml's schema, as run.py registers it
    summaries = sorted((ROOT / "docs" / "results" / study).glob("*/summary.json"))
    assert len(summaries) >= 4
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        for summary in summaries:
            overrides = yaml.safe_load((summary.parent / ".hydra" / "overrides.yaml").read_text())
            today = compose(config_name="config", overrides=overrides)
            assert digest(OmegaConf.to_object(today)) == json.loads(summary.read_text())["config_digest"], \
                summary.parent.name
