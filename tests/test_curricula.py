"""Curricula beyond a fixed sequence: task mixtures, rehearsal, learning progress, and the
registered promotion rules and samplers (curriculum/promotion.py, curriculum/samplers.py)."""
import csv
import dataclasses

import numpy as np
import pytest

from tests import forkserver
from tests.cli import FEW_EPOCHS, ROOT, kill_when, run, start


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def without_wall(table):
    return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in table]


def test_a_mixture_stage_draws_tasks_in_the_declared_proportions_and_every_row_names_its_task(tmp_path):
    # one-step episodes (time limit = one decision), so a few hundred steps give 2400 resets
    out = tmp_path / "mix"
    res = run(["curriculum=mixture", "curriculum.stages.mixture.episodes=2400", "env.time_limit=0.1",
               "sim.num_envs=24", "eval.every=0", "progress=false", "agent=ppo",
               "curriculum.stages.mixture.tasks.no_defenders.weight=1",
               "curriculum.stages.mixture.tasks.one_defender.weight=2",
               "curriculum.stages.mixture.tasks.two_defenders.weight=3", f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    table = rows(out / "metrics.csv")
    assert len(table) == 2400
    names = ["no_defenders", "one_defender", "two_defenders"]
    assert {r["task"] for r in table} == set(names)
    counts = np.array([sum(r["task"] == n for r in table) for n in names])
    expected = len(table) * np.array([1, 2, 3]) / 6
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 13.8, (counts, expected)  # chi-square, 2 degrees of freedom: p = 0.001
    weights = rows(out / "curriculum.csv")[0]
    assert [round(float(weights[f"weight_{n}"]), 6) for n in names] == [round(1 / 6, 6), round(2 / 6, 6), 0.5]


def test_learning_progress_weights_follow_the_moving_averages_by_hand_and_keep_the_floor():
    from curriculum.samplers import LearningProgress
    lp = LearningProgress(["a", "b"], [1, 1], every=4, fast_rate=0.5, slow_rate=0.25, epsilon=0.2)
    assert lp.probabilities().tolist() == [0.5, 0.5]
    # first window: a 2/2, b 0/2 -> both averages start there, no progress yet: uniform
    stream = [(0, 1), (1, 0), (0, 1), (1, 0)]
    assert [lp.observe(t, s) for t, s in stream] == [False, False, False, True]
    assert lp.fast.tolist() == [1.0, 0.0] and lp.slow.tolist() == [1.0, 0.0]
    assert lp.probabilities().tolist() == [0.5, 0.5]
    # second window: a 1/2 -> fast 0.75, slow 0.875 (progress 0.125); b 2/2 -> fast 0.5, slow 0.25 (0.25)
    for t, s in [(0, 1), (0, 0), (1, 1), (1, 1)]:
        lp.observe(t, s)
    assert np.allclose(lp.fast, [0.75, 0.5]) and np.allclose(lp.slow, [0.875, 0.25])
    share = np.array([0.125, 0.25]) / 0.375
    assert np.allclose(lp.probabilities(), 0.2 / 2 + 0.8 * share)
    # third window: only b played (a keeps its averages); b 2/2 again
    for s in (1, 1, 1, 1):
        lp.observe(1, s)
    fast_b, slow_b = 0.5 + 0.5 * 0.5, 0.25 + 0.25 * 0.75
    assert np.allclose(lp.fast, [0.75, fast_b]) and np.allclose(lp.slow, [0.875, slow_b])
    progress = np.array([0.125, abs(fast_b - slow_b)])
    assert np.allclose(lp.probabilities(), 0.1 + 0.8 * progress / progress.sum())
    # a task without progress keeps the epsilon floor
    only = LearningProgress(["a", "b"], [1, 1], every=2, fast_rate=1.0, slow_rate=0.1, epsilon=0.3)
    for t, s in [(0, 0), (1, 0), (0, 1), (1, 0), (0, 1), (1, 0)]:
        only.observe(t, s)
    assert only.probabilities()[1] == pytest.approx(0.15) and only.probabilities().sum() == pytest.approx(1.0)
    state = only.state_dict()
    again = LearningProgress(["a", "b"], [1, 1], every=2, fast_rate=1.0, slow_rate=0.1, epsilon=0.3)
    again.load_state_dict(state)
    assert again.probabilities().tolist() == only.probabilities().tolist()


def test_learnability_weights_follow_p_one_minus_p_of_the_moving_average_by_hand():
    from curriculum.samplers import Learnability
    lb = Learnability(["a", "b", "c"], [1, 1, 1], every=4, rate=0.5, epsilon=0.3)
    assert lb.probabilities().tolist() == pytest.approx([1 / 3] * 3)
    # first window: a 2/2 (p 1, score 0), b 1/2 (p 0.5, score 0.25), c unplayed (score 0)
    assert [lb.observe(t, s) for t, s in [(0, 1), (1, 1), (0, 1), (1, 0)]] == [False, False, False, True]
    assert lb.success[:2].tolist() == [1.0, 0.5] and np.isnan(lb.success[2])
    assert np.allclose(lb.probabilities(), [0.1, 0.1 + 0.7, 0.1])
    # second window: a 0/1 -> p 1 + 0.5 (0 - 1) = 0.5; b 1/1 -> 0.75; c 1/2 -> its first value, 0.5
    for t, s in [(0, 0), (1, 1), (2, 1), (2, 0)]:
        lb.observe(t, s)
    assert np.allclose(lb.success, [0.5, 0.75, 0.5])
    score = np.array([0.25, 0.75 * 0.25, 0.25])
    assert np.allclose(lb.probabilities(), 0.1 + 0.7 * score / score.sum())
    assert lb.columns()["success_b"] == pytest.approx(0.75)
    # every task mastered: no score anywhere, uniform
    done = Learnability(["a", "b"], [1, 1], every=2, rate=1.0, epsilon=0.0)
    for t in (0, 1):
        done.observe(t, 1)
    assert done.probabilities().tolist() == [0.5, 0.5]
    again = Learnability(["a", "b", "c"], [1, 1, 1], every=4, rate=0.5, epsilon=0.3)
    again.load_state_dict(lb.state_dict())
    assert again.probabilities().tolist() == lb.probabilities().tolist()
    assert [again.observe(0, 1) for _ in range(4)] == [lb.observe(0, 1) for _ in range(4)]
    assert again.probabilities().tolist() == lb.probabilities().tolist()


def test_plr_ranks_the_moving_average_score_with_temperature_and_staleness_by_hand():
    from curriculum.samplers import PrioritizedReplay
    from curriculum.scores import EpisodeScores, positive_value_loss
    # a 3-step episode, gamma 0.5, lambda 0.5: deltas 1 + 0.5*2 - 1 = 1, 0 + 0.5*0 - 2 = -2,
    # 4 + 0.5*3 - 0 = 5.5 (cut by the time limit: V after it is 3); A_2 = 5.5,
    # A_1 = -2 + 0.25*5.5 = -0.625, A_0 = 1 + 0.25*(-0.625) = 0.84375; mean of the positive parts
    assert positive_value_loss([1, 0, 4], [1, 2, 0], 3.0, 0.5, 0.5) == pytest.approx((5.5 + 0.84375) / 3)
    sc = EpisodeScores(num_envs=2, max_steps=4, gamma=0.5, lam=0.5)
    for t, (v, r) in enumerate([(1, 1), (2, 0), (0, 4)]):
        sc.record(np.array([t, 0]), np.array([v, 9.0]), np.array([r, 9.0]))
    assert sc.finish(0, 3, 3.0) == pytest.approx((5.5 + 0.84375) / 3)
    plr = PrioritizedReplay(["a", "b", "c"], [1, 1, 1], every=4, temperature=0.5, staleness=0.2, rate=0.5)
    assert plr.probabilities().tolist() == pytest.approx([1 / 3] * 3)
    # window 1: a scores 0.2 and 0.4 (mean 0.3), b 0.1, c 0.5; c played last, a two episodes before
    stream = [(0, 0.2), (1, 0.1), (0, 0.4), (2, 0.5)]
    assert [plr.observe(t, False, x) for t, x in stream] == [False, False, False, True]
    assert plr.score_avg.tolist() == pytest.approx([0.3, 0.1, 0.5])
    h = np.array([1 / 2, 1 / 3, 1.0]) ** 2  # ranks 2, 3, 1; 1 / temperature = 2
    age = np.array([4 - 3, 4 - 2, 0])  # own-task episodes since each was last played
    expected = 0.8 * h / h.sum() + 0.2 * age / age.sum()
    assert np.allclose(plr.probabilities(), expected)
    assert plr.columns()["score_c"] == pytest.approx(0.5)
    # window 2: only b, scoring 0.9 -> 0.1 + 0.5 (0.9 - 0.1) = 0.5, tying c; a tie keeps task order
    for _ in range(4):
        plr.observe(1, True, 0.9)
    assert plr.score_avg.tolist() == pytest.approx([0.3, 0.5, 0.5])
    h = np.array([1 / 3, 1.0, 1 / 2]) ** 2
    age = np.array([8 - 3, 0, 8 - 4])
    assert np.allclose(plr.probabilities(), 0.8 * h / h.sum() + 0.2 * age / age.sum())
    # a task never scored ranks first; the state goes on identically
    fresh = PrioritizedReplay(["a", "b"], [1, 1], every=2, temperature=1.0, staleness=0.0)
    fresh.observe(0, False, 0.7)
    fresh.observe(0, False, 0.7)
    assert np.allclose(fresh.probabilities(), [1 / 3, 2 / 3])
    again = PrioritizedReplay(["a", "b", "c"], [1, 1, 1], every=4, temperature=0.5, staleness=0.2, rate=0.5)
    again.load_state_dict(plr.state_dict())
    assert [again.observe(2, False, 0.1) for _ in range(4)] == [plr.observe(2, False, 0.1) for _ in range(4)]
    assert again.probabilities().tolist() == plr.probabilities().tolist()


def adaptive(name: str) -> list:
    """A short run of an adaptive sampler: Env 1 with the ball placed around the goal line, so a
    1 s episode succeeds often but not always and the weights have success to follow."""
    return [f"curriculum={name}", f"curriculum.stages.{name}.episodes=120", f"curriculum.stages.{name}.sampler.every=6",
            "env=env1", "reward=env1", "env.start.ball.x=[8.0,11.0]", "env.start.ball.y=[-1.0,1.0]",
            "env.time_limit=1.0", "sim.num_envs=4", "eval.every=16", "eval.episodes=2", "checkpoint_every=8",
            "progress=false", "agent=ppo", "agent.rollout_steps=16", *FEW_EPOCHS, "logger=tensorboard"]


@pytest.mark.parametrize("name", ["learning_progress", "plr"])
def test_kill_9_mid_stage_with_an_adaptive_sampler_resumes_row_for_row(name, tmp_path):
    LP = adaptive(name)  # plr also checkpoints each running episode's values and rewards
    ref = tmp_path / "ref"
    res = run(LP + [f"hydra.run.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    weights = rows(ref / "curriculum.csv")
    assert len(weights) == 1 + 120 // 6  # the stage's start and every recomputation
    assert len({tuple(r[f"weight_{t}"] for t in ("no_defenders", "one_defender", "two_defenders"))
                for r in weights}) > 1, "the weights never moved"
    out = tmp_path / "killed"
    proc = start([*LP, f"hydra.run.dir={out}"])
    # after a mid-stage checkpoint that holds recomputed weights
    kill_when(proc, out / "checkpoints" / "last.pt",
              lambda s: s["mid_stage"] and s["progress"]["curriculum_rows"] >= 3, poll=0.02)
    assert len(rows(out / "metrics.csv")) < 120, "the run finished before it was killed"
    res = run([f"resume={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert without_wall(rows(out / "metrics.csv")) == without_wall(rows(ref / "metrics.csv"))
    assert rows(out / "eval.csv") == rows(ref / "eval.csv")
    assert rows(out / "curriculum.csv") == weights
    # published (curriculum.csv gzipped), compare.py plots one seed's weights from it
    from results.publish import publish
    publish(tmp_path, tmp_path / "published")
    assert (tmp_path / "published" / "ref" / "curriculum.csv.gz").exists()
    res = forkserver.run(["compare.py", str(tmp_path / "published" / "ref"), "--bootstrap", "50",
                          "--out", str(tmp_path / "cmp")], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / "cmp" / "curriculum_weights.png").exists()
    from tests.test_run import tensorboard_scalars
    tb = tensorboard_scalars(out)  # the weights in TensorBoard too, each recomputation once
    assert [(s, round(v, 5)) for s, v in tb["curriculum/weight_two_defenders"]] == [
        (int(r["episode"]), round(float(r["weight_two_defenders"]), 5)) for r in weights]


def test_rehearsal_plays_earlier_tasks_on_its_share_of_resets_and_promotion_counts_the_stage_only(tmp_path):
    out = tmp_path / "rehearse"
    res = run(["curriculum=three_stage_rehearsal", "curriculum.stages.no_defenders.episodes=24",
               "curriculum.stages.one_defender.episodes=600", "curriculum.stages.two_defenders.episodes=600",
               "curriculum.stages.two_defenders.rehearse=0.5", "env.time_limit=0.1", "sim.num_envs=24",
               "eval.every=0", "progress=false", "agent=ppo", f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    table = rows(out / "metrics.csv")
    by_stage = {s: [r["task"] for r in table if r["stage_name"] == s] for s in ("one_defender", "two_defenders")}
    assert len(by_stage["one_defender"]) == 600  # rehearsal episodes are part of the stage's budget
    assert set(by_stage["one_defender"]) == {"one_defender", "no_defenders"}
    share = by_stage["one_defender"].count("no_defenders") / 600
    assert abs(share - 0.2) < 0.06
    final = by_stage["two_defenders"]
    assert abs(final.count("two_defenders") / 600 - 0.5) < 0.07
    assert abs(final.count("no_defenders") - final.count("one_defender")) < 80  # uniform over earlier tasks
    assert {r["task"] for r in table if r["stage_name"] == "no_defenders"} == {"no_defenders"}


@pytest.mark.parametrize("backend", ["batch", "composer"])
def test_absent_defenders_in_a_mixed_batch_observe_as_a_per_task_model_does(backend):
    from envs import layout, make_vec_env
    from envs.config import EnvConfig, SimConfig
    base = EnvConfig(time_limit=2.0)
    tasks = [dataclasses.replace(base, defenders=d) for d in (0, 1, 2)]
    sim = SimConfig(backend=backend, num_envs=3, nthread=1)
    mixed = make_vec_env(base, sim, 5, tasks=tasks)
    mixed.draw_tasks = lambda ids: np.asarray(ids) % 3  # environment i plays i defenders
    alone = [make_vec_env(t, sim, 5) for t in tasks]  # today's per-task models, the same seeds
    sl = layout.slices(base.max_defenders, base.history_obs)
    rng = np.random.default_rng(0)
    obs, ref = mixed.reset(), [a.reset() for a in alone]
    for step in range(25):
        for i in range(3):
            for k in range(2):
                for piece, _ in layout.defender_slot(k):
                    assert np.array_equal(obs[i][:, sl[piece]], ref[i][i][:, sl[piece]]) or k < i, (step, i, piece)
                assert obs[i][0, sl[f"opponent_{k}_present"]][0] == float(k < i)
            assert np.allclose(obs[i], ref[i][i], atol=1e-8), (step, i)
        actions = rng.uniform(-1, 1, (3, 2, 3))
        obs, ev, _ = mixed.step(actions)
        ref = [a.step(actions)[0] for a in alone]
        assert ev.task.tolist() == [0, 1, 2]


def test_a_mixed_batch_matches_mixed_composer_environments():
    from envs import make_vec_env
    from envs.config import EnvConfig, SimConfig
    base = EnvConfig(time_limit=1.0)
    tasks = [dataclasses.replace(base, defenders=d) for d in (2, 0, 1)]
    envs = []
    for backend in ("batch", "composer"):
        e = make_vec_env(base, SimConfig(backend=backend, num_envs=4, nthread=1), 9, tasks=tasks)
        draws = np.random.default_rng(3)
        e.draw_tasks = lambda ids, d=draws: d.integers(0, 3, len(ids))
        envs.append(e)
    rng = np.random.default_rng(1)
    a, b = envs[0].reset(), envs[1].reset()
    for _ in range(30):  # episodes of 10 steps: three resets per environment, new tasks each
        assert np.allclose(a, b, atol=1e-6)
        actions = rng.uniform(-1, 1, (4, 2, 3))
        (a, ea, _), (b, eb, _) = envs[0].step(actions), envs[1].step(actions)
        assert ea.task.tolist() == eb.task.tolist() and ea.done.tolist() == eb.done.tolist()


@pytest.mark.parametrize("override,needle", [
    (["curriculum=mixture", "curriculum.stages.mixture.tasks.no_defenders.weight=0",
      "curriculum.stages.mixture.tasks.one_defender.weight=0", "curriculum.stages.mixture.tasks.two_defenders.weight=0"],
     "curriculum.stages.mixture.tasks: the weights sum to 0.0; they must sum to a positive number"),
    (["curriculum=mixture", "curriculum.stages.mixture.tasks.one_defender.weight=-1"],
     "curriculum.stages.mixture.tasks.one_defender.weight=-1: must be a number >= 0"),
    (["curriculum=mixture", "curriculum.stages.mixture.sampler=greedy"],
     "curriculum.stages.mixture.sampler='greedy': unknown sampler; allowed: fixed, mixture, learning_progress, "
     "learnability"),
    (["curriculum=learning_progress", "+curriculum.stages.learning_progress.sampler.speed=2"],
     "curriculum.stages.learning_progress.sampler.speed: not an option of sampler 'learning_progress'; "
     "its options: name, every, fast_rate, slow_rate, epsilon"),
    (["curriculum=learning_progress", "curriculum.stages.learning_progress.sampler.epsilon=1.5"],
     "curriculum.stages.learning_progress.sampler.epsilon=1.5: must be a number in [0, 1]"),
    (["+curriculum.stages.one_defender.patience=3"],
     "curriculum.stages.one_defender.patience: unknown stage key; allowed: env, reward, tasks, sampler, "
     "rehearse, combine, threshold, window, min_episodes, episodes, max_episodes, total_episodes"),
    (["curriculum=three_stage_budget", "curriculum.stages.one_defender.max_episodes=10000"],
     "curriculum.stages.two_defenders.total_episodes=15000: the stages before it may take 15000 episodes"),
    (["curriculum=three_stage_budget", "curriculum.stages.one_defender.threshold=1.5"],
     "curriculum.stages.one_defender.threshold=1.5: must be in [0, 1]"),
    (["curriculum=three_stage_rehearsal", "curriculum.stages.one_defender.rehearse=1.0"],
     "curriculum.stages.one_defender.rehearse=1.0: must be in [0, 1)"),
    (["curriculum=three_stage_rehearsal", "curriculum.stages.one_defender.rehearse=-0.1"],
     "curriculum.stages.one_defender.rehearse=-0.1: must be in [0, 1)"),
    (["curriculum=three_stage_rehearsal", "curriculum.stages.no_defenders.rehearse=0.1"],
     "curriculum.stages.no_defenders.rehearse=0.1: the first stage has no earlier tasks to rehearse"),
    (["curriculum=mixture", "+curriculum.stages.mixture.tasks.two_defenders.env.time_limit=5"],
     "curriculum.stages.mixture: tasks of one stage (rehearsed ones included) may differ only in defenders, "
     "start, opponents, opponent_speed; env.time_limit differs"),
    (["curriculum=mixture", "+curriculum.stages.mixture.tasks.one_defender.speed=1"],
     "curriculum.stages.mixture.tasks.one_defender.speed: unknown task key; allowed: env, reward, weight"),
    (["curriculum=mixture", "curriculum.stages.mixture.sampler=fixed"],
     "curriculum.stages.mixture.sampler=fixed plays one task; the stage has 3 (use mixture)"),
])
def test_bad_curriculum_input_is_one_line_and_exit_2(override, needle, tmp_path):
    res = run(override + ["progress=false", f"hydra.run.dir={tmp_path / 'bad'}"], timeout=120)
    assert res.returncode == 2, res.stderr[-1500:]
    assert needle in res.stderr, res.stderr[-1500:]
    assert len([line for line in res.stderr.splitlines() if line.strip()]) == 1, res.stderr
    assert not (tmp_path / "bad" / "metrics.csv").exists()


NEW_RULE = """
from typing import Optional
import curriculum.promotion as promotion

@promotion.rule("patience")  # a new rule: one class, nothing else edited
class Patience(promotion.Rule):
    options = {"patience": (Optional[int], None)}
    ends = True

    @staticmethod
    def holds(stage, p):
        return p.count >= stage.patience

from curriculum.stages import STAGE_KEYS, StageConfig
assert "patience" in STAGE_KEYS
p = promotion.Promotion(StageConfig(patience=3))
print([p.add(True) for _ in range(3)])
"""


def test_a_new_promotion_rule_is_one_registered_class_whose_option_becomes_a_stage_key():
    res = forkserver.run(["-c", NEW_RULE], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.strip() == "[None, None, 'patience']"


def test_plr_refuses_an_agent_without_a_value_function_at_start_up(tmp_path):
    from omegaconf import OmegaConf

    from agents.base import AGENTS, Agent, register
    from agents.reinforce import Reinforce, ReinforceConfig
    from config_error import ConfigError
    from curriculum.experiment import ExperimentConfig, validate
    from curriculum.orchestrator import Orchestrator

    @register("no_values", ReinforceConfig)
    class NoValues(Reinforce):  # a learner that does not offer values()
        values = Agent.values

    from hydra import compose, initialize_config_dir

    from curriculum.experiment import register_schema
    register_schema()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        composed = compose(config_name="config", overrides=["curriculum=plr", "env=env3", "reward=shaped"])
    try:
        cfg = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(ExperimentConfig), composed,
                                                  {"agent": {"name": "no_values"}}))
        with pytest.raises(ConfigError, match=r"sampler='plr' scores episodes by the learner's values, "
                                              r"and agent 'no_values' has none"):
            Orchestrator(validate(cfg), tmp_path)
        assert not any(tmp_path.iterdir())  # refused before any file was written
        cfg.agent = {"name": "reinforce"}  # the same curriculum with a learner that has them
        Orchestrator(validate(cfg), tmp_path)
        assert (tmp_path / "metrics.csv").exists()
    finally:
        del AGENTS["no_values"]
