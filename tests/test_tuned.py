"""results.tuned: a real search's best trial as a config preset, played by run.py and by the study
that validates it on fresh seeds."""
import csv
import importlib
import json

import optuna
import pytest
import yaml

from sweeps.study import open_storage
from tests.cli import FEW_EPOCHS, ROOT, TINY_SINGLE, run

SEARCH = ["-m", "hydra/sweeper=optuna", "hydra.sweeper.sampler.name=random", "hydra.sweeper.sampler.seed=3",
          "hydra.sweeper.n_trials=2", "agent=ppo", "agent.lr=interval(1e-4,1e-3)", "agent.init_std=choice(0.4,0.8)",
          *FEW_EPOCHS, *TINY_SINGLE]


def test_the_best_trial_becomes_an_agent_option_that_runs_and_validates_against_its_base(tmp_path):
    # a name of its own: a preset of that name in the project's conf/ would shadow the search path's
    sweep, conf = tmp_path / "search", tmp_path / "conf"
    assert not (ROOT / "conf" / "agent" / "ppo_found.yaml").exists()
    res = run([*SEARCH, f"hydra.sweep.dir={sweep}"])
    assert res.returncode == 0, res.stderr[-2000:]
    best = optuna.load_study(study_name="stepwise", storage=open_storage(str(sweep / "optuna.journal"))).best_trial
    tuned = ["results.tuned", str(sweep), "--group", "agent", "--base", "ppo", "--name", "ppo_found",
             "--conf", str(conf)]
    res = run(tuned, script="-m")
    assert res.returncode == 0, res.stderr[-2000:]
    written = (conf / "agent" / "ppo_found.yaml").read_text()
    preset = yaml.safe_load(written)
    assert preset == {"defaults": ["ppo", "_self_"], "lr": best.params["agent.lr"],
                      "init_std": best.params["agent.init_std"]}
    assert f"trial {best.number} of Optuna study 'stepwise'" in written

    # the validation study runs it against its base on a seed the search never ran: the trial's
    # values, the rest of agent=ppo's (FEW_EPOCHS aside)
    study, searchpath = tmp_path / "validate", f"hydra.searchpath=[file://{conf}]"
    res = run(["-m", "+experiment=validate_ppo_env3", searchpath, "seed=100", "agent=ppo_found,ppo",
               *FEW_EPOCHS, *TINY_SINGLE, f"hydra.sweep.dir={study}"])
    assert res.returncode == 0, res.stderr[-2000:]
    jobs = {}
    for summary in study.glob("*/summary.json"):
        named = dict(kv.split("=") for kv in summary.parent.name.split(","))  # the job's overrides
        agent = yaml.safe_load((summary.parent / ".hydra" / "config.yaml").read_text())["agent"]
        jobs[named["agent"], named["seed"]] = (json.loads(summary.read_text())["status"], agent["name"], agent["lr"],
                                               agent["init_std"], agent["clip_coef"])
    assert jobs == {("ppo_found", "100"): ("finished", "ppo", best.params["agent.lr"], best.params["agent.init_std"], 0.2),
                    ("ppo", "100"): ("finished", "ppo", 3.0e-4, 0.6, 0.2)}
    # compare.py reads the conditions by the presets chosen (both agents are named ppo inside)
    res = run([str(study), "--baseline", "agent=ppo", "--no-plots", "--out", str(tmp_path / "cmp")], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    with open(tmp_path / "cmp" / "results.csv") as f:
        assert sorted(r["condition"] for r in csv.DictReader(f)) == ["agent=ppo", "agent=ppo_found"]

    # bad input: one line and exit 2, the preset kept
    for args, says in ((tuned, "exists; give another --name, or --force"),
                       ([*tuned[:3], "reward", "--base", "shaped", "--name", "x", *tuned[-2:]], "is not under --group reward"),
                       ([*tuned[:5], "nope", "--name", "x", *tuned[-2:]], "--base nope: no agent option"),
                       ([tuned[0], str(tmp_path / "missing"), *tuned[2:]], "no such file"),
                       ([*tuned, "--force", "--trial", "99"], "has no trial 99")):
        res = run(args, script="-m")
        assert res.returncode == 2 and says in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert (conf / "agent" / "ppo_found.yaml").read_text() == written


# each validation study, the search it checks, the group its conditions sweep, its presets' bases
VALIDATIONS = [("validate_ppo_env3", "ppo", "agent", {"ppo_tuned": "ppo", "ppo_tuned_hyperband": "ppo"}),
               ("validate_shaping_env2", "shaping", "reward", {"progress_tuned": "progress"}),
               ("validate_stage_lengths_env3", "stage_lengths", "curriculum",
                {"three_stage_budget_tuned": "three_stage_budget"})]


@pytest.mark.parametrize("study,search,group,presets", VALIDATIONS, ids=[v[0] for v in VALIDATIONS])
def test_each_validation_study_plays_its_searchs_task_on_seeds_the_search_never_ran(study, search, group, presets,
                                                                                    tmp_path):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    importlib.import_module("run")  # registers the config schema (stepwise_schema)
    files = {}
    for name, base in presets.items():  # the committed preset, else a stand-in for what results.tuned will write
        files[name] = ROOT / "conf" / group / f"{name}.yaml"
        if not files[name].exists():
            files[name] = tmp_path / group / f"{name}.yaml"
            files[name].parent.mkdir(exist_ok=True)
            files[name].write_text(f"defaults: [{base}, _self_]\n")
    plain = lambda node: OmegaConf.to_container(node, resolve=True)  # noqa: E731
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        trial = compose(config_name="config", overrides=[f"search={search}"])
        head = [f"+experiment={study}", f"hydra.searchpath=[file://{tmp_path}]"]
        swept = compose(config_name="config", overrides=head, return_hydra_config=True).hydra
        conditions = swept.sweeper.params[group].split(",")
        assert swept.sweeper.params.seed == "range(100, 105)" and trial.seed == 0  # the search ran seed 0 only
        assert set(presets) | set(presets.values()) <= set(conditions) and swept.sweep.dir == f"runs/studies/{study}"
        for cond in conditions:
            cfg = compose(config_name="config", overrides=[*head, f"{group}={cond}"])
            for key in ("env", "agent", "reward", "curriculum", "eval", "sim", "opponent"):
                if key != group:
                    mine, theirs = plain(cfg[key]), plain(trial[key])
                    if study == "validate_shaping_env2" and key == "curriculum":  # the paper's length
                        assert (mine["stages"]["train"].pop("episodes"), theirs["stages"]["train"].pop("episodes")) \
                            == (10000, 5000)
                    assert mine == theirs, (cond, key)
            if cond in presets:  # the preset lies on its base: the base's values but those it sets
                base = compose(config_name="config", overrides=[*head, f"{group}={presets[cond]}"])
                own = yaml.safe_load(files[cond].read_text())
                assert own.pop("defaults") == [presets[cond], "_self_"]
                assert plain(cfg[group]) == plain(OmegaConf.merge(base[group], own))  # nested keys merge key by key
