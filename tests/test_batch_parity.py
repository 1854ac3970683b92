"""The batch backend reproduces composer: same seed and actions -> same observations,
events and episode ends, for 0, 1 and 2 defenders, across auto-resets."""
from dataclasses import fields, replace

import numpy as np
import pytest

from envs.batch_backend import BatchVecEnv
from envs.composer_backend import ComposerVecEnv
from envs.config import EnvConfig, Region, StartConfig
from envs.events import DISTANCES
from tests.scripted import FORWARD, scripted_env


EVENT_KEYS = ("touch", "first_touch_by", "touched", "goal", "own_goal", "ball_out", "timeout",
              "terminated", "success", "done", "steps")


def compare(cfg, actions, num_envs=2, seed=3):
    c, b = ComposerVecEnv(cfg, num_envs, seed), BatchVecEnv(cfg, num_envs, seed, nthread=2)
    np.testing.assert_allclose(b.reset(), c.reset(), atol=1e-9)
    counts = {k: 0 for k in EVENT_KEYS}
    for t, a in enumerate(actions):
        oc, ec, fc = c.step(a)
        ob, eb, fb = b.step(a)
        np.testing.assert_allclose(ob, oc, atol=1e-7, err_msg=f"step {t}")
        np.testing.assert_allclose(fb, fc, atol=1e-7, err_msg=f"final obs at step {t}")
        live = ~ec.done  # where no episode ended, the final observation is the next one
        np.testing.assert_array_equal(fc[live], oc[live])
        if ec.done.any():  # where one ended, it is not the reset observation
            assert not np.allclose(fc[ec.done], oc[ec.done])
        for k in EVENT_KEYS:
            np.testing.assert_array_equal(getattr(eb, k), getattr(ec, k), err_msg=f"{k} at step {t}")
            counts[k] += int(getattr(ec, k).sum())
        for k in DISTANCES:
            np.testing.assert_allclose(getattr(eb, k), getattr(ec, k), atol=1e-7, err_msg=f"{k} at step {t}")
    return counts


def busy_env3(defenders, **kw):
    """Short episodes near the goal so goals, touches, throw-ins and resets all happen."""
    return EnvConfig(defenders=defenders, time_limit=1.5, start=StartConfig(
        attackers=Region(x=[4.0, 5.5], y=[-3.0, 3.0], heading=[-0.3, 0.3]),
        defenders=Region(x=[5.0, 6.0], y=[-2.5, 2.5], heading=[2.9, 3.3]),
        ball_at_attacker=True, ball_offset=0.8, min_separation=1.3), **kw)


@pytest.mark.parametrize("defenders", [0, 1, 2])
def test_random_actions_match_composer(defenders):
    rng = np.random.default_rng(defenders)
    actions = rng.uniform(-1, 1, (300, 2, 2, 3))
    actions[:, :, :, 0] = np.where(rng.random((300, 2, 2)) < 0.6, -1.0, actions[:, :, :, 0])
    counts = compare(busy_env3(defenders), actions)
    assert counts["done"] >= 4 and counts["touch"] > 0
    assert counts["timeout"] > 0 and counts["terminated"] > 0  # both ways an episode ends
    assert counts["terminated"] + counts["timeout"] == counts["done"]


def test_scripted_goals_and_pinned_defenders_match_composer():
    cfg = busy_env3(2, pin_defenders=True)
    actions = np.tile(np.array(FORWARD), (250, 2, 2, 1))
    counts = compare(cfg, actions)
    assert counts["goal"] + counts["own_goal"] > 0 and counts["done"] >= 4


def test_throw_ins_match_composer():
    # the ball starts over the touchline: thrown in with the env's own random draws
    cfg = scripted_env(ball=(0.0, 4.2), time_limit=0.5)
    actions = np.zeros((60, 3, 2, 3))
    counts = compare(cfg, actions, num_envs=3)
    assert counts["done"] == 9
    cfg = scripted_env(a0=(0.0, 1.6, np.pi / 2), ball=(0.0, 3.0), time_limit=2.0)
    counts = compare(cfg, np.tile(np.array(FORWARD), (160, 2, 2, 1)))
    assert counts["ball_out"] > 0


def test_staggered_starts_end_first_episodes_at_their_offsets_on_both_backends():
    cfg = EnvConfig(defenders=0, time_limit=1.0)  # 10 decisions; idle walkers never score
    offsets = np.array([0, 3, 7])
    ends = []
    for env in (ComposerVecEnv(cfg, 3, 0), BatchVecEnv(cfg, 3, 0, nthread=1)):
        env.reset()
        obs = env.stagger(offsets)
        np.testing.assert_allclose(obs[:, 0, -1], 1 - offsets / 10)  # time_left follows the offset
        first_end = np.full(3, -1)
        for t in range(1, 11):
            _, ev, _ = env.step(np.zeros((3, 2, 3)))
            first_end[(first_end < 0) & ev.done] = t
        ends.append(first_end)
    np.testing.assert_array_equal(ends[0], [10, 7, 3])
    np.testing.assert_array_equal(ends[1], ends[0])


def play_alike(one, other, actions, between=None) -> int:
    """Reset two batch environments and step both with the same actions: equal observations,
    final observations and events throughout (`between(a)` runs before each step). Returns how
    many episodes ended, so a caller can ask that resets happened along the way."""
    np.testing.assert_array_equal(one.reset(), other.reset())
    done = 0
    for t, a in enumerate(actions):
        if between is not None:
            between(a)
        (o1, e1, f1), (o2, e2, f2) = one.step(a), other.step(a)
        np.testing.assert_array_equal(o1, o2, err_msg=f"step {t}")
        np.testing.assert_array_equal(f1, f2, err_msg=f"final obs at step {t}")
        for k in EVENT_KEYS:
            np.testing.assert_array_equal(getattr(e1, k), getattr(e2, k), err_msg=f"{k} at step {t}")
        done += int(e1.done.sum())
    return done

@pytest.mark.parametrize("pinned", [False, True])
def test_environments_of_one_scenario_share_its_compiled_model_and_nothing_else(pinned):
    """A process builds a scenario's model once (a run's training and evaluation environments):
    one built beside another that is stepping plays exactly as one built from a fresh compile."""
    from envs import batch_backend
    cfg = busy_env3(2, pin_defenders=pinned)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (120, 2, 2, 3))
    busy = BatchVecEnv(cfg, 2, seed=5, nthread=1)
    busy.reset()
    for a in actions[:30]:
        busy.step(a)
    second = BatchVecEnv(cfg, 2, seed=3, nthread=1)
    batch_backend._TEMPLATES.clear()
    fresh = BatchVecEnv(cfg, 2, seed=3, nthread=1)
    assert second.model is busy.model and fresh.model is not busy.model  # shared, and not shared
    # the other environment goes on moving between their steps
    assert play_alike(second, fresh, actions, between=lambda a: busy.step(-a)) >= 4


def test_configs_equal_in_the_model_key_share_one_model_and_play_as_on_their_own_compile():
    """batch_backend.model_key leaves out what the MJCF is not built from: a config that differs
    in every other field compiles the same model, and its environment on the template another
    config compiled plays exactly as on a compile of its own. A field added to envs/scene.py's
    build and not to the key fails here."""
    import mujoco

    from envs import batch_backend
    from envs.composer_backend import ComposerScenario
    base = busy_env3(2)
    other = replace(base, name="other", max_defenders=3, success="goal", ball_out="end", time_limit=1.0,
                    history_obs=False, opponents="chase", opponent_speed=0.5,
                    start=replace(base.start, ball_at_attacker=False, min_separation=1.0))
    assert [f.name for f in fields(EnvConfig) if getattr(base, f.name) == getattr(other, f.name)] == [
        "defenders", "pin_defenders", "control_timestep", "physics_timestep", "pitch_size"]
    assert batch_backend.model_key(base) == batch_backend.model_key(other)

    def saved(cfg):
        scene = ComposerScenario(cfg, 0)  # kept: the physics holds it only weakly
        model = scene.physics.model._model
        buf = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
        mujoco.mj_saveModel(model, None, buf)
        return buf
    np.testing.assert_array_equal(saved(base), saved(other))
    for changed in (replace(base, defenders=1), replace(base, pin_defenders=True), replace(base, pitch_size=[10.0, 8.0]),
                    replace(base, control_timestep=0.05), replace(base, physics_timestep=0.0025)):
        assert batch_backend.model_key(changed) != batch_backend.model_key(base)
    batch_backend._TEMPLATES.clear()
    BatchVecEnv(base, 2, seed=0, nthread=1)
    shared = BatchVecEnv(other, 2, seed=3, nthread=1)
    batch_backend._TEMPLATES.clear()
    own = BatchVecEnv(other, 2, seed=3, nthread=1)
    assert own.model is not shared.model
    assert play_alike(shared, own, np.random.default_rng(2).uniform(-1, 1, (60, 2, 2, 3))) >= 4
