"""REINFORCE with a baseline learns simple, real problems."""
import numpy as np
import torch

from agents.reinforce import AgentConfig, Reinforce, tanh_log_prob


def small(**kw):
    return AgentConfig(policy_hidden=[16], value_hidden=[16], policy_lr=3e-3, value_lr=1e-2,
                       policy_optimizer="adam", init_std=0.5, **kw)


def test_learns_a_gaussian_bandit_to_within_0_1_of_the_best_action():
    # one-step episodes; reward peaks at action 0.5 for attacker 0 and -0.3 for attacker 1
    target = np.array([0.5, -0.3])
    agent = Reinforce(small(shared_policy=False), obs_dim=1, num_envs=16, num_attackers=2, act_dim=1, seed=0)
    obs = np.ones((16, 2, 1))
    for _ in range(800):
        a, u = agent.act(obs)
        reward = -((a[..., 0] - target) ** 2).sum(1)  # team reward
        agent.record(obs, u, reward)
        for i in range(16):
            agent.finish(i)
        agent.update()
    greedy, _ = agent.act(obs[:1], greedy=True)
    assert np.abs(greedy[0, :, 0] - target).max() < 0.1
    before = -((np.tanh(0.0) - target) ** 2).sum()
    assert -((greedy[0, :, 0] - target) ** 2).sum() > before + 0.2


def test_learns_to_wait_for_a_delayed_reward_in_a_short_control_task():
    # 5-step episodes on a line: x += 0.2 a; reward 1 at the end when x > 0.6
    agent = Reinforce(small(), obs_dim=2, num_envs=32, num_attackers=1, act_dim=1, seed=1)
    rates = []
    for _ in range(150):
        x = np.zeros(32)
        for t in range(5):
            obs = np.stack([x, np.full(32, t / 5)], -1)[:, None, :]
            a, u = agent.act(obs)
            x = x + 0.2 * a[:, 0, 0]
            agent.record(obs, u, (x > 0.6).astype(float) * (t == 4))
        for i in range(32):
            agent.finish(i)
        agent.update()
        rates.append((x > 0.6).mean())
    assert np.mean(rates[:10]) < 0.3 and np.mean(rates[-10:]) > 0.9


def test_log_prob_matches_the_density_of_the_executed_tanh_action():
    mean, std = torch.tensor([[0.3]]), torch.tensor([[0.7]])
    u = torch.tensor([[1.1]])
    a = torch.tanh(u)
    # density of a = tanh(u): p_u(u) / |da/du|
    expected = torch.distributions.Normal(mean, std).log_prob(u) - torch.log(1 - a ** 2)
    assert torch.allclose(tanh_log_prob(u, mean, std), expected.sum(-1), atol=1e-5)
