"""adapters/pettingzoo.py: PettingZoo's own API and seed tests, and its termination/truncation."""
import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from config_error import ConfigError
from adapters.pettingzoo import parallel_env
from tests.scripted import FORWARD


def fixed(x, y, h=0.0):
    return {"x": [x, x], "y": [y, y], "heading": [h, h]}


def test_pettingzoos_parallel_api_test_passes():
    parallel_api_test(parallel_env(env="env3", defenders=1, time_limit=1.0), num_cycles=100)


def test_pettingzoos_seed_test_passes_and_seeds_decide_the_start():
    parallel_seed_test(lambda: parallel_env(env="env3", defenders=2, time_limit=1.0), num_cycles=50)
    env = parallel_env(env="env3", defenders=2)
    a, b, c = (env.reset(seed=s)[0]["attacker_0"] for s in (1, 1, 2))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_a_time_limit_truncates_and_a_goal_terminates_with_the_team_reward():
    env = parallel_env(env="env3", defenders=0, time_limit=0.8)  # 8 decisions of 0.1 s
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, rewards, term, trunc, _ = env.step({a: np.zeros(3) for a in env.agents})
        steps += 1
    assert steps == 8 and all(trunc.values()) and not any(term.values())
    # attacker 0 pushes the ball into the goal alone: terminated, +1 first touch and no +10
    env = parallel_env(env="env1", reward="shaped", success="goal_after_all_touched", time_limit=5.0, start={
        "attackers": fixed(4.6, 0.0), "second_attacker": fixed(-4.0, 3.0), "ball": fixed(6.0, 0.0),
        "ball_at_attacker": False})
    env.reset(seed=0)
    total = 0.0
    while env.agents:
        _, rewards, term, trunc, infos = env.step({"attacker_0": np.array(FORWARD), "attacker_1": np.zeros(3)})
        assert rewards["attacker_0"] == rewards["attacker_1"]
        total += rewards["attacker_0"]
    assert all(term.values()) and not any(trunc.values()) and infos["attacker_0"]["goal"]
    assert total == 1.0 and not infos["attacker_0"]["success"]


def test_bad_arguments_are_clear_errors():
    with pytest.raises(ConfigError, match="env='env9': no such preset; known: env1, env2, env3"):
        parallel_env(env="env9")
    with pytest.raises(ConfigError, match="env.defenders=3"):
        parallel_env(defenders=3)
    with pytest.raises(ConfigError, match="env.goalies: the scenario has no option .goalies."):
        parallel_env(goalies=1)


def test_scripted_defenders_play_inside_the_pettingzoo_env_and_its_api_and_seed_tests_pass():
    parallel_api_test(parallel_env(env="env4", time_limit=1.0), num_cycles=60)
    noisy = [{"name": "keeper"}, {"name": "chase", "noise": 0.3}]
    parallel_seed_test(lambda: parallel_env(env="env4", opponents=noisy, time_limit=1.0), num_cycles=30)
    env = parallel_env(env="env4", time_limit=1.0)
    env.reset(seed=3)
    start = env.scenario.scene().defenders.copy()
    while env.agents:
        env.step({a: np.zeros(3) for a in env.agents})
    moved = np.linalg.norm(env.scenario.scene().defenders - start, axis=-1)
    assert (moved > 0.3).all(), moved  # both defenders moved while the attackers stood still


def test_with_learned_defenders_all_four_players_are_agents_and_the_api_and_seed_tests_pass():
    parallel_api_test(parallel_env(env="env4", opponents="learn", time_limit=1.0), num_cycles=60)
    parallel_seed_test(lambda: parallel_env(env="env4", opponents="learn", time_limit=1.0), num_cycles=30)
    env = parallel_env(env="env4", opponents="learn", time_limit=1.0)
    obs, _ = env.reset(seed=0)
    assert env.agents == ["attacker_0", "attacker_1", "defender_0", "defender_1"]
    assert obs["defender_0"].shape == env.observation_space("defender_0").shape == (70,)
    assert obs["attacker_0"].shape == (80,)
    # the defenders move as their actions say (the attackers stand still)
    start = env.scenario.scene().defenders.copy()
    while env.agents:
        _, rewards, _, _, _ = env.step({a: (np.array(FORWARD) if a.startswith("defender") else np.zeros(3))
                                        for a in env.agents})
        assert rewards["defender_0"] == rewards["defender_1"]  # one team, one reward
    assert (np.linalg.norm(env.scenario.scene().defenders - start, axis=-1) > 0.3).all()


def test_learned_defenders_are_paid_minus_the_attackers_extrinsic_reward_for_a_goal():
    env = parallel_env(env="env1", reward="env1", opponents="learn", defenders=1, time_limit=5.0, start={
        "attackers": fixed(4.6, 0.0), "second_attacker": fixed(-4.0, 3.0), "ball": fixed(6.0, 0.0),
        "ball_at_attacker": False, "defenders": fixed(-4.0, -3.0)})
    env.reset(seed=0)
    attackers = defenders = 0.0
    while env.agents:
        _, rewards, term, _, infos = env.step({"attacker_0": np.array(FORWARD), "attacker_1": np.zeros(3),
                                               "defender_0": np.zeros(3)})
        attackers, defenders = attackers + rewards["attacker_0"], defenders + rewards["defender_0"]
    assert infos["attacker_0"]["goal"] and attackers > 0 and defenders == -attackers
