"""The Optuna sweeper on the real run.py: trials, storage, resume, pruning, failures, two processes."""
import csv
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import optuna
import pytest
import sqlalchemy
from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution
from optuna.trial import TrialState

from config_error import ConfigError
from sweeps import space
from sweeps.shared_study import fail_stale_trials, heartbeats
from sweeps.study import made_by_another, open_storage
from tests.cli import ROOT, TINY_SINGLE, run, start

SWEEP = ["-m", "hydra/sweeper=optuna", "hydra.sweeper.sampler.name=random", "hydra.sweeper.sampler.seed=1",
         "reward.terms.first_touch.weight=interval(0,2)"] + TINY_SINGLE


def trials(storage, study="stepwise"):
    return optuna.load_study(study_name=study, storage=open_storage(str(storage))).get_trials()


def test_search_spaces_follow_hydra_grammar():
    s = space.parse(["a=interval(0,2)", "b=range(1000,5001,1000)", "c=choice(x,y)", "d=tag(log,interval(1e-3,1))",
                     "+e.f=1,2", "g=3", "i=tag(log,range(1,100))"])
    assert s.distributions == {"a": FloatDistribution(0.0, 2.0), "b": IntDistribution(1000, 5000, step=1000),
                               "c": CategoricalDistribution(["x", "y"]), "d": FloatDistribution(1e-3, 1.0, log=True),
                               "e.f": CategoricalDistribution([1, 2]), "i": IntDistribution(1, 99, log=True)}
    assert s.fixed == ["g=3"]
    assert s.overrides({"a": 0.5, "e.f": 2}) == ["g=3", "a=0.5", "+e.f=2"]
    assert space.parse(["b=range(1,4)", "c=x,y"]).grid() == {"b": [1, 2, 3], "c": ["x", "y"]}
    later = space.parse(["a=interval(0,1)", "b=1", "a=0.5", "b=range(1,4)"])  # the later override wins
    assert later.fixed == ["a=0.5"] and list(later.distributions) == ["b"]
    from hydra.core.override_parser.overrides_parser import OverridesParser
    for value in ("plain", "a b,c'd", "x=(1)"):  # a sampled choice survives the trip into a job's overrides
        assert OverridesParser.create().parse_override(f"k={space.format_value(value)}").value() == value
    with pytest.raises(ConfigError, match="no grid"):
        space.parse(["a=interval(0,1)"]).grid()
    with pytest.raises(ConfigError, match="low end"):
        space.parse(["a=interval(2,1)"])
    with pytest.raises(ConfigError, match="above 0"):
        space.parse(["a=tag(log,interval(0,1))"])


def test_a_tiny_study_completes_its_trials_and_a_second_sweep_continues_it(tmp_path):
    res = run(SWEEP + ["hydra.sweeper.n_trials=2", "eval.every=3", f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    done = trials(tmp_path / "optuna.journal")
    assert [(t.number, t.state) for t in done] == [(0, TrialState.COMPLETE), (1, TrialState.COMPLETE)]
    for t in done:
        run_dir = tmp_path / f"trial_{t.number}"
        # staggered starts: the 4 envs end their episodes at different steps, so evaluations run
        # at the scheduled episodes 3 and 6 (in lockstep they ran at 4 and 8), and report there
        assert [e.split(",")[1] for e in (run_dir / "eval.csv").read_text().split()[1:]] == ["3", "6"]
        assert list(t.intermediate_values) == [3, 6]
        assert t.user_attrs["run_dir"] == str(run_dir)
        assert json.loads((run_dir / "trial.json").read_text())["number"] == t.number
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["status"] == "finished" and t.value == pytest.approx(summary["objective"])
        config = (run_dir / ".hydra" / "config.yaml").read_text()
        assert f"first_touch:\n      weight: {t.params['reward.terms.first_touch.weight']}" in config
    best = json.loads((tmp_path / "optuna_best.json").read_text())
    assert best[0]["number"] in (0, 1)
    # same sweep dir, so same storage: the study goes on from trial 2 to n_trials=3
    res = run(SWEEP + ["hydra.sweeper.n_trials=3", "eval.every=3", f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert [t.number for t in trials(tmp_path / "optuna.journal")] == [0, 1, 2]
    assert (tmp_path / "trial_2" / "summary.json").exists()
    # Optuna's own command line reads what the sweeper wrote
    optuna_cli = str(Path(sys.executable).parent / "optuna")
    cli = subprocess.run([optuna_cli, "best-trial", "--study-name", "stepwise", "--storage",
                          str(tmp_path / "optuna.journal"), "-f", "json"], capture_output=True, text=True, cwd=ROOT)
    assert cli.returncode == 0, cli.stderr[-1000:]
    assert json.loads(cli.stdout)["state"] == "COMPLETE"
    # compare.py reads a sweep directory: one row per sampled condition, named by its trial
    res = run([str(tmp_path), "--no-plots"], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "comparison" / "results.csv")))
    assert sorted(r["trials"] for r in rows) == ["0", "1", "2"]
    assert all(r["condition"].startswith("reward.terms.first_touch.weight=") for r in rows)


def test_a_grid_sweep_runs_every_grid_point_once_and_ends_cleanly(tmp_path):
    res = run(["-m", "hydra/sweeper=optuna", "hydra.sweeper.sampler.name=grid", "hydra.sweeper.n_trials=5",
               "reward.terms.first_touch.weight=choice(0,1)", "curriculum.stages.train.episodes=4,8"]
              + [a for a in TINY_SINGLE if not a.startswith("curriculum.stages.")] + [f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    done = trials(tmp_path / "optuna.journal")
    assert all(t.state == TrialState.COMPLETE for t in done)
    assert sorted((t.params["reward.terms.first_touch.weight"], t.params["curriculum.stages.train.episodes"])
                  for t in done) == [(0, 4), (0, 8), (1, 4), (1, 8)]  # n_trials=5 is capped at the grid's 4


def test_a_pruner_that_always_prunes_stops_every_trial_at_its_first_evaluation(tmp_path):
    res = run(SWEEP + ["hydra.sweeper.n_trials=2", "hydra.sweeper.pruner.name=threshold",
                       "+hydra.sweeper.pruner.options.lower=1.1", f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    done = trials(tmp_path / "optuna.journal")
    assert [t.state for t in done] == [TrialState.PRUNED] * 2
    for t in done:
        assert list(t.intermediate_values) == [4]  # step = total training episodes at the first evaluation
        summary = json.loads((tmp_path / f"trial_{t.number}" / "summary.json").read_text())
        assert summary["status"] == "pruned" and summary["episodes"] < 8 and "pruned" in summary["reason"]


def test_a_curriculum_trial_is_pruned_only_once_it_plays_its_final_stage(tmp_path):
    """The always-pruning pruner on the paper's three stages at 10 episodes each, evaluated every
    5: the evaluations in the first two stages are reported and never pruned; the first in the
    final stage prunes."""
    res = run(SWEEP[:5] + ["hydra.sweeper.n_trials=1", "hydra.sweeper.pruner.name=threshold",
                           "+hydra.sweeper.pruner.options.lower=1.1", "curriculum=three_stage_budget",
                           "curriculum.episodes_scale=0.002", "env.time_limit=0.5", "sim.num_envs=4", "eval.every=5",
                           "eval.episodes=2", "progress=false", f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    (t,) = trials(tmp_path / "optuna.journal")
    with open(tmp_path / "trial_0" / "eval.csv") as f:
        stages = [(int(r["episode"]), int(r["stage"])) for r in csv.DictReader(f)]
    first_final = next(episode for episode, stage in stages if stage == 2)
    assert t.state == TrialState.PRUNED and max(t.intermediate_values) == first_final
    assert sorted(t.intermediate_values) == [episode for episode, _ in stages]  # every evaluation reported
    assert {stage for _, stage in stages[:-1]} == {0, 1}  # and the earlier stages' evaluations did not prune


def test_a_trial_is_not_pruned_at_its_last_evaluation(tmp_path):
    """The always-pruning pruner: evaluated only at its last episode (8 of 8), the trial completes
    with its value, since a cut there saves nothing; evaluated at 4 as well, it is cut there."""
    for every, state in ((8, TrialState.COMPLETE), (4, TrialState.PRUNED)):
        res = run(SWEEP + ["hydra.sweeper.n_trials=1", "hydra.sweeper.pruner.name=threshold",
                           "+hydra.sweeper.pruner.options.lower=1.1", f"eval.every={every}",
                           f"hydra.sweep.dir={tmp_path / str(every)}"])
        assert res.returncode == 0, res.stderr[-2000:]
        (t,) = trials(tmp_path / str(every) / "optuna.journal")
        assert t.state == state and max(t.intermediate_values) == (8 if every == 8 else 4), (every, t.state)
    (done,) = trials(tmp_path / "8" / "optuna.journal")
    assert done.value == done.intermediate_values[8]  # its value is its last evaluation, as any complete trial's


def test_a_diverging_trial_is_failed_with_its_reason_and_the_sweep_goes_on(tmp_path):
    res = run(SWEEP + ["hydra.sweeper.n_trials=2", "agent.policy_lr=1e12", "agent.value_lr=1e12",
                       "agent.max_grad_norm=1e30", "curriculum.stages.train.episodes=200", "eval.every=0",
                       "env.time_limit=0.5", f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    done = trials(tmp_path / "optuna.journal")
    assert [t.state for t in done] == [TrialState.FAIL] * 2
    assert all("NaN in the learner" in t.user_attrs["fail_reason"] for t in done)
    assert json.loads((tmp_path / "trial_1" / "summary.json").read_text())["status"] == "failed"


def pg_url() -> str:
    """The CI's PostgreSQL: .ci/run sets STEPWISE_PG_URL after starting one (.ci/postgres.sh); else the test skips."""
    url = os.environ.get("STEPWISE_PG_URL")
    if not url:
        pytest.skip("STEPWISE_PG_URL is not set (.ci/postgres.sh starts a local PostgreSQL)")
    return url


def two_sweepers(storage: str, study: str, tmp_path):
    """Two sweeper processes started together on one storage and study; their trials."""
    procs = [start([*SWEEP, "hydra.sweeper.n_trials=4", f"hydra.sweeper.study_name={study}",
                    f"hydra.sweeper.storage='{storage}'", f"hydra.sweep.dir={tmp_path / name}"])
             for name in ("a", "b")]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err[-2000:]
    return trials(storage, study)


@pytest.mark.parametrize("backend", ["journal", "postgresql"])
def test_two_sweepers_on_one_storage_share_the_study_without_duplicates(backend, tmp_path):
    if backend == "journal":
        storage = str(tmp_path / "shared.journal")
    else:
        storage = pg_url()
    done = two_sweepers(storage, f"shared_{tmp_path.name}", tmp_path)
    numbers = [t.number for t in done]
    assert sorted(numbers) == [0, 1, 2, 3]  # counting and asking hold one lock on this machine: no overshoot
    assert all(t.state == TrialState.COMPLETE for t in done)
    run_dirs = [t.user_attrs["run_dir"] for t in done]
    assert len(set(run_dirs)) == len(run_dirs)
    assert len({t.user_attrs["sweeper"] for t in done}) == 2  # both processes ran trials


def pg_schema(name: str):
    """An engine on the CI's PostgreSQL and a URL whose tables go to a fresh schema `name`:
    for Optuna, a new database."""
    url = pg_url()
    engine = sqlalchemy.create_engine(url)
    with engine.begin() as c:
        c.execute(sqlalchemy.text(f"DROP SCHEMA IF EXISTS {name} CASCADE"))
        c.execute(sqlalchemy.text(f"CREATE SCHEMA {name}"))
    return engine, f"{url}?options=-csearch_path%3D{name}"


def test_opening_a_new_postgresql_storage_while_another_process_creates_its_tables_waits_and_succeeds():
    schema = f"race_{os.getpid()}"
    engine, url = pg_schema(schema)
    opened = {}

    def open_it():
        try:
            opened["storage"] = open_storage(url)
        except Exception as e:  # the assertion below shows it
            opened["error"] = repr(e)

    with engine.connect() as other:  # another process, midway through creating Optuna's tables
        other.execute(sqlalchemy.text(f"SET search_path TO {schema}"))
        other.execute(sqlalchemy.text("CREATE TYPE studydirection AS ENUM ('NOT_SET', 'MINIMIZE', 'MAXIMIZE')"))
        thread = threading.Thread(target=open_it)
        thread.start()
        for _ in range(300):  # until this one's CREATE TYPE waits for the other's transaction
            with engine.connect() as watch:  # a new transaction: pg_stat_activity is read once in each
                if watch.execute(sqlalchemy.text("SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = "
                                                 "'Lock' AND datname = current_database()")).scalar():
                    break
            time.sleep(0.1)
        else:
            pytest.fail(f"open_storage never waited on the other transaction: {opened}")
        other.commit()
    thread.join(60)
    assert "storage" in opened, opened
    optuna.create_study(study_name="s", storage=opened["storage"]).ask()
    engine.dispose()


def test_only_already_exists_errors_are_taken_for_another_process_making_the_tables():
    schema = f"codes_{os.getpid()}"
    engine, _ = pg_schema(schema)
    with engine.connect() as c:
        c.execute(sqlalchemy.text(f"SET search_path TO {schema}"))
        c.execute(sqlalchemy.text("CREATE TYPE t AS ENUM ('a')"))
        c.commit()
        with pytest.raises(sqlalchemy.exc.ProgrammingError) as twice:
            c.execute(sqlalchemy.text("CREATE TYPE t AS ENUM ('a')"))
        c.rollback()
        with pytest.raises(sqlalchemy.exc.ProgrammingError) as missing:
            c.execute(sqlalchemy.text("SELECT * FROM no_such_table"))
    assert made_by_another(twice.value) and not made_by_another(missing.value)
    engine.dispose()


def test_workers_share_one_study_in_one_sweep_dir(tmp_path):
    res = run(SWEEP + ["hydra.sweeper.n_trials=6", "hydra.sweeper.workers=2", "sim.nthread=1",
                       f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    done = trials(tmp_path / "optuna.journal")
    assert sorted(t.number for t in done) == list(range(6)) and all(t.state == TrialState.COMPLETE for t in done)
    assert sorted(p.name for p in tmp_path.glob("trial_*")) == [f"trial_{n}" for n in range(6)]
    owners = {t.user_attrs["sweeper"] for t in done}
    assert len(owners) == 2, owners  # the first process and its worker both ran trials
    assert "Launching 1 jobs" in (tmp_path / "worker_1.log").read_text()
    params = [t.params["reward.terms.first_touch.weight"] for t in done]
    assert len(set(params)) == 6  # the worker's sampler has a seed of its own
    assert json.loads((tmp_path / "optuna_best.json").read_text())[0]["number"] in range(6)


def test_heartbeats_keep_a_running_trial_alive_and_their_end_makes_it_stale(tmp_path):
    storage = open_storage(f"sqlite:///{tmp_path / 'study.db'}", heartbeat=1)
    study = optuna.create_study(study_name="s", storage=storage)
    trial = study.ask()
    with heartbeats(storage, [trial._trial_id]):
        time.sleep(3)  # longer than the 2 s a trial may go without a heartbeat
        assert fail_stale_trials(storage, study._study_id) == []
    time.sleep(3)
    assert fail_stale_trials(storage, study._study_id) == [trial.number]
    (t,) = study.get_trials()
    assert t.state == TrialState.FAIL and "no heartbeat for over 2 s" in t.user_attrs["fail_reason"]


@pytest.mark.filterwarnings("ignore:Heartbeat of storage")  # this test asks trials itself, outside optimize
def test_a_resumed_rdb_sweep_fails_a_trial_whose_sweeper_on_another_host_stopped_and_resumes_this_hosts(tmp_path):
    import socket
    import subprocess
    from sweeps.shared_study import _boot
    url = f"sqlite:///{tmp_path / 'study.db'}"
    storage = open_storage(url, heartbeat=1)
    study = optuna.create_study(study_name="stepwise", storage=storage, direction="maximize")
    lost = study.ask()
    lost.set_user_attr("sweeper", "another-host:1")  # not this host: only its silence shows it is gone
    dead = subprocess.Popen(["true"])  # a sweeper on this host whose sitting ended: its pid is gone
    dead.wait()
    ended = study.ask({"reward.terms.first_touch.weight": FloatDistribution(0.0, 2.0)})
    ended.set_user_attr("sweeper", f"{socket.gethostname()}:{dead.pid}:{_boot()}")
    for t in (lost, ended):
        storage.record_heartbeat(t._trial_id)
    time.sleep(2.5)
    res = run(SWEEP + ["hydra.sweeper.n_trials=2", "hydra.sweeper.heartbeat=1", f"hydra.sweeper.storage='{url}'",
                       f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    done = trials(url)
    assert [t.state for t in done] == [TrialState.FAIL, TrialState.COMPLETE]
    assert "its sweeper stopped" in done[0].user_attrs["fail_reason"]
    assert done[1].user_attrs["resumed"] == 1 and (tmp_path / "trial_1" / "summary.json").exists()
    assert "Warning" not in res.stderr  # Optuna's warnings about heartbeats outside optimize are silenced


def test_multi_objective_study_in_an_rdb_storage_records_both_metrics(tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    res = run(SWEEP + ["hydra.sweeper.n_trials=1", "hydra.sweeper.direction=[maximize,minimize]",
                       "hydra.sweeper.metrics=[objective,env_steps]", f"hydra.sweeper.storage='{url}'",
                       f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    (t,) = trials(url)
    summary = json.loads((tmp_path / "trial_0" / "summary.json").read_text())
    assert t.values == [summary["objective"], summary["env_steps"]]
    # the sweepers' ask lock lies beside the database file, not in the temp dir where nothing removes it
    assert (tmp_path / "study.db.ask-lock").is_file()
    hashed = hashlib.sha1(url.encode()).hexdigest()[:16]
    assert not (Path(tempfile.gettempdir()) / f"stepwise-ask-{hashed}.lock").exists()


@pytest.mark.parametrize("override,needle", [
    ("hydra.sweeper.sampler.name=bogus", "hydra.sweeper.sampler.name='bogus': allowed tpe, random"),
    ("hydra.sweeper.pruner.name=bogus", "hydra.sweeper.pruner.name='bogus': allowed none, median"),
    ("+hydra.sweeper.pruner.options.bogus=1", "hydra.sweeper.pruner.options for none"),
    ("hydra.sweeper.metrics=[objective,env_steps]", "needs one direction each"),
    ("hydra.sweeper.direction=up", "allowed maximize, minimize"),
    ("hydra.sweeper.workers=0", "workers=0, heartbeat=60: each must be >= 1"),
    (["hydra.sweeper.workers=2", "hydra.sweeper.storage='sqlite:///x.db'"], "with SQLite storage"),
    ("hydra.sweeper.colour=red", "colour"),
    ("hydra.sweeper.storage='not a url://x'", "is not a database URL; allowed dialect://"),
    ("hydra.sweeper.storage='sqlite:////nonexistent/dir/s.db'", "cannot connect (unable to open database file)"),
])
def test_bad_sweeper_options_fail_before_any_trial(override, needle, tmp_path):
    overrides = override if isinstance(override, list) else [override]
    res = run(SWEEP + overrides + [f"hydra.sweep.dir={tmp_path}"], timeout=120)
    assert res.returncode != 0
    assert needle in res.stderr, res.stderr[-1500:]
    assert not list(tmp_path.glob("trial_*"))


def test_a_sweep_run_again_resumes_the_trial_its_killed_sweeper_left_running_from_its_checkpoint(tmp_path):
    """kill -9 of a sweeper mid-trial (a session's end); the search published --resumable and
    restored into a new directory (a fresh checkout); the same command there runs that trial on
    from its checkpoint (the same number, params, rows and value as an uninterrupted sweep's) and
    then the rest of the study."""
    from tests.cli import kill_when
    args = SWEEP + ["hydra.sweeper.n_trials=2", "curriculum.stages.train.episodes=24", "checkpoint_every=4"]
    ref, killed, out = tmp_path / "ref", tmp_path / "killed", tmp_path / "restored"
    res = run(args + [f"hydra.sweep.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    proc = start(args + [f"hydra.sweep.dir={killed}"])
    kill_when(proc, killed / "trial_0" / "checkpoints" / "last.pt",
              lambda st: st["mid_stage"] and st["progress"]["episodes"] >= 8)
    assert not (killed / "trial_0" / "summary.json").exists()
    pub, store = tmp_path / "published", tmp_path / "store"
    res = run(["results.publish", str(killed), str(pub), "--resumable", "--store", str(store)], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    res = run(["results.restore", str(pub), str(out), "--store", str(store)], script="-m")
    assert res.returncode == 0 and "1 to resume" in res.stdout and "warning" not in res.stderr, res.stderr
    assert [t.state for t in trials(out / "optuna.journal")] == [TrialState.RUNNING]
    res = run(args + [f"hydra.sweep.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    log = res.stdout + res.stderr
    assert "trial 0: its sweeper process is gone; run again, from its checkpoint" in log, log[-2000:]
    assert "resuming from its checkpoint at episode" in log, log[-2000:]
    (a, _), (b, second) = trials(ref / "optuna.journal"), trials(out / "optuna.journal")
    assert b.state == second.state == TrialState.COMPLETE and b.user_attrs["resumed"] == 1
    assert (b.number, b.params, b.values, b.intermediate_values) == (a.number, a.params, a.values, a.intermediate_values)
    rows = lambda d: [{k: v for k, v in r.items() if k != "wall_seconds"}  # noqa: E731
                      for r in csv.DictReader(open(d / "trial_0" / "metrics.csv"))]
    assert rows(out) == rows(ref)


def test_a_trial_run_again_after_its_run_ended_unreported_is_told_the_end_its_run_dir_holds(tmp_path):
    """The sweeper died after a trial's run wrote `pruned` and before it told the study (and the
    machine was booted again since, so its pid now names another process): the trial, run again,
    is pruned (not completed with the pruned run's objective)."""
    import shutil
    import socket
    first = tmp_path / "first"
    prune = ["hydra.sweeper.n_trials=1", "hydra.sweeper.pruner.name=threshold", "+hydra.sweeper.pruner.options.lower=1.1"]
    res = run(SWEEP + prune + [f"hydra.sweep.dir={first}"])
    assert res.returncode == 0, res.stderr[-2000:]
    (done,) = trials(first / "optuna.journal")
    assert done.state == TrialState.PRUNED
    again = tmp_path / "again"  # the same trial, left RUNNING by a sweeper that is gone, its run dir ended
    again.mkdir()
    shutil.copytree(first / "trial_0", again / "trial_0")
    study = optuna.create_study(study_name="stepwise", storage=open_storage(str(again / "optuna.journal")),
                                direction="maximize")
    study.enqueue_trial(done.params)
    orphan = study.ask(done.distributions)
    # its sweeper ran before this machine booted: its pid is a live process's now (this one's)
    orphan.set_user_attr("sweeper", f"{socket.gethostname()}:{os.getpid()}:an-earlier-boot")
    res = run(SWEEP + prune + [f"hydra.sweep.dir={again}"])
    assert res.returncode == 0, res.stderr[-2000:]
    (told,) = trials(again / "optuna.journal")
    assert told.state == TrialState.PRUNED and told.params == done.params and told.user_attrs["resumed"] == 1


def test_orphans_go_one_per_asking_sweeper_so_two_sweepers_started_together_share_them(tmp_path):
    """Three trials a dead sweeper on this host left RUNNING: a sweeper about to run one trial
    adopts one, and the next sweeper to ask gets the next (not all to the first, idling the second)."""
    import socket
    import subprocess
    from sweeps.shared_study import _boot, adopt_orphans
    storage = open_storage(str(tmp_path / "optuna.journal"))
    study = optuna.create_study(study_name="stepwise", storage=storage, direction="maximize")
    dead = subprocess.Popen(["true"])
    dead.wait()
    for _ in range(3):
        study.ask({"x": FloatDistribution(0.0, 1.0)}).set_user_attr("sweeper", f"{socket.gethostname()}:{dead.pid}:{_boot()}")
    first = adopt_orphans(storage, study._study_id, 1)
    second = adopt_orphans(storage, study._study_id, 1)
    assert len(first) == len(second) == 1 and first != second
    assert adopt_orphans(storage, study._study_id, 0) == []
    assert len(adopt_orphans(storage, study._study_id)) == 1  # no limit: every orphan left
    assert adopt_orphans(storage, study._study_id) == []  # adopted ones are their new sweeper's (alive)


def test_every_sampler_and_pruner_named_in_the_config_builds_and_runs():
    from sweeps.study import PRUNERS, SAMPLERS, make_pruner, make_sampler
    grid = {"x": [0, 1, 2, 3]}
    for name in SAMPLERS:
        study = optuna.create_study(sampler=make_sampler(name, {}, seed=0, grid=grid))
        study.optimize(lambda t: (t.suggest_int("x", 0, 3) - 2) ** 2, n_trials=6 if name != "grid" else 4)
        assert len(study.trials) >= 4, name
    needs = {"percentile": {"percentile": 25.0}, "threshold": {"lower": 0.1}}
    for name in PRUNERS:
        assert isinstance(make_pruner({"name": name, "options": needs.get(name, {})}), optuna.pruners.BasePruner)
    with pytest.raises(ConfigError, match="options for percentile: .*'percentile'"):
        make_pruner({"name": "percentile", "options": {}})
    halving = make_pruner({"name": "successive_halving", "options": {"min_resource": 4, "reduction_factor": 2}})
    assert isinstance(halving, optuna.pruners.SuccessiveHalvingPruner)


@pytest.mark.parametrize("preset", ["shaping", "shaping_percentile", "stage_lengths", "stage_lengths_hyperband", "thresholds", "reinforce", "ppo",
                                    "ppo_hyperband"])
def test_each_search_preset_selects_the_sweeper_and_searches_keys_the_config_has(preset):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import importlib
    importlib.import_module("run")  # registers the config schema (stepwise_schema)
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"search={preset}"], return_hydra_config=True)
    assert cfg.hydra.sweeper._target_.endswith("OptunaSweeper")
    searched = space.parse([f"{k}={v}" for k, v in cfg.hydra.sweeper.params.items()])
    assert searched.distributions
    for key in searched.distributions:
        assert OmegaConf.select(cfg, key) is not None, key


def test_a_failed_worker_is_named_with_its_log(tmp_path):
    from hydra_plugins.stepwise_optuna_sweeper import workers
    procs = [subprocess.Popen([sys.executable, "-c", f"raise SystemExit({rc})"]) for rc in (0, 3)]
    with pytest.raises(ConfigError, match=r"sweeper worker 2 exited with code 3 \(see .*worker_2.log\)") as e:
        workers.wait(procs, tmp_path)
    assert "worker 1" not in str(e.value)


def test_a_trial_another_sweeper_failed_while_it_ran_is_not_told_again(tmp_path, caplog):
    from hydra.core.utils import JobReturn, JobStatus
    from hydra_plugins.stepwise_optuna_sweeper.optuna_sweeper import OptunaSweeper
    sweeper = OptunaSweeper(study_name="s", storage=None, heartbeat=60, direction="maximize", metrics=["objective"],
                            n_trials=1, n_jobs=1, workers=1, sampler={"name": "random"}, pruner={"name": "none"},
                            params={})
    study = optuna.create_study(study_name="s", storage=open_storage(str(tmp_path / "s.journal")))
    trial = study.ask()
    study.tell(trial.number, state=TrialState.FAIL)  # as fail_stale_trials in another sweeper does
    sweeper._tell(study, trial, JobReturn(status=JobStatus.COMPLETED, _return_value=0.5))
    (t,) = study.get_trials()
    assert t.state == TrialState.FAIL and "marked FAIL by another sweeper" in caplog.text


def test_stage_lengths_trials_each_play_the_whole_budget_whatever_their_caps_and_thresholds(tmp_path):
    # search=stage_lengths at 0.002 of its 15000 episodes: 30 a trial, whatever the caps drawn
    res = run(["-m", "search=stage_lengths", "hydra.sweeper.n_trials=3", "curriculum.episodes_scale=0.002",
               "env.time_limit=0.5", "sim.num_envs=4", "eval.every=10", "eval.episodes=2", "progress=false",
               f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    splits = [[s["episodes"] for s in json.loads(p.read_text())] for p in sorted(tmp_path.glob("trial_*/stages.json"))]
    assert len(splits) == 3 and all(sum(s) == 30 and len(s) == 3 for s in splits), splits
    assert len({tuple(s) for s in splits}) > 1, splits  # the caps differ between trials
    from results.optuna_report import load_study, stage_split  # the report reads the splits the trials played
    journal = str(tmp_path / "optuna.journal")
    rows = [line for line in stage_split(load_study(journal), journal).splitlines() if line.startswith("| ")]
    assert rows[0].startswith("| trial | value | no_defenders | one_defender | two_defenders |")
    assert sorted([int(c) for c in r.split(" | ")[2:5]] for r in rows[1:4]) == sorted(splits)


def test_a_stage_length_trial_over_the_budget_or_with_a_threshold_outside_0_1_fails_with_its_reason_unrun(tmp_path):
    res = run(["-m", "search=stage_lengths", "hydra.sweeper.sampler.name=grid", "hydra.sweeper.n_trials=4",
               "curriculum.stages.no_defenders.max_episodes=6000", "curriculum.stages.no_defenders.threshold=0.5",
               "curriculum.stages.one_defender.max_episodes=choice(500,9000)",
               "curriculum.stages.one_defender.threshold=choice(0.5,1.5)", "curriculum.episodes_scale=0.002",
               "env.time_limit=0.25", "sim.num_envs=4", "eval.every=0", "progress=false",
               f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]  # the sweep goes on past failed trials
    done = {(t.params["curriculum.stages.one_defender.max_episodes"], t.params["curriculum.stages.one_defender.threshold"]):
            t for t in trials(tmp_path / "optuna.journal", "stage_lengths")}
    assert done[500, 0.5].state == TrialState.COMPLETE
    assert "total_episodes=30: the stages before it may take 30 episodes" in done[9000, 0.5].user_attrs["fail_reason"]
    assert "one_defender.threshold=1.5: must be in [0, 1]" in done[500, 1.5].user_attrs["fail_reason"]
    assert done[9000, 1.5].state == TrialState.FAIL
    for t in done.values():  # a rejected trial trains nothing
        assert (tmp_path / f"trial_{t.number}" / "metrics.csv").exists() == (t.state == TrialState.COMPLETE), t.number


def test_the_hyperband_preset_prunes_trials_whose_evaluations_trail_at_its_rungs(tmp_path):
    """search=stage_lengths_hyperband's pruner, as the sweeper builds it from the preset, on a real
    Optuna study told evaluations every 500 episodes, as trials report them (sweeps/trial_link.py)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import importlib
    from sweeps.study import make_pruner
    importlib.import_module("run")
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["search=stage_lengths_hyperband"], return_hydra_config=True)
        plain = compose(config_name="config", overrides=["search=stage_lengths"], return_hydra_config=True)
    spec = OmegaConf.to_container(cfg.hydra.sweeper.pruner)
    assert spec["name"] == "hyperband" and plain.hydra.sweeper.pruner.name == "percentile"
    assert cfg.hydra.sweeper.params == plain.hydra.sweeper.params  # the same search space
    study = optuna.create_study(direction="maximize", pruner=make_pruner(spec), study_name=cfg.hydra.sweeper.study_name,
                                storage=open_storage(str(tmp_path / "hb.journal")))

    def trial(success):
        t = study.ask()
        for episode in range(500, 15001, 500):
            t.report(success(episode), episode)
            if t.should_prune():
                study.tell(t, state=TrialState.PRUNED)
                return episode
        study.tell(t, success(15000))

    assert [trial(lambda e, k=k: 0.3 + 0.01 * k + e / 1e5) for k in range(12)] == [None] * 12  # none trails yet
    trailing = [trial(lambda e: 0.0) for _ in range(6)]
    assert all(step in (1000, 3000, 9000) for step in trailing), trailing  # each at a rung of its bracket
    assert [trial(lambda e: 0.9) for _ in range(3)] == [None] * 3
    # and the preset runs as a sweep (its trials too short to reach a rung)
    res = run(["-m", "search=stage_lengths_hyperband", "hydra.sweeper.n_trials=2", "curriculum.episodes_scale=0.002",
               "env.time_limit=0.5", "sim.num_envs=4", "eval.every=10", "eval.episodes=2", "progress=false",
               f"hydra.sweep.dir={tmp_path / 'sweep'}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert len(trials(tmp_path / "sweep" / "optuna.journal", "stage_lengths_hyperband")) == 2


def test_the_optuna_report_shows_how_a_curriculum_searchs_trials_split_their_episodes(tmp_path):
    """Each completed trial's episodes per stage from its stages.json beside the storage, by value,
    with rho against the value; a trial without a readable stages.json is counted out, a pruned one left out."""
    from results.optuna_report import load_study, stage_split
    storage = tmp_path / "optuna.journal"
    study = optuna.create_study(study_name="split", direction="maximize", storage=open_storage(str(storage)))
    dist = {"cap": IntDistribution(500, 7000, step=500)}
    splits = {0: (500, 500, 14000), 1: (2000, 1000, 12000), 2: (5000, 4000, 6000), 3: (7000, 7000, 1000)}
    for n, (a, b, c) in splits.items():  # the longer the final stage, the higher the value
        study.add_trial(optuna.trial.create_trial(params={"cap": a}, distributions=dist, value=c / 15000))
        (tmp_path / f"trial_{n}").mkdir()
        promoted = ["threshold", "max_episodes", "total_episodes"]
        (tmp_path / f"trial_{n}" / "stages.json").write_text(json.dumps(
            [{"name": name, "episodes": e, "promoted_by": how}
             for name, e, how in zip(("none", "one", "two"), (a, b, c), promoted)]))
    study.add_trial(optuna.trial.create_trial(params={"cap": 1000}, distributions=dist, value=0.5))  # no run dir
    study.add_trial(optuna.trial.create_trial(params={"cap": 1000}, distributions=dist, value=0.6))
    (tmp_path / "trial_5").mkdir()
    (tmp_path / "trial_5" / "stages.json").write_text('[{"name": "none", "epis')  # cut short
    study.add_trial(optuna.trial.create_trial(params={"cap": 1000}, distributions=dist, state=TrialState.PRUNED,
                                              intermediate_values={500: 0.0}))
    text = stage_split(load_study(str(storage)), str(storage))
    rows = [line.split(" | ") for line in text.splitlines() if line.startswith("| ")]
    assert rows[0] == ["| trial", "value", "none", "one", "two", "promoted by |"]
    assert [r[0] for r in rows[1:5]] == ["| 0", "| 1", "| 2", "| 3"]  # by value
    assert rows[2] == ["| 1", f"{12000 / 15000:.4f}", "2000", "1000", "12000", "threshold, max_episodes |"]
    assert rows[5] == ["| Spearman rho, episodes against value", "-", "-1.00", "-1.00", "1.00", "- |"]
    assert "2 completed trials have no readable stages.json" in text
    single = optuna.create_study(study_name="single", storage=open_storage(str(tmp_path / "one.journal")))
    single.add_trial(optuna.trial.create_trial(params={"cap": 500}, distributions=dist, value=1.0))
    (tmp_path / "trial_0" / "stages.json").write_text(json.dumps([{"name": "train", "episodes": 5000,
                                                                   "promoted_by": "episodes"}]))
    assert stage_split(load_study(str(tmp_path / "one.journal")), str(tmp_path / "one.journal")) == ""


def test_pruning_rules_play_back_a_finished_search_and_name_the_best_trials_a_rule_would_cut(tmp_path):
    """Five full trials; the best starts slowest, so a median rule that may cut at 1000 episodes cuts
    it and one that waits until 3000 keeps it; one keeping the best 75% cuts at 3000 only the worst."""
    from results.pruning_rules import cut_at, full_trials
    from results.optuna_report import load_study
    journal = tmp_path / "optuna.journal"
    study = optuna.create_study(study_name="rules", direction="maximize", storage=open_storage(str(journal)))
    curves = {0: [0.0, 0.0, 0.6, 0.9],     # slow, then the best
              1: [0.3, 0.4, 0.5, 0.6], 2: [0.2, 0.3, 0.4, 0.5], 3: [0.3, 0.5, 0.5, 0.55],
              4: [0.0, 0.05, 0.05, 0.1]}   # the worst throughout
    for n, curve in curves.items():
        study.add_trial(optuna.trial.create_trial(
            params={"x": float(n)}, distributions={"x": FloatDistribution(0, 10)}, value=curve[-1],
            intermediate_values=dict(zip((1000, 2000, 3000, 4000), curve))))
    study.add_trial(optuna.trial.create_trial(params={"x": 9.0}, distributions={"x": FloatDistribution(0, 10)},
                                              state=TrialState.PRUNED, intermediate_values={1000: 0.0}))
    trials = full_trials(load_study(str(journal)))
    assert sorted(t.number for t in trials) == [0, 1, 2, 3, 4]  # the pruned one is not played back
    by = {t.number: t for t in trials}
    others = [t for t in trials if t.number != 0]
    assert cut_at(by[0], others, 1000, 50, True) == 1000
    assert cut_at(by[0], others, 2000, 50, True) == 2000
    assert cut_at(by[0], others, 3000, 50, True) is None  # by 3000 it is above the others' median
    assert cut_at(by[4], others[:3], 1000, 75, True) == 1000 and cut_at(by[1], others[1:], 1000, 75, True) is None
    for percentile, warmup in ((50, 1000), (75, 1000), (50, 3000)):  # as Optuna's own pruner judges trial 0
        real = optuna.create_study(direction="maximize", pruner=optuna.pruners.PercentilePruner(
            percentile, n_startup_trials=0, n_warmup_steps=warmup))
        for t in others:
            real.add_trial(t)
        live, cut = real.ask(), None
        for step, value in sorted(by[0].intermediate_values.items())[:-1]:
            live.report(value, step)
            if live.should_prune():
                cut = step
                break
        assert cut == cut_at(by[0], others, warmup, percentile, True), (percentile, warmup)
    res = run(["results.pruning_rules", str(journal), "--warmup", "1000", "3000", "--percentile", "50", "75",
               "--top", "2"], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = {tuple(r.split(" | ")[:2]): r.split(" | ")[2:] for r in res.stdout.splitlines() if r.startswith("| ")}
    assert "the best 2: 0 (0.9000), 1 (0.6000)" in res.stdout
    assert rows["| 50", "1000"][1] == "0 (1000)" and rows["| 75", "1000"][:2] == ["2 of 5", "0 (1000)"]
    assert rows["| 50", "3000"][1] == "none" and rows["| 75", "3000"][:2] == ["1 of 5", "none"]  # the worst alone
    for args, says in (([str(tmp_path / "none.journal")], "no such file"),
                       ([str(journal), "--percentile", "100"], "--percentile 100: must be in (0, 100)")):
        res = run(["results.pruning_rules", *args], script="-m")
        assert res.returncode == 2 and says in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_the_importance_figure_draws_the_same_bytes_whatever_the_hash_seed(tmp_path):
    """Parameters whose importances tie (pairs of columns that hold the same values) keep one order:
    Optuna gathers the names in a set, whose order follows PYTHONHASHSEED, a process's own."""
    import random
    rng = random.Random(0)
    names = [f"p{i}" for i in range(8)]
    study = optuna.create_study(study_name="ties", direction="maximize",
                                storage=open_storage(str(tmp_path / "optuna.journal")))
    for _ in range(20):
        draws = [rng.random() for _ in range(4)]
        params = {name: draws[i // 2] for i, name in enumerate(names)}  # p0 = p1, p2 = p3, ...
        study.add_trial(optuna.trial.create_trial(
            params=params, distributions={n: FloatDistribution(0, 1) for n in names},
            value=draws[0] + 0.5 * draws[1] + 0.1 * rng.random()))
    drawn = []
    for seed in ("1", "2"):  # a fresh interpreter each: the fork server's children share its seed
        out = tmp_path / f"report{seed}"
        res = subprocess.run([sys.executable, "-m", "results.optuna_report", str(tmp_path / "optuna.journal"),
                              "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300,
                             env={**os.environ, "MUJOCO_GL": "disable", "PYTHONHASHSEED": seed})
        assert res.returncode == 0, res.stderr[-2000:]
        drawn.append(hashlib.sha256((out / "importances.png").read_bytes()).hexdigest())
    assert len(set(drawn)) == 1, drawn


def test_the_optuna_report_draws_optunas_figures_and_lists_the_best_trials_from_a_published_journal(tmp_path,
                                                                                                     monkeypatch):
    """A sweep's study (a real journal storage), published with results.publish, read back."""
    import gzip
    import tempfile

    from results.optuna_report import load_study
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sweep = tmp_path / "sweep"
    study = optuna.create_study(study_name="demo", direction="maximize",
                                storage=open_storage(str(sweep / "optuna.journal")))
    study.optimize(lambda t: t.suggest_float("a", 0, 1) - abs(t.suggest_int("b", 1, 5) - 3) / 10, n_trials=10)
    (sweep / "optuna_best.json").write_text("[]\n")
    (sweep / "trial_0" / ".hydra").mkdir(parents=True)  # a run directory, for publish to find
    (sweep / "trial_0" / ".hydra" / "config.yaml").write_text("seed: 0\n")
    res = run(["results.publish", str(sweep), str(tmp_path / "pub")], script="-m")
    assert res.returncode == 0, res.stderr
    journal = tmp_path / "pub" / "optuna.journal.gz"
    assert gzip.decompress(journal.read_bytes()) == (sweep / "optuna.journal").read_bytes()
    assert (tmp_path / "pub" / "optuna_best.json").exists()
    scratch = tmp_path / "tmp"  # the published journal is read where it lies: no unpacked copy left behind
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    assert [t.params for t in load_study(str(journal)).trials] == [t.params for t in study.trials]
    assert not list(scratch.iterdir())
    out = tmp_path / "report"
    res = run(["results.optuna_report", str(journal), "--top", "3", "--out", str(out)], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    best = sorted(study.trials, key=lambda t: -t.value)[:3]
    table = (out / "best.md").read_text()
    assert [int(line.split("|")[1]) for line in table.splitlines() if line.startswith("| ") and "trial" not in line] \
        == [t.number for t in best]
    assert "10 complete" in table and table in res.stdout
    with open(out / "trials.csv") as f:
        got = list(csv.DictReader(f))
    assert [float(r["value"]) for r in got] == [t.value for t in study.trials] and "params_a" in got[0]
    for name in ("history", "importances", "parallel", "slices"):
        assert (out / f"{name}.png").stat().st_size > 5000, name
    # what pruning saved: two trials evaluated to 400 episodes, two pruned at their 200-episode evaluation
    pruned = optuna.create_study(study_name="pruned", storage=open_storage(str(tmp_path / "pruned.journal")))

    def evaluated(trial):
        for step in (100, 200, 300, 400):
            trial.report(1.0, step)
            if step == 200 and trial.number % 2:
                raise optuna.TrialPruned()
        return 1.0
    pruned.optimize(evaluated, n_trials=4)
    res = run(["results.optuna_report", str(tmp_path / "pruned.journal"), "--out", str(tmp_path / "r2")], script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "2 complete, 2 pruned." in res.stdout
    assert "Trained 1200 episodes by the trials' last evaluations, 75% of 4 trials at the longest's 400: " \
        "pruning saved 25%." in res.stdout
    assert "Trained" not in table  # the first study reported no evaluations
    for bad, needle in (([str(tmp_path / "none.journal")], "no such file"),
                        ([str(sweep / "optuna.journal"), "--study", "other"], "no study 'other'; it holds demo"),
                        ([str(sweep / "optuna.journal"), "--top", "0"], "--top 0: must be >= 1")):
        res = run(["results.optuna_report", *bad, "--out", str(out)], script="-m")
        assert res.returncode == 2 and needle in res.stderr, res.stderr


def test_the_optuna_report_checks_pruning_on_the_completed_trials(tmp_path, capsys):
    """Trials made by hand: the completed trials' evaluations at 200 episodes rank their final values
    exactly (rho 1), at 100 in reverse (rho -1); every pruned trial has a larger x than every
    completed one (rank-sum p 2/56, exact), and the choice c is counted per group; the best value
    rises with the episodes trained as the trials ended."""
    from results import optuna_report
    journal = tmp_path / "hand.journal"
    study = optuna.create_study(study_name="hand", direction="maximize", storage=open_storage(str(journal)))
    dists = {"x": FloatDistribution(0, 100), "c": CategoricalDistribution(["a", "b"])}
    for x, c, final in ((1, "a", 0.1), (2, "a", 0.2), (3, "b", 0.3), (4, "b", 0.4), (5, "b", 0.5)):
        study.add_trial(optuna.trial.create_trial(params={"x": float(x), "c": c}, distributions=dists, value=final,
                                                  intermediate_values={100: 1 - final, 200: final / 2}))
    for x, c, at in ((10, "a", 100), (20, "b", 100), (30, "b", 200)):
        study.add_trial(optuna.trial.create_trial(params={"x": float(x), "c": c}, distributions=dists,
                                                  state=TrialState.PRUNED,
                                                  intermediate_values={s: 0.0 for s in (100, 200) if s <= at}))
    assert optuna_report.main([str(journal), "--out", str(tmp_path / "report")]) == 0
    text = (tmp_path / "report" / "best.md").read_text()
    assert text == capsys.readouterr().out
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in text.split("Pruning, checked")[1].splitlines()
            if line.startswith("| ") and not line.startswith("| pruned at") and not line.startswith("| parameter")]
    assert rows == [["100", "2", "5", "-1.00"], ["200", "1", "5", "1.00"],
                    ["c", "a: 1, b: 2", "a: 2, b: 3", ""],
                    ["x", "median 20 (n=3)", "median 3 (n=5)", f"{2 / 56:.3f}"]]
    # the best value by the episodes trained, in the order the trials ended: 200 each for the
    # completed ones, then 100, 100 and 200 for the pruned; a row each 400 (2 trials of 200)
    curve = optuna_report.compute_curve(study, every=2)
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in curve.splitlines()
            if line.startswith("| ") and line[2].isdigit()]
    assert rows == [["400", "2", "0.2000"], ["800", "4", "0.4000"], ["1200", "7", "0.5000"], ["1400", "8", "0.5000"]]
    assert "| episodes trained |" in text  # best.md has it, every 5 trials
    plain = optuna.create_study(study_name="plain", storage=open_storage(str(tmp_path / "plain.journal")))
    plain.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=2)
    assert optuna_report.pruning_check(plain) == ""  # nothing pruned: nothing to check
    assert optuna_report.compute_curve(plain) == ""  # and no evaluations: no compute to count


def test_the_optuna_report_measures_how_far_the_best_trial_fell_on_a_validation_studys_fresh_seeds(tmp_path, capsys):
    """A search's best trial (lr 0.001, value 0.9) and a validation study by hand: its preset
    (agent=ppo_tuned, the trial's lr) at objectives 0.5 and 0.7 on two fresh seeds, its base at 0.4
    and 0.6, one run unfinished: the preset is marked as the best trial's values and fell by 0.3."""
    from results import optuna_report
    study = optuna.create_study(study_name="s", direction="maximize", storage=open_storage(str(tmp_path / "j")))
    lr = FloatDistribution(1e-5, 1e-2, log=True)
    for value, x in ((0.9, 0.001), (0.5, 0.0003)):
        study.add_trial(optuna.trial.create_trial(params={"agent.lr": x}, distributions={"agent.lr": lr}, value=value))
    val = tmp_path / "validate"
    for preset, lr_value, seed, objective in (("ppo_tuned", 0.001, 100, 0.5), ("ppo_tuned", 0.001, 101, 0.7),
                                              ("ppo", 0.0003, 100, 0.4), ("ppo", 0.0003, 101, 0.6),
                                              ("ppo", 0.0003, 102, None)):
        run = val / f"agent={preset},seed={seed}"
        (run / ".hydra").mkdir(parents=True)
        (run / ".hydra" / "config.yaml").write_text(f"seed: {seed}\nagent:\n  name: ppo\n  lr: {lr_value}\n")
        (run / ".hydra" / "overrides.yaml").write_text(f"- agent={preset}\n- seed={seed}\n")
        if objective is not None:
            (run / "summary.json").write_text(json.dumps({"status": "finished", "objective": objective}))
    out = tmp_path / "report"
    assert optuna_report.main([str(tmp_path / "j"), "--out", str(out), "--validation", str(val)]) == 0
    text = (out / "best.md").read_text()
    assert text == capsys.readouterr().out
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in text.split("On fresh seeds")[1].splitlines()
            if line.startswith("| agent")]
    assert [r[:2] for r in rows] == [["agent=ppo", "2"], ["agent=ppo_tuned (the best trial's values)", "2"]]
    assert [r[2].split()[0] for r in rows] == ["0.500", "0.600"] and [r[3] for r in rows] == ["+0.400", "+0.300"]
    assert "1 of the 5 runs are not finished and are left out." in text
    assert "The best trial's values (`agent=ppo_tuned`) fell by 0.300 on fresh seeds." in text
    bad = optuna_report.main([str(tmp_path / "j"), "--out", str(out), "--validation", str(tmp_path / "none")])
    assert bad == 2 and "no such directory" in capsys.readouterr().err
