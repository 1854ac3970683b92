"""results.tuned: a real search's best trial as a config preset, played by run.py and by the study
that validates it on fresh seeds."""
import json

import optuna
import yaml

from sweeps.study import open_storage
from tests.cli import FEW_EPOCHS, TINY_SINGLE, run

SEARCH = ["-m", "hydra/sweeper=optuna", "hydra.sweeper.sampler.name=random", "hydra.sweeper.sampler.seed=3",
          "hydra.sweeper.n_trials=3", "agent=ppo", "agent.lr=interval(1e-4,1e-3)", "agent.init_std=choice(0.4,0.8)",
          *FEW_EPOCHS, *TINY_SINGLE]


def test_the_best_trial_becomes_an_agent_option_that_runs_and_validates_against_its_base(tmp_path):
    sweep, conf = tmp_path / "search", tmp_path / "conf"
    res = run([*SEARCH, f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    best = optuna.load_study(study_name="stepwise", storage=open_storage(str(sweep / "optuna.journal"))).best_trial
    tuned = ["results.tuned", str(sweep), "--group", "agent", "--base", "ppo", "--name", "ppo_tuned",
             "--conf", str(conf)]
    res = run(tuned, script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    written = (conf / "agent" / "ppo_tuned.yaml").read_text()
    preset = yaml.safe_load(written)
    assert preset == {"defaults": ["ppo", "_self_"], "lr": best.params["agent.lr"],
                      "init_std": best.params["agent.init_std"]}
    assert f"trial {best.number} of Optuna study 'stepwise'" in written

    # run.py plays it: the trial's values, the rest of agent=ppo's defaults (the FEW_EPOCHS override aside)
    searchpath = f"hydra.searchpath=[file://{conf}]"
    res = run(["agent=ppo_tuned", searchpath, *TINY_SINGLE, f"hydra.run.dir={tmp_path / 'one'}"])
    assert res.returncode == 0, res.stderr[-2000:]
    agent = yaml.safe_load((tmp_path / "one" / ".hydra" / "config.yaml").read_text())["agent"]
    assert (agent["name"], agent["lr"], agent["init_std"]) == ("ppo", best.params["agent.lr"],
                                                                best.params["agent.init_std"])
    assert (agent["epochs"], agent["clip_coef"]) == (8, 0.2)

    # the validation study: the preset against its base, on a seed the search never ran
    study = tmp_path / "validate"
    res = run(["-m", "+experiment=validate_ppo_env3", searchpath, "seed=100", "agent=ppo_tuned,ppo",
               *FEW_EPOCHS, *TINY_SINGLE, f"hydra.sweep.dir={study}"])
    assert res.returncode == 0, res.stderr[-2000:]
    jobs = {}
    for summary in study.glob("*/summary.json"):
        named = dict(kv.split("=") for kv in summary.parent.name.split(","))  # the job's overrides
        cfg = yaml.safe_load((summary.parent / ".hydra" / "config.yaml").read_text())
        jobs[named["agent"], named["seed"]] = json.loads(summary.read_text())["status"], cfg["agent"]["lr"]
    assert jobs == {("ppo_tuned", "100"): ("finished", best.params["agent.lr"]), ("ppo", "100"): ("finished", 3.0e-4)}

    # bad input: one line and exit 2, the preset kept
    for args, says in ((tuned, "exists; give another --name, or --force"),
                       ([*tuned[:3], "reward", "--base", "shaped", "--name", "x", *tuned[-2:]], "is not under --group reward"),
                       ([*tuned[:5], "nope", "--name", "x", *tuned[-2:]], "--base nope: no agent option"),
                       ([tuned[0], str(tmp_path / "missing"), *tuned[2:]], "no such file"),
                       ([*tuned, "--force", "--trial", "99"], "has no trial 99")):
        res = run(args, script="-m")
        assert res.returncode == 2 and says in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert (conf / "agent" / "ppo_tuned.yaml").read_text() == written
