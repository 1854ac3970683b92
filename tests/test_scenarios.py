"""Scenarios on the real dm_control soccer (composer backend: the reference)."""
import numpy as np
import pytest

from envs import layout
from envs.composer_backend import ComposerVecEnv
from config_error import ConfigError
from envs.config import EnvConfig, validate_env
from tests.scripted import FORWARD, fixed, scripted_env


def run(cfg, actions_fn, steps, seed=0):
    env = ComposerVecEnv(cfg, 1, seed)
    obs = [env.reset()]
    events = []
    for t in range(steps):
        o, ev, _ = env.step(np.asarray(actions_fn(t), float).reshape(1, 2, 3))
        obs.append(o)
        events.append(ev)
        if ev.done[0]:
            break
    return env, np.concatenate(obs), events


def test_observation_length_is_the_same_for_0_1_2_defenders():
    dims = set()
    for d in (0, 1, 2):
        env = ComposerVecEnv(EnvConfig(defenders=d), 1, 0)
        obs = env.reset()
        dims.add(obs.shape)
        present = [obs[0, 0, layout.slices(2)[f"opponent_{k}_present"]][0] for k in range(2)]
        assert present == [1.0] * d + [0.0] * (2 - d)
    assert dims == {(1, 2, layout.obs_dim(2))}


def test_ball_starts_at_attacker_feet_in_env3():
    cfg = EnvConfig(defenders=2)
    cfg.start.ball_at_attacker = True
    obs = ComposerVecEnv(cfg, 1, 0).reset()
    ego = obs[0, 0, layout.slices(2)["ball_ego_position"]]
    assert ego[0] == pytest.approx(cfg.start.ball_offset, abs=0.05)  # straight ahead
    assert abs(ego[1]) < 0.05


def defender_drift(cfg, action, steps=120):
    env, _, _ = run(cfg, lambda t: [action, (0, 0, 0)], 1)
    ph, task = env.envs[0].physics, env.envs[0].task
    start = np.array([ph.bind(w.root_body).xpos.copy() for w in task.defenders])
    for _ in range(steps):
        env.step(np.array([[action, (0, 0, 0)]]))
    end = np.array([ph.bind(w.root_body).xpos for w in task.defenders])
    return np.abs(end - start)[:, :2].max(axis=1)


def test_defenders_stay_put_when_nothing_touches_them():
    cfg = scripted_env(defenders=2, a0=(-4.0, -3.0, 0.0), ball=(-2.0, 0.0))
    assert defender_drift(cfg, (0, 0, 0)).max() < 1e-3


@pytest.mark.parametrize("pinned", [False, True])
def test_a_pushed_defender_moves_unless_pinned(pinned):
    # attacker 0 drives straight into defender 0; no ball in between
    cfg = scripted_env(defenders=1, a0=(0.0, 0.0, 0.0), ball=(-5.0, 3.0), pin_defenders=pinned)
    cfg.start.defenders = fixed(2.0, 0.0, np.pi)
    drift = defender_drift(cfg, FORWARD, steps=80)[0]
    assert (drift < 1e-6) if pinned else (drift > 0.2)


def test_attacker_driven_at_the_ball_touches_it_and_the_other_does_not():
    _, _, events = run(scripted_env(), lambda t: [FORWARD, (0, 0, 0)], 120)
    touches = np.array([ev.touch[0] for ev in events])
    assert touches[:, 0].any(), "attacker 0 never touched the ball in front of it"
    assert not touches[:, 1].any()
    first = int(np.argmax(touches[:, 0]))
    assert events[first].first_touch_by[0].tolist() == [True, False]
    assert all(ev.touched[0, 0] for ev in events[first:])


@pytest.mark.parametrize("rule,expected", [("goal", True), ("goal_after_all_touched", False)])
def test_ball_in_the_goal_is_a_goal_and_success_follows_the_rule(rule, expected):
    # attacker 0 pushes the ball over the goal line; attacker 1 never touches it
    cfg = scripted_env(a0=(4.6, 0.0, 0.0), ball=(6.0, 0.0), success=rule)
    _, _, events = run(cfg, lambda t: [FORWARD, (0, 0, 0)], 200)
    last = events[-1]
    assert last.done[0] and last.goal[0] and not last.own_goal[0]
    assert last.touched[0].tolist() == [True, False]
    assert last.success[0] == expected
    assert not any(ev.goal[0] for ev in events[:-1])


def test_ball_in_own_goal_is_an_own_goal_and_no_success():
    cfg = scripted_env(a0=(-4.6, 0.0, np.pi), ball=(-6.0, 0.0), success="goal")
    _, _, events = run(cfg, lambda t: [FORWARD, (0, 0, 0)], 200)
    assert events[-1].own_goal[0] and not events[-1].goal[0] and not events[-1].success[0]
    assert events[-1].done[0]


def test_timeout_at_exactly_400_steps():
    cfg = scripted_env(ball=(-6.0, 3.0))
    _, _, events = run(cfg, lambda t: [(0, 0, 0)] * 2, 450)
    assert len(events) == 400
    assert events[-1].timeout[0] and events[-1].done[0]
    assert not any(ev.done[0] for ev in events[:-1])


def test_ball_out_ends_the_episode_when_configured():
    cfg = scripted_env(ball=(0.0, 4.2), ball_out="end")  # field ends at |y| = 3.67
    _, _, events = run(cfg, lambda t: [(0, 0, 0)] * 2, 5)
    assert events[0].ball_out[0] and events[0].done[0] and not events[0].success[0]


def test_ball_pushed_out_is_thrown_in_by_default():
    # attacker 0 faces the touchline (|y| = 3.67) and pushes the ball over it
    cfg = scripted_env(a0=(0.0, 1.6, np.pi / 2), ball=(0.0, 3.0))
    env, _, events = run(cfg, lambda t: [FORWARD, (0, 0, 0)], 200)
    out = [t for t, ev in enumerate(events) if ev.ball_out[0]]
    assert out, "the ball never left the field"
    assert not any(ev.done[0] for ev in events[:out[0] + 1])
    env.step(np.array([[(0, 0, 0), (0, 0, 0)]]))
    ball = env.envs[0].physics.bind(env.envs[0].task.ball.geom).xpos
    assert abs(ball[1]) < 3.67  # thrown back in at the start of the next step


def test_same_seed_same_actions_same_observations_and_events():
    cfg = EnvConfig(defenders=1, time_limit=1.0)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (60, 2, 2, 3))
    runs = []
    for _ in range(2):
        env = ComposerVecEnv(cfg, 2, seed=7)
        obs = [env.reset()]
        evs = []
        for a in actions:
            o, ev, _ = env.step(a)
            obs.append(o)
            evs.append(np.concatenate([ev.touch.ravel(), ev.done, ev.goal]))
        runs.append((np.stack(obs), np.stack(evs)))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    other = ComposerVecEnv(cfg, 2, seed=8).reset()
    assert not np.array_equal(other, runs[0][0][0])


@pytest.mark.parametrize("field,value,needle", [
    ("success", "score", "env.success='score'"),
    ("defenders", 3, "env.defenders=3"),
    ("ball_out", "bounce", "env.ball_out='bounce'"),
    ("control_timestep", 0.026, "multiple"),
])
def test_bad_env_values_name_the_key(field, value, needle):
    cfg = EnvConfig()
    setattr(cfg, field, value)
    with pytest.raises(ConfigError, match=needle.replace("(", r"\(")):
        validate_env(cfg)


def test_history_pieces_follow_touches_and_time_by_hand():
    # attacker 0 rolls into the ball 1.5 m ahead; attacker 1 stays away: own flag, teammate flag, time
    cfg = scripted_env(time_limit=2.0)  # 80 steps of 0.025 s
    sl = layout.slices(2)
    env, obs, events = run(cfg, lambda t: [FORWARD, (0, 0, 0)], 80)
    first = next(t for t, ev in enumerate(events) if ev.touch[0, 0])
    for t, ev in enumerate(events[:-1]):  # obs[t + 1] is the observation after step t
        o = obs[t + 1]
        touched0 = float(t >= first)
        assert o[0, sl["own_touched"]][0] == touched0 and o[1, sl["teammate_touched"]][0] == touched0
        assert o[1, sl["own_touched"]][0] == 0.0 and o[0, sl["teammate_touched"]][0] == 0.0
        assert o[0, sl["time_left"]][0] == pytest.approx(1 - (t + 1) / 80)
    assert obs[0, 0, sl["time_left"]][0] == 1.0 and obs[0, 0, sl["own_touched"]][0] == 0.0
    # off: the first layout, 77 numbers, and the prefix of the observation is unchanged
    cfg_off = scripted_env(time_limit=2.0, history_obs=False)
    _, obs_off, _ = run(cfg_off, lambda t: [FORWARD, (0, 0, 0)], 5)
    assert obs_off.shape[-1] == layout.obs_dim(2, history=False) == 77
    np.testing.assert_array_equal(obs_off, obs[:6, :, :77])


def test_distances_by_hand_at_the_start():
    cfg = scripted_env(ball=(1.5, 0.0), a0=(0.0, 0.0, 0.0), a1=(-4.0, 3.0, 0.0))
    env, _, events = run(cfg, lambda t: [(0, 0, 0)] * 2, 1)
    ev = events[0]
    goal_x = env.envs[0].task.arena.away_goal.mid[0]
    assert ev.ball_goal_distance_before[0] == pytest.approx(goal_x - 1.5, abs=1e-3)
    assert ev.ball_distance_before[0] == pytest.approx([1.5, np.hypot(5.5, 3.0)], abs=1e-3)
    assert ev.ball_goal_distance[0] == pytest.approx(ev.ball_goal_distance_before[0], abs=1e-3)  # nobody moved it


def test_a_goal_is_not_also_a_ball_out():
    # attacker 0 dribbles the ball into the goal from close: goal, and ball_out stays 0 on that step
    cfg = scripted_env(ball=(5.4, 0.0), a0=(4.4, 0.0, 0.0), success="goal")
    _, _, events = run(cfg, lambda t: [FORWARD, (0, 0, 0)], 200)
    assert events[-1].goal[0] and events[-1].done[0]
    assert not any(ev.ball_out[0] for ev in events)
