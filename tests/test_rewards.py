"""Reward terms on events from the real event pipeline (envs.events.combine) and physics."""
import numpy as np
import pytest

from envs.composer_backend import ComposerVecEnv
from config_error import ConfigError
from envs.config import EnvConfig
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


# --- progress terms on scripted distances ----------------------------------------------------
def distance_episode(ball_goal, ball_dist, touches, goal_at=None, cfg=EnvConfig()):
    """ball_goal: the ball's distance to the goal at steps 0..T; ball_dist: (T+1, 2) each
    attacker's distance to the ball; touches: (T, 2) -> Events per step."""
    touched = np.zeros((1, 2), bool)
    out = []
    for t in range(1, len(ball_goal)):
        d = {"ball_goal_distance_before": np.array([ball_goal[t - 1]]), "ball_goal_distance": np.array([ball_goal[t]]),
             "ball_distance_before": np.array([ball_dist[t - 1]]), "ball_distance": np.array([ball_dist[t]])}
        ev = combine(cfg, np.array([touches[t - 1]], bool), touched, np.array([t == goal_at]), np.array([False]),
                     np.array([False]), np.array([t]), d)
        touched = ev.touched
        out.append(ev)
    return out


def term_values(name, events, **options):
    r = Reward(RewardConfig(terms={name: {"weight": 1.0, **options}}))
    return [float(r(ev)[0, 0]) for ev in events]


BALL_GOAL = [5.0, 4.5, 4.5, 3.0, 3.5, 2.0]
BALL_DIST = [(1.0, 3.0), (0.5, 3.0), (0.0, 2.0), (1.0, 1.0), (2.0, 0.0), (3.0, 0.5)]
TOUCHES = [(0, 0), (1, 0), (0, 0), (0, 1), (0, 0)]


def test_ball_progress_pays_metres_gained_and_its_gate_waits_for_every_touch():
    events = distance_episode(BALL_GOAL, BALL_DIST, TOUCHES)
    assert term_values("ball_progress", events) == pytest.approx([0.5, 0.0, 1.5, -0.5, 1.5])
    # both attackers have touched from step 4 on (the step of the second touch is paid)
    assert term_values("ball_progress", events, gate="all_touched") == pytest.approx([0, 0, 0, -0.5, 1.5])


def test_ball_approach_stops_for_each_attacker_after_its_first_touch():
    events = distance_episode(BALL_GOAL, BALL_DIST, TOUCHES)
    # per step: attacker 0 gains 0.5, 0.5, -1, -1, -1; attacker 1 gains 0, 1, 1, 1, -0.5
    assert term_values("ball_approach", events) == pytest.approx([0.5, 1.5, 0.0, 0.0, -1.5])
    # attacker 0 touches at step 2 (paid), so its steps 3-5 are not; attacker 1 at step 4
    assert term_values("ball_approach", events, gate="until_touched") == pytest.approx([0.5, 1.5, 1.0, 1.0, 0.0])
    assert term_values("ball_approach", events, gate="until_touched", attackers=1) == pytest.approx(
        [0.0, 1.0, 1.0, 1.0, 0.0])


def test_potential_form_sums_to_the_discounted_potential_difference():
    gamma = 0.9
    events = distance_episode(BALL_GOAL, BALL_DIST, TOUCHES)  # truncated: no terminal step
    paid = term_values("ball_progress", events, form="potential", gamma=gamma)
    phi = [-d for d in BALL_GOAL]
    assert paid == pytest.approx([gamma * phi[t + 1] - phi[t] for t in range(5)])
    discounted = sum(gamma ** t * f for t, f in enumerate(paid))
    assert discounted == pytest.approx(gamma ** 5 * phi[5] - phi[0])
    # at a terminal step (a goal) the potential after it is 0, so the sum is -phi(s_0)
    events = distance_episode(BALL_GOAL, BALL_DIST, TOUCHES, goal_at=5)
    paid = term_values("ball_progress", events, form="potential", gamma=gamma)
    assert sum(gamma ** t * f for t, f in enumerate(paid)) == pytest.approx(-phi[0])


def test_solo_goal_fires_only_on_a_goal_before_every_attacker_touched():
    solo = distance_episode(BALL_GOAL[:3], BALL_DIST[:3], TOUCHES[:2], goal_at=2)
    assert term_values("solo_goal", solo) == [0.0, 1.0]
    passed = distance_episode(BALL_GOAL, BALL_DIST, TOUCHES, goal_at=5)
    assert term_values("solo_goal", passed) == [0.0] * 5
    assert passed[-1].success[0]


def test_a_stage_weight_override_keeps_the_terms_options():
    from curriculum.orchestrator import stage_reward
    base = RewardConfig(terms={"ball_progress": {"weight": 1.0, "gate": "all_touched"}})
    assert stage_reward(base, {"ball_progress": 0.5}).terms["ball_progress"] == {"weight": 0.5, "gate": "all_touched"}


def test_each_environment_is_paid_by_its_tasks_reward_over_the_union_of_terms():
    from rewards import TaskRewards
    rewards = TaskRewards([reward(SPARSE), reward({"first_touch": 2.0, "goal_after_all_touched": 5.0})])
    assert rewards.names == ["goal_after_all_touched", "first_touch"]
    # three environments: task 0, task 1, task 1; the first two touch (both attackers), the third scores
    ev = combine(EnvConfig(), np.array([[1, 1], [1, 1], [0, 0]], bool), np.array([[0, 0], [0, 0], [1, 1]], bool),
                 np.array([False, False, True]), np.zeros(3, bool), np.zeros(3, bool), np.ones(3, int),
                 task=[0, 1, 1])
    paid = rewards(ev)
    assert paid.tolist() == [[0.0, 0.0], [0.0, 2.0], [5.0, 0.0]]  # task 0 has no first_touch term
    assert rewards.split(paid[1], 1) == (0.0, 2.0) and rewards.split(paid[2], 1) == (5.0, 0.0)
