"""Promotion rules on synthetic success streams."""
from curriculum.promotion import Promotion
from curriculum.stages import StageConfig


def first_promotion(stage, stream):
    p = Promotion(stage)
    for k, s in enumerate(stream, start=1):
        rule = p.add(s)
        if rule:
            return k, rule
    return None, None


def test_fixed_length_promotes_after_exactly_n_episodes():
    assert first_promotion(StageConfig(episodes=7), [True] * 20) == (7, "episodes")


def test_threshold_waits_for_a_full_window_and_min_episodes():
    stage = StageConfig(threshold=0.6, window=10, min_episodes=15, max_episodes=100)
    assert first_promotion(stage, [True] * 50) == (15, "threshold")
    stage = StageConfig(threshold=0.6, window=10, max_episodes=100)
    assert first_promotion(stage, [True] * 50) == (10, "threshold")


def test_threshold_fires_when_the_moving_window_reaches_it():
    stream = [False] * 30 + [True] * 30  # window of 10: 6 of the last 10 at episode 36
    stage = StageConfig(threshold=0.6, window=10, max_episodes=1000)
    assert first_promotion(stage, stream) == (36, "threshold")


def test_max_episodes_promotes_anyway_and_says_so():
    stage = StageConfig(threshold=0.9, window=10, max_episodes=25)
    assert first_promotion(stage, [True, False] * 50) == (25, "max_episodes")


def test_combine_all_needs_both_length_and_threshold():
    stage = StageConfig(episodes=20, threshold=0.5, window=10, combine="all", max_episodes=100)
    assert first_promotion(stage, [True] * 100) == (20, "episodes+threshold")
    assert first_promotion(stage, [False] * 40 + [True] * 60) == (45, "episodes+threshold")
    stage_any = StageConfig(episodes=20, threshold=0.5, window=10, max_episodes=100)
    assert first_promotion(stage_any, [True] * 100) == (10, "threshold")


def test_state_round_trip_continues_the_same_window():
    stage = StageConfig(threshold=0.6, window=10, max_episodes=1000)
    stream = [False] * 30 + [True] * 30
    a = Promotion(stage)
    for s in stream[:33]:
        a.add(s)
    b = Promotion(stage)
    b.load_state_dict(a.state_dict())
    assert [b.add(s) for s in stream[33:36]] == [None, None, "threshold"]  # episode 36, as uninterrupted


def test_total_episodes_counts_the_runs_episodes_before_the_stage():
    stage = StageConfig(total_episodes=30)
    p = Promotion(stage, before=22)
    assert [p.add(True) for _ in range(8)] == [None] * 7 + ["total_episodes"]


def test_a_final_stage_with_total_episodes_gets_what_an_early_promotion_saved(tmp_path):
    """The first stage promotes on its threshold at 4 of its 8; the run still plays its 20."""
    import json

    from tests.cli import run
    out = tmp_path / "run"
    res = run(["curriculum=three_stage_budget", "curriculum.stages.no_defenders.threshold=0.0",
               "curriculum.stages.no_defenders.window=4", "curriculum.stages.no_defenders.max_episodes=8",
               "curriculum.stages.one_defender.max_episodes=8", "curriculum.stages.two_defenders.total_episodes=20",
               "env.time_limit=1.0", "sim.num_envs=4", "eval.every=0", "progress=false", f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    stages = json.loads((out / "stages.json").read_text())
    assert [(s["name"], s["episodes"], s["promoted_by"]) for s in stages] == [
        ("no_defenders", 4, "threshold"), ("one_defender", 8, "max_episodes"), ("two_defenders", 8, "total_episodes")]
    assert len((out / "metrics.csv").read_text().splitlines()) == 1 + 20
