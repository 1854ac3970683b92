"""Multirun job directories (basic and joblib launchers), and compare.py's table, statistics and errors."""
import csv
import shutil

import numpy as np
import pytest

from results.load import write_csv
from results.stats import (bootstrap_ci, difference_ci, episodes_to_level, iqm, normalised_auc,
                           paired_difference_ci, permutation_p, sign_flip_p, success_at_final_stage)
from tests.cli import ROOT, TINY_SINGLE, run

RUN_FILES = (".hydra/config.yaml", "metrics.csv", "eval.csv", "stages.json", "summary.json", "checkpoints/last.pt")


def test_iqm_matches_trimmed_means_worked_by_hand():
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)  # 3, 4, 5, 6
    assert iqm([0, 0, 1, 1, 1, 1, 100, 100]) == pytest.approx(1.0)
    assert iqm([1, 2, 3, 4, 100]) == pytest.approx(3.0)  # floor(5/4) = 1 cut from each end
    assert iqm([7.0]) == 7.0


def test_bootstrap_ci_of_a_mean_agrees_with_the_normal_approximation():
    x = np.array([0.0] * 200 + [1.0] * 200)
    lo, hi = bootstrap_ci(x, n_boot=20_000)
    half = 1.96 * 0.5 / np.sqrt(400)  # 0.049
    assert lo == pytest.approx(0.5 - half, abs=0.006) and hi == pytest.approx(0.5 + half, abs=0.006)
    assert bootstrap_ci([0.3, 0.3, 0.3]) == (pytest.approx(0.3), pytest.approx(0.3))
    assert bootstrap_ci([0.0, 1.0], n_boot=5000) == (0.0, 1.0)


def test_difference_interval_and_exact_p_value_worked_by_hand():
    # a = [1, 2, 3] vs b = [0, 0, 0]: the difference is 2. Of the C(6,3) = 20 ways to pick
    # a's three seeds from the pool, only {1,2,3} and {0,0,0} give |difference| >= 2: p = 2/20.
    diff, lo, hi = difference_ci([1, 2, 3], [0, 0, 0], n_boot=20_000)
    assert diff == 2.0 and permutation_p([1, 2, 3], [0, 0, 0]) == pytest.approx(0.1)
    # b is constant, so the interval is a's bootstrap mean: the sum of three draws from {1,2,3}
    # is 3 (or 9) with probability 1/27 = 3.7% > 2.5%, so the 95% interval is [1, 3] exactly
    assert (lo, hi) == (1.0, 3.0)
    # a symmetric case: every relabelling is as extreme as the observed zero difference
    assert permutation_p([0.2, 0.4], [0.4, 0.2]) == 1.0
    # [0.5, 0.7] vs [0.1, 0.3]: picks {0.5,0.7} and {0.1,0.3} reach |0.4|, 2 of C(4,2) = 6
    assert permutation_p([0.5, 0.7], [0.1, 0.3]) == pytest.approx(2 / 6)


def test_permutation_p_with_sampled_relabellings_when_there_are_too_many():
    # C(20, 10) = 184756 relabellings > 10000: sampled; only the two extreme ones reach |1|, so
    # p = (k + 1) / 10001 with k the few draws (0.1 expected) that are extreme (seed 0 draws 2)
    k = permutation_p(np.ones(10), np.zeros(10), n_perm=10_000) * 10_001 - 1
    assert k == pytest.approx(round(k)) and 0 <= round(k) <= 3
    rng = np.random.default_rng(0)
    same = permutation_p(rng.normal(size=10), rng.normal(size=10), n_perm=2000)
    assert 0.05 < same <= 1.0


def test_paired_difference_and_sign_flip_p_worked_by_hand():
    # a = [1, 2, 3], b = [0, 1, 2]: every pair differs by 1, so the paired interval is [1, 1] and
    # only the two all-same-sign flips of the 2^3 = 8 reach |mean| 1: p = 2/8; unpaired, the
    # seeds' spread hides it (10 of the 20 relabellings reach |1|)
    assert paired_difference_ci([1, 2, 3], [0, 1, 2]) == (1.0, 1.0, 1.0)
    assert sign_flip_p([1, 2, 3], [0, 1, 2]) == pytest.approx(2 / 8)
    assert permutation_p([1, 2, 3], [0, 1, 2]) == pytest.approx(0.5)
    # differences [1, 2, 3]: sums under the 8 flips are +-6, +-4, +-2, 0, 0; only +-6 reach |6|
    assert sign_flip_p([1, 2, 3], [0, 0, 0]) == pytest.approx(2 / 8)
    # differences [0.4, -0.2]: the 4 flips give |mean| 0.1, 0.3, 0.3, 0.1, all at least 0.1
    assert sign_flip_p([0.5, 0.1], [0.1, 0.3]) == 1.0
    # two pairs: the bootstrap means are d0, d1 or their mean, each extreme with probability
    # 1/4 > 2.5%, so the 95% interval is [min d, max d]
    assert paired_difference_ci([0.5, 0.1], [0.1, 0.3]) == (pytest.approx(0.1), pytest.approx(-0.2),
                                                             pytest.approx(0.4))
    # 2^20 flips > 10000: sampled, and almost surely none but the observed reaches |1|
    assert sign_flip_p(np.ones(20), np.zeros(20), n_perm=10_000) == pytest.approx(1 / 10_001)


def test_paired_differences_line_seeds_up_whatever_order_the_runs_came_in():
    from results.table import add_differences
    base = {"condition": "c=a", "status": "finished", "_final": np.array([0.1, 0.5, 0.9]), "_seeds": ["0", "1", "2"]}
    other = {"condition": "c=b", "status": "finished", "_final": np.array([1.0, 0.6, 0.2]), "_seeds": ["2", "1", "0"]}
    add_differences([base, other], "c=a", n_boot=1000, n_perm=1000, paired=True)
    # seed by seed: 0.2 - 0.1, 0.6 - 0.5, 1.0 - 0.9, each 0.1, so the interval is that one value
    assert [other[f"diff_final{k}"] for k in ("", "_ci_low", "_ci_high")] == [pytest.approx(0.1)] * 3
    assert other["diff_final_p"] == pytest.approx(2 / 8)


def test_curve_summaries():
    assert episodes_to_level([100, 200, 300], [0.1, 0.6, 0.4], 0.5) == 200
    assert episodes_to_level([100, 200], [0.1, 0.2], 0.5) == float("inf")
    assert normalised_auc([0, 100, 200], [0.0, 0.5, 1.0]) == pytest.approx(0.5)
    assert normalised_auc([100, 200], [0.2, 0.4]) == pytest.approx(0.3)
    # evaluations before the final stage (final-stage episode 0) never count
    fse, rates = [0, 0, 500, 1000, 1500], [0.9, 0.8, 0.1, 0.2, 0.3]
    assert success_at_final_stage(fse, rates, 1000) == 0.2
    assert success_at_final_stage(fse, rates, 1200) == 0.2  # the last evaluation within 1200
    assert success_at_final_stage(fse, rates, 400) != success_at_final_stage(fse, rates, 400)  # nan: none yet
    assert np.isnan(success_at_final_stage(fse, rates, 2000))  # the final stage stopped at 1500


@pytest.fixture(scope="module")
def multirun(tmp_path_factory):
    out = tmp_path_factory.mktemp("multirun")
    res = run(["-m", "reward=sparse,shaped", "seed=0,1", *TINY_SINGLE, f"hydra.sweep.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    return out


def test_a_basic_multirun_writes_one_full_run_directory_per_job(multirun):
    assert sorted(p.name for p in multirun.iterdir() if p.is_dir()) == ["0", "1", "2", "3"]
    for job in "0123":
        for name in RUN_FILES:
            assert (multirun / job / name).exists(), (job, name)
    overrides = [(multirun / j / ".hydra" / "overrides.yaml").read_text() for j in "0123"]
    assert "reward=sparse" in overrides[0] and "seed=1" in overrides[1] and "reward=shaped" in overrides[3]


def test_the_joblib_launcher_runs_jobs_in_parallel_processes(tmp_path):
    res = run(["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "sim.nthread=1", "seed=0,1",
               *TINY_SINGLE, f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert "Joblib.Parallel(n_jobs=2" in res.stderr + res.stdout
    for job in "01":
        assert '"status": "finished"' in (tmp_path / job / "summary.json").read_text()


def test_a_failing_job_in_a_multirun_is_named_and_the_others_still_run(tmp_path):
    res = run(["-m", "reward.terms.first_touch.weight=abc,1", *TINY_SINGLE, f"hydra.sweep.dir={tmp_path}"])
    assert res.returncode != 0
    assert "stepwise: error: job 0: reward.terms.first_touch.weight='abc': must be a finite number" in res.stderr
    assert not (tmp_path / "0" / "metrics.csv").exists()
    assert '"status": "finished"' in (tmp_path / "1" / "summary.json").read_text()


def read_table(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_compare_groups_runs_by_the_keys_that_differ(multirun, tmp_path):
    res = run([str(multirun), "--out", str(tmp_path / "cmp"), "--bootstrap", "500"], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "conditions differ in: reward.name" in res.stdout
    rows = read_table(tmp_path / "cmp" / "results.csv")
    assert [(r["condition"], r["status"], r["seeds"]) for r in rows] == [
        ("reward=shaped", "finished", "2"), ("reward=sparse", "finished", "2")]
    for r in rows:
        assert 0.0 <= float(r["final_success_ci_low"]) <= float(r["final_success_mean"]) <= float(
            r["final_success_ci_high"]) <= 1.0
        assert float(r["episodes_mean"]) == 8
    assert "| reward=shaped | finished | 2 |" in (tmp_path / "cmp" / "results.md").read_text()
    for png in ("success_vs_episodes.png", "success_vs_final_stage_episodes.png", "rewards.png"):
        assert (tmp_path / "cmp" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png


def test_a_run_made_before_an_option_existed_reads_it_at_its_default(multirun, tmp_path):
    runs = tmp_path / "runs"
    shutil.copytree(multirun, runs, ignore=shutil.ignore_patterns("comparison"))
    config = runs / "0" / ".hydra" / "config.yaml"
    text = config.read_text()
    assert "  episodes_scale: 1.0\n" in text
    config.write_text(text.replace("  episodes_scale: 1.0\n", ""))  # as an older stepwise wrote it
    res = run([str(runs), "--no-plots", "--bootstrap", "200"], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "conditions differ in: reward.name\n" in res.stdout  # not curriculum.episodes_scale
    config.write_text(text.replace("  episodes_scale: 1.0\n", "  episodes_scale: 0.5\n"))
    res = run([str(runs), "--no-plots", "--bootstrap", "200"], script="compare.py")
    assert "conditions differ in: curriculum.episodes_scale, reward.name" in res.stdout, res.stdout[:500]


def test_unfinished_and_failed_runs_get_their_own_rows(multirun, tmp_path):
    runs = tmp_path / "runs"
    shutil.copytree(multirun, runs, ignore=shutil.ignore_patterns("comparison"))
    (runs / "0" / "summary.json").unlink()  # as if killed, or still running: half-written last lines
    for name in ("eval.csv", "metrics.csv"):
        with open(runs / "0" / name, "a") as f:
            f.write("9,1")
    summary = runs / "3" / "summary.json"
    summary.write_text(summary.read_text().replace('"finished"', '"failed"'))
    res = run([str(runs)], script="compare.py")  # plots too: they read the half-written metrics.csv
    assert res.returncode == 0, res.stderr[-2000:]
    assert (runs / "comparison" / "rewards.png").exists()
    rows = read_table(runs / "comparison" / "results.csv")
    assert [(r["condition"], r["status"], r["seeds"]) for r in rows] == [
        ("reward=shaped", "finished", "1"), ("reward=shaped", "failed", "1"),
        ("reward=sparse", "finished", "1"), ("reward=sparse", "unfinished", "1")]
    assert f"unfinished: {runs / '0'}" in res.stdout


def test_results_tex_holds_the_finished_rows_and_differences_of_results_csv(multirun, tmp_path):
    runs = tmp_path / "runs"
    shutil.copytree(multirun, runs, ignore=shutil.ignore_patterns("comparison"))
    summary = runs / "3" / "summary.json"  # a failed shaped seed: in the CSV, never in the paper's table
    summary.write_text(summary.read_text().replace('"finished"', '"failed"'))
    res = run([str(runs), "--no-plots", "--bootstrap", "500", "--baseline", "reward=sparse"], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "results.tex" in res.stdout
    csv_rows = {(r["condition"], r["status"]): r for r in read_table(runs / "comparison" / "results.csv")}
    tex = (runs / "comparison" / "results.tex").read_text()
    assert "% left out: reward=shaped (failed, 1 seeds)" in tex
    body = tex.split("\\midrule\n")[1].split("\\bottomrule")[0].strip().splitlines()
    head = tex.split("\\toprule\n")[1].splitlines()[0]
    assert len(body) == 2 and all(line.endswith(" \\\\") for line in body)
    assert all(line.count(" & ") == head.count(" & ") == 9 for line in body)  # 10 columns each
    cells = {line.split(" & ")[0]: line[:-3].split(" & ") for line in body}
    shaped, sparse = csv_rows[("reward=shaped", "finished")], csv_rows[("reward=sparse", "finished")]
    assert cells["reward=shaped"][2] == "${:.3f}$ [${:.3f}$, ${:.3f}$]".format(
        *(float(shaped[k]) for k in ("final_success_mean", "final_success_ci_low", "final_success_ci_high")))
    assert cells["reward=shaped"][6] == "${:+.3f}$ [${:+.3f}$, ${:+.3f}$]".format(
        *(float(shaped[k]) for k in ("diff_final", "diff_final_ci_low", "diff_final_ci_high")))
    assert cells["reward=shaped"][7] == f"${float(shaped['diff_final_p']):.3f}$"
    assert cells["reward=sparse"][6] == "baseline" and cells["reward=sparse"][1] == sparse["seeds"] == "2"
    from results.latex import escape
    assert escape("agent.episodes_per_update=<unset> 50% & {x}") == (
        r"agent.episodes\_per\_update=\textless{}unset\textgreater{} 50\% \& \{x\}")


def test_paired_differences_pair_each_seed_with_the_baselines_and_need_its_seeds(multirun, tmp_path):
    runs = tmp_path / "runs"
    shutil.copytree(multirun, runs, ignore=shutil.ignore_patterns("comparison"))
    from omegaconf import OmegaConf
    final = {("sparse", 0): 0.25, ("sparse", 1): 0.5, ("shaped", 0): 0.5, ("shaped", 1): 1.0}
    for job in "0123":  # tiny runs never score: give each run its own last evaluation
        cfg = OmegaConf.load(runs / job / ".hydra" / "config.yaml")
        evals = read_table(runs / job / "eval.csv")
        evals[-1]["success_rate"] = final[(cfg.reward.name, cfg.seed)]
        write_csv(runs / job / "eval.csv", list(evals[0]), evals)
    res = run([str(runs), "--no-plots", "--baseline", "reward=sparse", "--paired"], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    d = [final[("shaped", s)] - final[("sparse", s)] for s in (0, 1)]  # 0.25, 0.5
    shaped = next(r for r in read_table(runs / "comparison" / "results.csv") if r["condition"] == "reward=shaped")
    assert float(shaped["diff_final"]) == pytest.approx(sum(d) / 2)
    # two pairs: the interval spans the two seeds' differences (see the worked test above);
    # unpaired it would be [0, 0.75]
    assert (float(shaped["diff_final_ci_low"]), float(shaped["diff_final_ci_high"])) == (
        pytest.approx(min(d)), pytest.approx(max(d)))
    assert float(shaped["diff_final_p"]) == pytest.approx(sign_flip_p(d, [0, 0]))
    assert shaped["paired"] == "True" and "(2 seeds, paired by seed)" in res.stdout
    assert "both paired by seed" in (runs / "comparison" / "results.tex").read_text()
    shutil.rmtree(runs / "comparison")
    shutil.rmtree(runs / "3")  # shaped seed 1: the pairs no longer match
    res = run([str(runs), "--no-plots", "--baseline", "reward=sparse", "--paired"], script="compare.py")
    errors = [line for line in res.stderr.splitlines() if "error" in line]
    assert res.returncode == 2 and errors == [
        "compare.py: error: --paired: 'reward=shaped' has seeds 0 but the baseline 'reward=sparse' has 0 1; "
        "pairing needs the same seeds (or drop --paired)"], res.stderr[-1000:]
    assert not (runs / "comparison").exists()
    res = run([str(runs), "--paired"], script="compare.py")
    assert res.returncode == 2 and "--paired pairs conditions with a baseline: give --baseline too" in res.stderr


def test_compare_refuses_what_it_cannot_compare(multirun, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    res = run([str(empty)], script="compare.py")
    assert res.returncode == 2 and "no runs in it" in res.stderr
    res = run([str(tmp_path / "missing")], script="compare.py")
    assert res.returncode == 2 and "no such directory" in res.stderr
    mixed = tmp_path / "mixed"
    shutil.copytree(multirun, mixed, ignore=shutil.ignore_patterns("comparison"))
    config = mixed / "2" / ".hydra" / "config.yaml"
    config.write_text(config.read_text().replace("ball_out: throw_in", "ball_out: end"))
    before = sorted(p for p in mixed.rglob("*"))
    res = run([str(mixed)], script="compare.py")
    assert res.returncode == 2 and "different final tasks (env.ball_out differ" in res.stderr, res.stderr
    assert sorted(p for p in mixed.rglob("*")) == before  # nothing written
    res = run([str(mixed), "--mixed-tasks", "--no-plots"], script="compare.py")
    assert res.returncode == 0 and "env.ball_out" in res.stdout
    (mixed / "1" / "summary.json").write_text("{")
    res = run([str(mixed), "--mixed-tasks"], script="compare.py")
    assert res.returncode == 2 and f"{mixed / '1' / 'summary.json'} is corrupt" in res.stderr, res.stderr
    res = run([str(multirun), "--level", "2"], script="compare.py")
    assert res.returncode == 2 and "--level=2.0: must be in [0, 1]" in res.stderr


def test_options_a_run_predates_get_the_values_that_reproduce_it():
    from omegaconf import OmegaConf
    from curriculum.experiment import fill_introduced
    old = OmegaConf.create({"env": {"control_timestep": 0.025}, "sim": {}, "agent": {"name": "ppo"}})
    fill_introduced(old)
    assert (old.env.history_obs, old.sim.stagger, old.agent.obs_norm) == (False, False, "plain")
    # made after history_obs but before obs_norm existed: it used the stage-safe default
    later = OmegaConf.create({"env": {"history_obs": True}, "sim": {"stagger": True}, "agent": {"name": "ppo"}})
    fill_introduced(later)
    assert "obs_norm" not in later.agent and later.env.history_obs is True


def test_a_run_from_before_task_stages_compares_with_one_made_after_as_one_condition(tmp_path):
    # a published run made before stages had tasks, sampler and rehearse, beside a copy whose
    # config names them at their defaults (as today's runs do): one condition, not two
    from omegaconf import OmegaConf
    old = next((ROOT / "docs" / "results" / "env3_0def_final").glob("*agent=reinforce*seed=0*"))
    shutil.copytree(old, tmp_path / "before")
    shutil.copytree(old, tmp_path / "after")
    cfg = OmegaConf.load(tmp_path / "after" / ".hydra" / "config.yaml")
    assert "tasks" not in cfg.curriculum.stages.train
    cfg.curriculum.stages.train.update({"tasks": {}, "sampler": None, "rehearse": 0.0})
    OmegaConf.save(cfg, tmp_path / "after" / ".hydra" / "config.yaml")
    res = run([str(tmp_path), "--no-plots", "--out", str(tmp_path / "cmp")], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "conditions differ in: nothing (one condition)" in res.stdout, res.stdout[:500]


def test_per_run_and_by_task_rows_from_a_scripted_run(multirun, tmp_path):
    # one run whose metrics and evaluations are rewritten to known values
    one = tmp_path / "runs" / "0"
    shutil.copytree(multirun / "0", one)
    table = read_table(one / "metrics.csv")
    assert len(table) == 8
    for i, row in enumerate(table, start=1):
        row.update(task="a" if i % 2 else "b", success=int(i in (3, 7)), goal=int(i in (3, 5, 7)),
                   touched_0=int(i >= 5), touched_1=int(i >= 5 and i != 6))
    write_csv(one / "metrics.csv", list(table[0]), table)
    evals = read_table(one / "eval.csv")
    assert [int(float(e["episode"])) for e in evals] == [4, 8]
    for e, rate in zip(evals, (0.5, 0.25)):
        e["success_rate"] = rate
    write_csv(one / "eval.csv", list(evals[0]), evals)
    out = tmp_path / "cmp"
    res = run([str(tmp_path / "runs"), "--no-plots", "--per-run", "4", "--by-task", "2", "--bootstrap", "100",
               "--out", str(out)], script="compare.py")
    assert res.returncode == 0, res.stderr[-2000:]
    (r,) = read_table(out / "runs.csv")
    # the last 4 episodes are 5-8: success at 7, goals at 5 and 7, both touched at 5, 7 and 8
    assert (r["seed"], r["status"], r["run"]) == ("0", "finished", "0")
    assert [float(r[k]) for k in ("final_success", "best_success", "episodes_to_level", "first_success_episode",
                                  "train_success", "goal", "both_touched")] == [0.25, 0.5, 4, 3, 0.25, 0.5, 0.75]
    assert "| all runs | 0 | finished | 8 | 0.250 | 0.500 | 4 |" in (out / "runs.md").read_text()
    # task a is episodes 1, 3, 5, 7 (its last 2: 5 and 7, one success); b never succeeds
    tasks = {t["task"]: t for t in read_table(out / "tasks.csv")}
    assert {k: (float(t["episodes_mean"]), float(t["success_mean"])) for k, t in tasks.items()} == {
        "a": (4, 0.5), "b": (4, 0.0)}
    assert {t["status"] for t in tasks.values()} == {"finished"}
    assert "runs.md" in res.stdout and "tasks.md" in res.stdout
    res = run([str(tmp_path / "runs"), "--per-run", "0"], script="compare.py")
    assert res.returncode == 2 and "--per-run=0: must be >= 1" in res.stderr


def test_final_evals_averages_each_runs_last_k_evaluations(multirun, tmp_path):
    one = tmp_path / "runs" / "0"
    shutil.copytree(multirun / "0", one)
    evals = read_table(one / "eval.csv")
    for e, rate in zip(evals, (0.5, 0.25)):
        e["success_rate"] = rate
    write_csv(one / "eval.csv", list(evals[0]), evals)

    def final(*flags):
        out = tmp_path / f"cmp{len(flags)}{flags[-1] if flags else ''}"
        res = run([str(tmp_path / "runs"), "--no-plots", "--bootstrap", "100", "--out", str(out), *flags],
                  script="compare.py")
        assert res.returncode == 0, res.stderr[-2000:]
        (row,) = read_table(out / "results.csv")
        text = (out / "results.md").read_text() + (out / "results.tex").read_text()
        return float(row["final_success_mean"]), int(row["final_evals"]), text

    value, k, md = final()
    assert (value, k) == (0.25, 1) and "last 1 evaluation" not in md  # the last evaluation alone
    value, k, md = final("--final-evals", "2")
    assert (value, k) == (0.375, 2) and "final success, last 2 evaluations (mean)" in md
    assert "each run's mean over its last 2 evaluations" in md  # results.tex's caption
    assert final("--final-evals", "5")[0] == 0.375  # a run with fewer evaluations: all it has
    res = run([str(tmp_path / "runs"), "--final-evals", "0"], script="compare.py")
    assert res.returncode == 2 and "--final-evals=0: must be >= 1" in res.stderr
