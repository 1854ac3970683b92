"""Reward terms on events from the real event pipeline (envs.events.combine) and physics."""
import numpy as np
import pytest

from envs.composer_backend import ComposerVecEnv
from envs.config import ConfigError, EnvConfig
from envs.events import combine
from rewards import Reward, RewardConfig, TermConfig
from tests.scripted import FORWARD, scripted_env

SHAPED = {"goal_after_all_touched": 10.0, "first_touch": 1.0, "second_touch": 1.0}
SPARSE = {"goal_after_all_touched": 10.0}


def reward(weights):
    return Reward(RewardConfig(terms={k: TermConfig(v) for k, v in weights.items()}))


def episode(raw_steps, cfg=EnvConfig()):
    """raw_steps: (touch0, touch1, goal) per step -> list of Events for one env."""
    touched = np.zeros((1, 2), bool)
    out = []
    for t, (t0, t1, goal) in enumerate(raw_steps, start=1):
        ev = combine(cfg, np.array([[t0, t1]]), touched, np.array([goal]), np.array([False]),
                     np.array([False]), np.array([t]))
        touched = ev.touched
        out.append(ev)
    return out


def cumulative(weights, events):
    r = reward(weights)
    return np.cumsum([r(ev).sum() for ev in events]).tolist()


STEPS = [(1, 0, 0), (1, 0, 0), (0, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1)]


def test_shaped_gives_1_then_2_then_plus_10_after_both_touched():
    assert cumulative(SHAPED, episode(STEPS)) == [1, 1, 1, 2, 2, 12]


def test_sparse_gives_nothing_until_success():
    assert cumulative(SPARSE, episode(STEPS)) == [0, 0, 0, 0, 0, 10]


def test_goal_before_the_second_attacker_touched_earns_no_extrinsic_reward():
    events = episode([(1, 0, 0), (0, 0, 1)])
    assert cumulative(SHAPED, events) == [1, 1]
    assert not events[-1].success[0]


def test_simultaneous_first_touches_earn_both_shaping_terms():
    assert cumulative(SHAPED, episode([(1, 1, 0)])) == [2]


def test_extrinsic_and_shaping_are_split():
    r = reward(SHAPED)
    per_term = np.stack([r(ev)[0] for ev in episode(STEPS)]).sum(0)
    extrinsic, shaping = r.split(per_term)
    assert (extrinsic, shaping) == (10.0, 2.0)


def test_weight_override_changes_the_sum():
    assert cumulative({**SHAPED, "first_touch": 0.5}, episode(STEPS))[-1] == 11.5


def test_first_touch_on_a_scripted_physical_episode():
    env = ComposerVecEnv(scripted_env(), 1, 0)
    env.reset()
    shaped, sparse = reward(SHAPED), reward(SPARSE)
    got = []
    for _ in range(120):
        _, ev, _ = env.step(np.array([[FORWARD, (0, 0, 0)]]))
        got.append((shaped(ev).sum(), sparse(ev).sum(), ev.touch[0, 0]))
        if ev.done[0]:
            break
    got = np.array(got)
    first = int(np.argmax(got[:, 2]))
    assert got[:, 2].any() and got[first, 0] == 1.0
    assert got[:, 0].sum() == 1.0  # only one attacker ever touched
    assert got[:, 1].sum() == 0.0


@pytest.mark.parametrize("terms,needle", [
    ({"fist_touch": TermConfig(1.0)}, "reward.terms.fist_touch: unknown term; known terms: goal,"),
    ({"first_touch": TermConfig("lots")}, "reward.terms.first_touch.weight='lots': must be a finite number"),
    ({}, "reward.terms is empty"),
])
def test_bad_terms_fail_with_one_clear_message(terms, needle):
    with pytest.raises(ConfigError, match=needle):
        Reward(RewardConfig(terms=terms))


def test_a_term_needing_an_event_the_scenario_lacks_is_named():
    with pytest.raises(ConfigError, match="reward.terms.first_touch needs event.*first_touch_by"):
        Reward(RewardConfig(terms={"first_touch": TermConfig(1.0)}), emits=("goal", "touched"))


def test_a_stage_override_sets_and_adds_weights_and_keeps_the_rest():
    from curriculum.orchestrator import stage_reward
    base = RewardConfig(terms={k: {"weight": v} for k, v in SHAPED.items()})
    r = Reward(stage_reward(base, {"first_touch": 0.5, "own_goal": -2.0}))
    assert dict(zip(r.names, r.weights)) == {**SHAPED, "first_touch": 0.5, "own_goal": -2.0}
    with pytest.raises(ConfigError, match="reward.terms.fist: unknown term"):
        Reward(stage_reward(base, {"fist": 1.0}))
