"""results.probe: finished runs' final policies played on a chosen task."""
import csv
import shutil
import subprocess
import sys

import pytest

from tests import forkserver
from tests.cli import ROOT, TINY_SINGLE, run


def probe(*args):
    return forkserver.run(["-m", "results.probe", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("probe") / "study"
    for seed in (0, 1):
        res = run(TINY_SINGLE + [f"seed={seed}", f"hydra.run.dir={root}/s{seed}"])
        assert res.returncode == 0, res.stderr[-2000:]
    return root


def test_each_finished_run_plays_the_chosen_task_the_same_way_twice(study, tmp_path):
    res = probe(study, "--defenders", 0, "--episodes", 4, "--out", tmp_path / "a.csv")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "a.csv")))
    assert sorted(int(r["seed"]) for r in rows) == [0, 1]
    for r in rows:
        assert int(r["defenders"]) == 0 and int(r["episodes"]) == 4 and int(r["episodes_trained"]) == 8
        assert 0.0 <= float(r["success_rate"]) <= 1.0 and float(r["success_rate"]) * 4 == int(float(r["success_rate"]) * 4)
        assert 1 <= float(r["mean_length"]) <= 10  # 1 s at 0.1 s a decision
    mean = sum(float(r["success_rate"]) for r in rows) / 2
    assert "0 defender(s) (still), 4 episodes a run\n" in res.stdout and f"| all runs | 2 | {mean:.3f} |" in res.stdout
    again = probe(study, "--defenders", 0, "--episodes", 4, "--out", tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()


def test_differences_from_a_baseline_are_the_csv_means_and_a_wrong_baseline_lists_the_conditions(study, tmp_path):
    other = tmp_path / "other" / "s0"
    res = run(TINY_SINGLE + ["agent.policy_lr=0.01", f"hydra.run.dir={other}"])
    assert res.returncode == 0, res.stderr[-2000:]
    res = probe(study, other.parent, "--defenders", 0, "--episodes", 4, "--baseline", "agent.policy_lr=0.0001",
                "--out", tmp_path / "p.csv")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "p.csv")))
    rate = {c: [float(r["success_rate"]) for r in rows if r["condition"] == c] for c in {r["condition"] for r in rows}}
    assert sorted(map(len, rate.values())) == [1, 2]
    base, = (c for c in rate if "0.0001" in c)
    moved, = (c for c in rate if c != base)
    diff = sum(rate[moved]) - sum(rate[base]) / 2
    assert f"Differences from the baseline `{base}` (2 seeds)" in res.stdout
    assert f"| {moved} | 1 | {diff:+.3f} |" in res.stdout
    res = probe(study, other.parent, "--defenders", 0, "--episodes", 1, "--baseline", "agent.policy_lr=7")
    errors = [line for line in res.stderr.splitlines() if line.startswith("probe: error:")]
    assert res.returncode == 2 and len(errors) == 1 and base in errors[0] and moved in errors[0], res.stderr[-1000:]
    res = probe(study, other.parent, "--episodes", 1, "--baseline", "agent.policy_lr=0.0001", "--paired")
    assert res.returncode == 2 and f"--paired: '{moved}' has seeds 0 but the baseline '{base}' has 0 1" in res.stderr
    assert "s0: " not in res.stderr  # refused before any episode was played


def test_paired_differences_pair_the_probed_seeds(study, tmp_path):
    other = tmp_path / "other"
    for seed in (0, 1):
        res = run(TINY_SINGLE + ["agent.policy_lr=0.01", f"seed={seed}", f"hydra.run.dir={other}/s{seed}"])
        assert res.returncode == 0, res.stderr[-2000:]
    res = probe(study, other, "--defenders", 0, "--episodes", 4, "--baseline", "agent.policy_lr=0.0001",
                "--paired", "--out", tmp_path / "p.csv")
    assert res.returncode == 0, res.stderr[-2000:]
    rate = {(r["condition"], int(r["seed"])): float(r["success_rate"]) for r in csv.DictReader(open(tmp_path / "p.csv"))}
    base, = {c for c, _ in rate if "0.0001" in c}
    moved, = {c for c, _ in rate if c != base}
    d = [rate[(moved, s)] - rate[(base, s)] for s in (0, 1)]
    assert "(2 seeds, paired by seed)" in res.stdout
    # two pairs: the 95% interval is the two seeds' differences (tests/test_compare.py)
    assert f"| {moved} | 2 | {sum(d) / 2:+.3f} | [{min(d):+.3f}, {max(d):+.3f}] |" in res.stdout


def test_opponents_play_the_probed_task_and_name_themselves(study, tmp_path):
    res = probe(study, "--opponents", "[keeper, chase]", "--opponent-speed", 0.5, "--episodes", 2, "--out", tmp_path / "o.csv")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "o.csv")))
    assert [r["opponents"] for r in rows] == ["keeper+chase@0.5"] * 2 and {r["defenders"] for r in rows} == {"2"}
    assert "2 defender(s) (keeper+chase@0.5), 2 episodes a run" in res.stdout


def test_unfinished_runs_are_left_out_and_counted(study, tmp_path):
    copy = tmp_path / "study"
    shutil.copytree(study, copy)
    summary = copy / "s1" / "summary.json"
    summary.unlink()
    res = probe(copy, "--defenders", 1, "--episodes", 2)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "1 defender(s) (still), 2 episodes a run; 1 unfinished run(s) left out" in res.stdout
    assert "| all runs | 1 |" in res.stdout


@pytest.mark.parametrize("args,needle", [
    (["{tmp}/nope"], "no such directory"),
    (["{study}", "--defenders", "5"], "--defenders 5: allowed 0..2"),
    (["{study}", "--episodes", "0"], "--episodes 0: must be >= 1"),
    (["{bare}"], "no checkpoints/last.pt"),
    (["{study}", "--opponents", "goalie"], "--opponents/--opponent-speed: env.opponents='goalie': unknown opponent"),
    (["{study}", "--opponents", "chase", "--opponent-speed", "2"], "env.opponent_speed=2.0: must be a number in [0, 1]"),
])
def test_bad_input_is_one_clear_error(study, tmp_path, args, needle):
    bare = tmp_path / "bare"
    shutil.copytree(study / "s0", bare / "s0")
    (bare / "s0" / "checkpoints" / "last.pt").unlink()
    res = probe(*[a.format(tmp=tmp_path, study=study, bare=bare) for a in args])
    errors = [line for line in res.stderr.splitlines() if line.startswith("probe: error:")]
    assert res.returncode == 2 and len(errors) == 1 and needle in errors[0], res.stderr[-1000:]
