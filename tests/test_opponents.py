"""Scripted defenders (opponents/): each policy's action on a hand-made state, its behaviour over
whole episodes of real physics, composer/batch parity, and the panel and task keys in a run."""
import json

import numpy as np
import pytest

from envs.batch_backend import BatchVecEnv
from envs.config import EnvConfig, Region, StartConfig
from opponents import OPPONENTS, Scene, Team
from tests import forkserver
from tests.cli import FEW_EPOCHS, ROOT, kill_when, run, start
from tests.test_batch_parity import busy_env3, compare
from tests.test_run import rows, without_wall

GOAL = np.array([6.0 + 2.0 / 3.0, 0.0])  # the defenders' goal mouth on Env 3's pitch


def scene(defender=(5.0, 0.0), drive=(-1.0, 0.0), ball=(3.0, 0.0), ball_vel=(0.0, 0.0),
          attackers=((0.0, 0.0), (-3.0, 2.0)), turn=0.0, velocity=(0.0, 0.0)) -> Scene:
    """One environment, one defender; drive: where its roll = +1 moves it."""
    return Scene(np.array([ball], float), np.array([ball_vel], float), np.array([[defender]], float),
                 np.array([[drive]], float), np.array([[velocity]], float), np.array([[turn]]),
                 np.array([attackers], float), GOAL)


def act(name, sc, **options):
    opts = {k: d for k, (d, _) in OPPONENTS[name].options.items() if k not in ("speed", "noise")}
    return [float(a[0]) for a in OPPONENTS[name].fn(sc, 0, **{**opts, **options})]


def test_the_four_policies_are_registered_and_still_is_the_default():
    assert list(OPPONENTS)[:4] == ["still", "chase", "keeper", "mark"]
    assert EnvConfig().opponents == "still" and not OPPONENTS["still"].moves


def test_chase_steers_towards_the_ball_and_rolls_at_it():
    # it faces -x (its drive axis); its left is -y. Steer +1 turns BoxHead clockwise
    roll, steer, _ = act("chase", scene(ball=(3.0, -1.0)))
    assert roll > 0.5 and steer < -0.1  # ball ahead-left: roll on, turn counter-clockwise (left)
    roll, steer, _ = act("chase", scene(ball=(3.0, 1.0)))
    assert roll > 0.5 and steer > 0.1
    # the ball rolling towards +y: it aims where the ball will be (steers further right than at the ball)
    assert act("chase", scene(ball=(3.0, 0.0), ball_vel=(0.0, 2.0)))[1] > act("chase", scene(ball=(3.0, 0.0)))[1] + 0.1
    # behind the ball (the ball between it and its goal): it goes round, not through it
    roll, steer, _ = act("chase", scene(defender=(1.0, 0.0), drive=(1.0, 0.0), ball=(3.0, 0.2)))
    assert abs(steer) > 0.2


def test_keeper_on_the_centre_line_stays_on_it_and_mark_goes_goal_side_of_its_attacker():
    post = (GOAL[0] - 1.5, 0.0)
    assert act("keeper", scene(defender=post, ball=(0.0, 0.0))) == [0.0, 0.0, 0.0]
    roll, steer, _ = act("keeper", scene(defender=(GOAL[0] - 3.5, 0.0), ball=(0.0, 0.0)))
    assert roll < -0.9 and steer == 0.0  # on the line, short of its post: straight back to it
    roll, _, _ = act("keeper", scene(defender=(GOAL[0] - 2.0, 0.0), ball=(0.0, 0.0), velocity=(2.0, 0.0)))
    assert roll > 0.5  # coasting towards its post at 2 m/s: it brakes
    man = np.array([2.0, 1.0])
    at_post = tuple(man + 1.0 * (GOAL - man) / np.linalg.norm(GOAL - man))
    assert act("mark", scene(defender=at_post, attackers=(man, (-4.0, 0.0))))[0] == 0.0
    assert act("mark", scene(defender=(5.0, -2.0), attackers=(man, (-4.0, 0.0))))[0] != 0.0
    # rank 1 marks the other attacker: the same post is then wrong
    assert act("mark", scene(defender=at_post, attackers=(man, (-4.0, 0.0))), rank=1.0)[0] != 0.0


def test_speed_scales_roll_and_steer_and_zero_is_a_cone():
    sc = scene(ball=(3.0, -1.0))
    def actions(speed):
        return Team([EnvConfig(defenders=1, opponents="chase", opponent_speed=speed)], [0], 1).act(sc, np.array([0]))
    full, half = actions(1.0), actions(0.5)
    np.testing.assert_allclose(half[0, 0, :2], 0.5 * full[0, 0, :2])
    assert not Team([EnvConfig(defenders=1, opponents="chase", opponent_speed=0.0)], [0], 1).moves


def fixed(x, y, h=0.0):
    return Region(x=[x, x], y=[y, y], heading=[h, h])


def episode(opponents, ball=(1.0, 3.0), ball_vel=(0.0, 0.0), defender=(3.0, 2.0), steps=60,
            attackers=((-5.0, -3.0), (-5.0, 3.0)), **kw):
    """One environment, attackers standing still far from play: whether the ball was struck (its
    speed jumped: nothing else speeds it up) and the defender's position at the start and the end."""
    cfg = EnvConfig(defenders=1, opponents=opponents, time_limit=60.0, start=StartConfig(
        attackers=fixed(*attackers[0]), second_attacker=fixed(*attackers[1]), defenders=fixed(*defender, np.pi),
        ball=fixed(*ball), min_separation=0.5), **kw)
    env = BatchVecEnv(cfg, 1, seed=0, nthread=1)
    env.reset()
    env.qvel[0, env.ball_dof:env.ball_dof + 2] = ball_vel  # the ball rolled past
    env.batch.forward()
    start, struck, speed = env._scene().defenders[0, 0].copy(), False, np.hypot(*ball_vel)
    for _ in range(steps):
        env.step(np.zeros((1, 2, 3)))
        now = float(np.linalg.norm(env._scene().ball_vel[0]))
        struck, speed = struck or now > speed + 0.5, now
    return struck, start, env._scene().defenders[0, 0]


def test_over_an_episode_chase_strikes_a_rolling_ball_still_does_not_and_the_keeper_goes_home():
    rolled = dict(ball=(1.0, -3.0), ball_vel=(0.0, 2.5), defender=(3.5, 2.5))
    assert episode("chase", **rolled)[0]
    assert not episode("still", **rolled)[0]
    _, start, end = episode("keeper", ball=(-4.0, 0.0), defender=(3.0, 2.0), steps=40)
    assert np.linalg.norm(end - GOAL) < np.linalg.norm(start - GOAL) - 1.0
    assert abs(np.linalg.norm(end - GOAL) - 1.5) < 0.5  # on its arc
    _, _, end = episode("mark", ball=(-4.0, 0.0), defender=(5.0, -2.0), steps=50, attackers=((-5.0, 3.0), (0.0, -2.0)))
    man = np.array([0.0, -2.0])  # the attacker nearer the goal
    post = man + (GOAL - man) / np.linalg.norm(GOAL - man)
    assert np.linalg.norm(end - post) < 0.6, end


@pytest.mark.parametrize("opponents", ["chase", "keeper", "mark",
                                       ["keeper", {"name": "chase", "speed": 0.6, "noise": 0.3}]])
def test_composer_and_batch_agree_with_moving_defenders(opponents):
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (120, 2, 2, 3))
    counts = compare(busy_env3(2, opponents=opponents), actions)
    assert counts["done"] >= 3 and counts["touch"] > 0


CURRICULUM = """name: opponents_test
stages:
  cones: {episodes: 12, env: {defenders: 2, opponents: still}}
  moving:
    episodes: 36
    env: {defenders: 2}
    tasks:
      chase: {env: {opponents: chase}}
      keeper_chase: {env: {opponents: [keeper, chase], opponent_speed: 0.5}}
"""


def test_a_stage_change_from_still_to_moving_and_a_task_per_opponent_resume_after_kill_9(tmp_path):
    (tmp_path / "curriculum").mkdir()
    (tmp_path / "curriculum" / "opponents_test.yaml").write_text(CURRICULUM)
    args = ["--config-dir", str(tmp_path), "curriculum=opponents_test", "env=env4", "agent=ppo", *FEW_EPOCHS,
            "agent.rollout_steps=16", "env.time_limit=1.0", "sim.num_envs=4", "eval.every=12", "eval.episodes=2",
            "eval.opponents=[still,{opponents: chase, opponent_speed: 0.5}]", "checkpoint_every=4", "progress=false"]
    ref = tmp_path / "ref"
    res = run(args + [f"hydra.run.dir={ref}"])
    assert res.returncode == 0, res.stderr[-2000:]
    table = rows(ref / "metrics.csv")
    assert {r["task"] for r in table if r["stage_name"] == "cones"} == {"cones"}
    assert {r["task"] for r in table if r["stage_name"] == "moving"} == {"chase", "keeper_chase"}
    evals = rows(ref / "eval.csv")
    assert [k for k in evals[0] if k.startswith("success_")] == ["success_rate", "success_still", "success_chase@0.5"]
    for e in evals:
        assert float(e["success_rate"]) == pytest.approx((float(e["success_still"]) + float(e["success_chase@0.5"])) / 2)
    out = tmp_path / "killed"
    proc = start([*args, f"hydra.run.dir={out}"])
    kill_when(proc, out / "checkpoints" / "last.pt",
              lambda s: s["mid_stage"] and s["progress"]["stage"] == 1 and s["progress"]["episodes"] >= 20, poll=0.02)
    assert len(rows(out / "metrics.csv")) < 48, "the run finished before it was killed"
    res = run([f"resume={out}"])
    assert res.returncode == 0, res.stderr[-2000:]
    assert without_wall(rows(out / "metrics.csv")) == without_wall(table)
    assert rows(out / "eval.csv") == evals
    # compare.py: final success per member and their mean
    res = forkserver.run(["compare.py", str(ref), "--bootstrap", "50", "--out", str(tmp_path / "cmp")],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    text = (tmp_path / "cmp" / "results.md").read_text()
    assert "Final success per panel member" in text and "| still | chase@0.5 |" in text
