"""Scripted attackers (opponents/attackers.py): the relay's actions on hand-made observations,
and over whole episodes of real physics on Env 3 against zero actions."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from config_error import ConfigError
from envs import layout
from envs.batch_backend import BatchVecEnv
from envs.config import EnvConfig
from opponents.attackers import ATTACKERS, scripted_attackers

SLICES = layout.slices(2, True)


def obs(ball, goal, mate, touched=(0.0, 0.0), gyro=0.0):
    """One environment, both attackers: each one's egocentric ball, goal and teammate (x, y)."""
    o = np.zeros((1, 2, layout.obs_dim(2, True)))
    for i in range(2):
        o[0, i, SLICES["ball_ego_position"]][:2] = ball[i]
        o[0, i, SLICES["opponent_goal_mid"]][:2] = goal[i]
        o[0, i, SLICES["teammate_0_ego_position"]][:2] = mate[i]
        o[0, i, SLICES["sensors_gyro"]][2] = gyro
        o[0, i, SLICES["own_touched"]] = touched[i]
        o[0, i, SLICES["teammate_touched"]] = touched[1 - i]
    return o


def relay(**options):
    return scripted_attackers({"name": "relay", **options}, SLICES, "test")[1]


def test_the_relay_drives_the_nearer_attacker_through_the_ball_and_turns_the_way_it_must():
    # attacker 0: the ball 1 m along its drive axis (-x: BoxHead rolls away from its face), the
    # goal beyond it; attacker 1 is farther from the ball than its teammate is
    a = relay().policy(obs(ball=[(-1.0, 0.0), (-4.0, 0.0)], goal=[(-6.0, 0.0), (-9.0, 0.0)],
                           mate=[(5.0, 5.0), (-3.0, 0.0)]))
    np.testing.assert_allclose(a[0, 0], [1.0, 0.0, 0.0], atol=1e-12)  # roll on, no turn
    np.testing.assert_array_equal(a[0, 1], 0.0)  # the farther one waits
    # the ball ahead and to the clockwise side of the drive axis: roll on and turn clockwise (+1)
    a = relay().policy(obs(ball=[(-2.0, 0.5), (9.0, 9.0)], goal=[(-8.0, 0.5), (9.0, 9.0)], mate=[(9.0, 9.0)] * 2))
    assert a[0, 0, 0] > 0.5 and a[0, 0, 1] > 0.5
    half = relay(speed=0.5).policy(obs(ball=[(-2.0, 0.5), (9.0, 9.0)], goal=[(-8.0, 0.5), (9.0, 9.0)],
                                       mate=[(9.0, 9.0)] * 2))
    np.testing.assert_allclose(half[0, 0, :2], 0.5 * a[0, 0, :2])


def test_the_attacker_that_touched_waits_for_its_teammate_who_goes_though_farther():
    ball, goal, mate = [(-1.0, 0.0), (-4.0, 0.0)], [(-6.0, 0.0), (-9.0, 0.0)], [(5.0, 5.0), (-3.0, 0.0)]
    a = relay().policy(obs(ball, goal, mate, touched=(1.0, 0.0)))
    np.testing.assert_array_equal(a[0, 0], 0.0)  # attacker 0 has touched: it waits
    assert a[0, 1, 0] != 0.0  # attacker 1, farther from the ball, goes for it
    a = relay().policy(obs(ball, goal, mate, touched=(1.0, 1.0)))  # both have: the nearer goes
    assert a[0, 0, 0] != 0.0 and not a[0, 1].any()


def env3(defenders):
    cfg = OmegaConf.merge(OmegaConf.structured(EnvConfig), OmegaConf.load(Path(__file__).parents[1] / "conf/env/env3.yaml"))
    return dataclasses.replace(OmegaConf.to_object(cfg), defenders=defenders)


def test_over_whole_episodes_the_relay_touches_scores_and_passes_where_zero_actions_do_nothing(defenders=2):
    def play(policy, n=32):
        env = BatchVecEnv(env3(defenders), n, seed=5, nthread=1)
        o, done = env.reset(), np.zeros(n, bool)
        goal, touched, success = np.zeros(n, bool), np.zeros((n, 2), bool), np.zeros(n, bool)
        while not done.all():
            o, ev, _ = env.step(policy(o))
            live = ~done
            goal |= ev.goal & live
            touched |= ev.touch.astype(bool) & live[:, None]
            success |= ev.success & live
            done |= ev.done
        env.close()
        return goal.mean(), touched.any(1).mean(), touched.all(1).mean(), success.mean()
    goals, touch, both, success = play(relay().policy)
    assert touch == 1.0 and goals >= 0.5 and both >= 0.25 and success >= 0.1, (goals, touch, both, success)
    assert play(lambda o: np.zeros(o.shape[:-1] + (3,)), n=8)[0] == 0.0


def test_a_bad_scripted_attacker_is_one_clear_error():
    assert list(ATTACKERS) == ["relay"]
    for entry, needle in (("rely", "'rely': unknown scripted attacker; registered: relay"),
                          ({"name": "relay", "speed": 2}, "test.speed=2: must be a number in [0, 1]"),
                          ({"name": "relay", "lead": 1}, "test.lead: not an option of scripted attacker 'relay'")):
        with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
            scripted_attackers(entry, SLICES, "test")
    assert scripted_attackers({"name": "relay", "speed": 0.5}, SLICES, "x")[0] == "relay@0.5"
