"""hydra-submitit-launcher (the SLURM cluster launcher) run as submitit_local on this machine:
a multirun and an Optuna sweep, each job writing its full run directory."""
import json

from tests.cli import TINY_SINGLE, run

FILES = (".hydra/config.yaml", "metrics.csv", "eval.csv", "updates.csv", "stages.json", "summary.json",
         "checkpoints/last.pt")


def test_a_submitit_local_multirun_writes_a_full_run_directory_per_job(tmp_path):
    res = run(["-m", "hydra/launcher=submitit_local", *TINY_SINGLE, "seed=0,1", f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    for job in ("0", "1"):
        for name in FILES:
            assert (tmp_path / job / name).exists(), (job, name)
        assert json.loads((tmp_path / job / "summary.json").read_text())["status"] == "finished"
    assert (tmp_path / ".submitit").is_dir()  # the jobs ran through submitit, not in-process
    seeds = {json.loads((tmp_path / j / "summary.json").read_text())["seed"] for j in ("0", "1")}
    assert seeds == {0, 1}


def test_an_optuna_sweep_on_submitit_local_tells_every_trial(tmp_path):
    res = run(["-m", "hydra/sweeper=optuna", "hydra/launcher=submitit_local", "hydra.sweeper.n_trials=3",
               "hydra.sweeper.n_jobs=2", "reward.terms.first_touch.weight=interval(0,2)",
               *TINY_SINGLE, f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    import optuna
    from sweeps.study import open_storage
    study = optuna.load_study(study_name="stepwise", storage=open_storage(str(tmp_path / "optuna.journal")))
    assert sorted(t.number for t in study.trials) == [0, 1, 2]
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    for t in study.trials:
        for name in FILES + ("trial.json",):
            assert (tmp_path / f"trial_{t.number}" / name).exists()
        assert t.user_attrs["run_dir"] == str(tmp_path / f"trial_{t.number}")
    assert (tmp_path / "optuna_best.json").exists()
