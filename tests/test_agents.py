"""Both learners behind the agent seam learn real small problems, save and load exactly,
bootstrap at truncation, and reject bad options with one message."""
import numpy as np
import pytest
import torch

from agents import Transition, agent_config, make_agent
from agents.reinforce import log_probs
from config_error import ConfigError

SMALL = {
    "reinforce": dict(name="reinforce", policy_hidden=[16], value_hidden=[16], policy_lr=3e-3, value_lr=1e-2,
                      policy_optimizer="adam", init_std=0.5),
    "ppo": dict(name="ppo", actor_hidden=[16], critic_hidden=[16], lr=3e-3, rollout_steps=8, epochs=4,
                minibatches=2, init_std=0.5),
}


def step(agent, obs, actions, reward, done, final=None, truncated=None):
    n = len(reward)
    truncated = np.zeros(n, bool) if truncated is None else truncated
    return agent.step(Transition(obs, actions, reward, done & ~truncated, truncated,
                                 obs if final is None else final))


@pytest.mark.parametrize("name", ["reinforce", "ppo"])
def test_learns_a_gaussian_bandit_to_within_0_1_of_the_best_action(name):
    # one-step episodes; reward peaks at action 0.5 for attacker 0 and -0.3 for attacker 1
    target = np.array([0.5, -0.3])
    agent = make_agent({**SMALL[name], "shared_policy": False}, obs_dim=1, num_envs=16, act_dim=1)
    obs = np.ones((16, 2, 1))
    for _ in range(800):
        a = agent.act(obs)
        reward = -((a[..., 0] - target) ** 2).sum(1)  # team reward
        step(agent, obs, a, reward, np.ones(16, bool))
    greedy = agent.policy(obs[:1], greedy=True, rng=np.random.default_rng(0))
    assert np.abs(greedy[0, :, 0] - target).max() < 0.1
    assert -((greedy[0, :, 0] - target) ** 2).sum() > -(target ** 2).sum() + 0.2


@pytest.mark.parametrize("name", ["reinforce", "ppo"])
def test_learns_to_wait_for_a_delayed_reward_in_a_short_control_task(name):
    # 5-step episodes on a line: x += 0.2 a; reward 1 at the end when x > 0.4
    agent = make_agent(SMALL[name], obs_dim=2, num_envs=32, num_attackers=1, act_dim=1, seed=1)
    rates = []
    for _ in range(150):
        x = np.zeros(32)
        for t in range(5):
            obs = np.stack([x, np.full(32, t / 5)], -1)[:, None, :]
            a = agent.act(obs)
            x = x + 0.2 * a[:, 0, 0]
            step(agent, obs, a, (x > 0.4).astype(float) * (t == 4), np.full(32, t == 4))
        rates.append((x > 0.4).mean())
    assert np.mean(rates[:3]) < 0.3 and np.mean(rates[-10:]) > 0.9


def test_log_prob_matches_the_density_of_the_executed_tanh_action():
    mean, std = torch.tensor([[0.3]]), torch.tensor([[0.7]])
    u = torch.tensor([[1.1]])
    a = torch.tanh(u)
    # density of a = tanh(u): p_u(u) / |da/du|
    expected = torch.distributions.Normal(mean, std).log_prob(u) - torch.log(1 - a ** 2)
    assert torch.allclose(log_probs(u, mean, std)[0], expected.sum(-1), atol=1e-5)


def test_ppo_adds_the_discounted_value_of_the_final_observation_at_truncation_only():
    agent = make_agent({**SMALL["ppo"], "normalize_reward": False, "normalize_obs": False}, obs_dim=3,
                       num_envs=3, seed=0)
    obs = np.zeros((3, 2, 3))
    final = np.random.default_rng(0).normal(size=(3, 2, 3))
    a = agent.act(obs)
    agent.step(Transition(obs, a, np.ones(3), np.array([False, True, False]), np.array([True, False, False]),
                          final))
    with torch.no_grad():
        v_final = agent._value(torch.as_tensor(final, dtype=torch.float32)).numpy()
    stored = agent.buf["reward"][0].numpy()
    np.testing.assert_allclose(stored[0], 1 + 0.99 * v_final[0], rtol=1e-5)  # truncated: bootstrapped
    np.testing.assert_allclose(stored[1:], 1.0)  # terminated and running: the reward alone
    assert abs(v_final[0]).max() > 1e-3  # the bootstrap was not zero by accident


def test_the_centralised_critic_sees_the_teammate_and_the_decentralised_one_does_not():
    rng = np.random.default_rng(0)
    obs = torch.as_tensor(rng.normal(size=(4, 2, 5)), dtype=torch.float32)
    moved = obs.clone()
    moved[:, 1] += 1.0  # change only attacker 1's observation
    for central, changes in ((True, True), (False, False)):
        agent = make_agent({**SMALL["ppo"], "centralized_critic": central}, obs_dim=5, num_envs=4)
        with torch.no_grad():
            v0, v1 = agent._value(obs)[:, 0], agent._value(moved)[:, 0]  # attacker 0's value
        assert (not torch.allclose(v0, v1)) == changes


@pytest.mark.parametrize("name,extra", [("reinforce", {}), ("ppo", {}), ("ppo", {"fused": True}),
                                        ("reinforce", {"fused": True, "policy_optimizer": "adam"})])
def test_a_saved_agent_continues_exactly_like_the_original(name, extra):
    def drive(agent, steps, rng):
        out = []
        for t in range(steps):
            obs = rng.normal(size=(4, 2, 3))
            a = agent.act(obs)
            done = rng.random(4) < 0.2
            step(agent, obs, a, rng.normal(size=4), done, truncated=done & (rng.random(4) < 0.5))
            out.append(a)
        return np.stack(out)

    kw = dict(obs_dim=3, num_envs=4, seed=5)
    a, b = make_agent({**SMALL[name], **extra}, **kw), make_agent({**SMALL[name], **extra}, **kw)
    drive(a, 13, np.random.default_rng(1))  # mid-rollout and with episodes half done
    b.load_state_dict(a.state_dict())
    if name == "ppo":  # a checkpoint holding the whole rollout (as before they held its filled steps only)
        whole = {**a.state_dict(), "buf": {k: v.clone() for k, v in a.buf.items()}}
        assert len(a.state_dict()["buf"]["x"]) == a.cursor < len(whole["buf"]["x"])
        c = make_agent({**SMALL[name], **extra}, **kw)
        c.load_state_dict(whole)
        np.testing.assert_array_equal(drive(c, 30, np.random.default_rng(2)), drive(b, 30, np.random.default_rng(2)))
        b.load_state_dict(a.state_dict())
    np.testing.assert_array_equal(drive(a, 30, np.random.default_rng(2)), drive(b, 30, np.random.default_rng(2)))


@pytest.mark.parametrize("name,opts", [("reinforce", ("policy_opt", "value_opt")), ("ppo", ("opt",))])
def test_a_policy_state_has_no_rollout_or_moments_and_plays_as_the_original(name, opts):
    """What a finished run's checkpoint and a pool snapshot keep (curriculum/orchestrator.py _keep_policy)."""
    rng = np.random.default_rng(1)
    kw = dict(obs_dim=3, num_envs=4, seed=5)
    a, b = make_agent(SMALL[name], **kw), make_agent(SMALL[name], **kw)
    for t in range(21):  # past an update (moments) and mid-rollout or mid-episode (buffered steps)
        obs = rng.normal(size=(4, 2, 3))
        step(a, obs, a.act(obs), rng.normal(size=4), rng.random(4) < 0.2)
    full, kept = a.state_dict(), a.policy_state()
    assert all(full[o]["state"] for o in opts) and full["buf"] is not None  # what there was to drop
    assert all(kept[o]["state"] == {} for o in opts) and kept["buf"] is None and not np.any(kept["cursor"])
    b.load_state_dict(kept)
    obs = rng.normal(size=(16, 2, 3))
    for greedy in (True, False):
        np.testing.assert_array_equal(a.policy(obs, greedy=greedy, rng=np.random.default_rng(3)),
                                      b.policy(obs, greedy=greedy, rng=np.random.default_rng(3)))


@pytest.mark.parametrize("name,opt", [("reinforce", "policy_opt"), ("ppo", "opt")])
def test_reset_optimizer_starts_the_stage_with_fresh_optimizer_state(name, opt):
    agent = make_agent(SMALL[name], obs_dim=1, num_envs=16)
    obs = np.ones((16, 2, 1))
    for _ in range(8):
        step(agent, obs, agent.act(obs), np.ones(16), np.ones(16, bool))
    assert getattr(agent, opt).state  # Adam's moments exist after updates
    agent.start_stage(16, 400, reset_optimizer=False)
    assert getattr(agent, opt).state
    agent.start_stage(16, 400, reset_optimizer=True)
    assert not getattr(agent, opt).state


@pytest.mark.parametrize("raw,needle", [
    ({"name": "ppo", "policy_lr": 1e-3}, "agent.policy_lr: not an option of agent 'ppo'; its options: name, "),
    ({"name": "reinforce", "clip_coef": 0.2}, "agent.clip_coef: not an option of agent 'reinforce'"),
    ({"name": "sac"}, "agent.name='sac': allowed ppo, reinforce"),
    ({"name": "ppo", "epochs": 0}, "agent.epochs=0: must be > 0"),
    ({"name": "ppo", "lr": "fast"}, "agent.lr='fast'"),
    ({"name": "ppo", "gae_lambda": 1.5}, "agent.gae_lambda=1.5: must be in [0, 1]"),
    ({"name": "reinforce", "activation": "gelu"}, "agent.activation='gelu': allowed tanh, relu"),
    ({"name": "reinforce", "fused": True}, "agent.fused=true: torch has no fused RMSprop (agent.policy_optimizer=rmsprop"),
])
def test_bad_agent_options_are_one_clear_message(raw, needle):
    with pytest.raises(ConfigError) as e:
        agent_config(raw)
    assert needle in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("orthogonal,biased", [(True, False), (False, True)])
def test_orthogonal_init_gives_reinforce_a_first_policy_with_a_mean_near_zero(orthogonal, biased):
    # the paper's network sizes on the real observation width; torch's default init leaves means
    # of order 0.1 that push the walkers one way before anything is learned
    agent = make_agent(dict(name="reinforce", orthogonal_init=orthogonal), obs_dim=77, num_envs=64, seed=3)
    obs = np.random.default_rng(0).normal(size=(64, 2, 77))
    mean = np.tanh(agent.policy(obs, greedy=True, rng=np.random.default_rng(0)))
    assert (np.abs(mean).max() > 0.05) == biased


def test_ppo_std_holds_with_an_entropy_bonus_when_rewards_ignore_the_actions():
    # the review's probe: random observations and rewards, 16 envs x 128 steps; with the defaults
    # (8 epochs, ent_coef 0, chosen on the task) the std falls 0.600 -> 0.55 in 24 updates: the
    # epochs fit the noise. ent_coef 0.01 with 4 epochs holds it (it learned Env 3 more slowly)
    def stds(**over):
        agent = make_agent({"name": "ppo", **over}, obs_dim=80, num_envs=16)
        rng = np.random.default_rng(0)
        obs, out = rng.standard_normal((16, 2, 80)), []
        while len(out) < 24:
            a = agent.act(obs)
            nxt = rng.standard_normal((16, 2, 80))
            stats = step(agent, obs, a, rng.standard_normal(16), rng.random(16) < 0.01, final=nxt)
            obs = nxt
            if stats:
                out.append(stats["std"])
        return out
    start = make_agent({"name": "ppo"}, obs_dim=80, num_envs=16).cfg.init_std
    held = stds(ent_coef=0.01, epochs=4)
    assert min(held) > start * 0.98, held
    assert stds()[-1] < start * 0.96  # the probe can fail: the defaults' std falls


def test_observation_norm_survives_a_stage_that_adds_defenders():
    from agents.networks import ObsNorm, RunningNorm
    from envs import layout
    from envs.batch_backend import BatchVecEnv
    from envs.config import EnvConfig
    spec = layout.spec(2)
    sl = layout.slices(2)
    # stage 0: no defenders, random play, statistics from 30 steps of 8 environments
    env0 = BatchVecEnv(EnvConfig(defenders=0), 8, seed=0, nthread=1)
    norm, plain = ObsNorm(spec.dim, spec), RunningNorm((spec.dim,))
    obs, rng = env0.reset(), np.random.default_rng(0)
    for _ in range(30):
        norm.update(obs), plain.update(obs)
        obs, _, _ = env0.step(rng.uniform(-1, 1, (8, 2, 3)))
    first = BatchVecEnv(EnvConfig(defenders=2), 8, seed=1, nthread=1).reset()  # stage 1's first step
    slot = np.r_[sl["opponent_0_present"], sl["opponent_0_ego_position"], sl["opponent_0_ego_linear_velocity"]]
    assert np.abs(plain(first)[..., slot]).max() == 10.0  # the old normaliser: at the clip
    x = norm(first)
    assert np.abs(x[..., slot]).max() < 5.0  # the bound: borrowed teammate statistics
    assert (x[..., sl["opponent_0_present"]] == 1.0).all()
    # absent slots normalise to exactly 0, present ones from present rows only
    assert (norm(obs)[..., slot] == 0).all()
    norm.update(first)
    assert norm.count[sl["opponent_0_ego_position"].start] == pytest.approx(16, abs=0.01)


def test_value_norm_clips_around_the_critics_own_outputs_at_act_time():
    # the clip centre must be what the critic output when it acted, in its own units; before,
    # it was the value de-normalised with the old statistics and re-normalised with new ones
    agent = make_agent({**SMALL["ppo"], "value_norm": True, "clip_value": True}, obs_dim=3, num_envs=4)
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((4, 2, 3))
    for _ in range(8 * 3):  # three rollouts: value_norm's statistics move at every update
        a = agent.act(obs)
        x, _, _, value, out = agent.last
        with torch.no_grad():
            np.testing.assert_allclose(out.numpy(), agent._critic_out(x).numpy(), atol=1e-6)
            mean, std = float(agent.value_norm.mean), float(agent.value_norm.std)
            np.testing.assert_allclose(value.numpy(), out.numpy() * std + mean, rtol=1e-5, atol=1e-5)
        step(agent, obs, a, 5.0 + rng.standard_normal(4), np.zeros(4, bool))
    assert agent.value_norm.count > 100 and abs(float(agent.value_norm.mean)) > 0.1
    # in the loss, an unchanged critic sits at the centre: clipped and unclipped terms agree
    v = torch.tensor([0.3, -0.2])
    target = torch.tensor([1.0, 1.0])
    m, s = float(agent.value_norm.mean), float(agent.value_norm.std)
    expected = 0.5 * float((((v - (target - m) / s)) ** 2).mean())
    assert float(agent._value_loss(v, target, v.clone())) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("name", ["reinforce", "ppo"])
def test_values_are_the_critics_mean_over_attackers_in_reward_units_and_change_nothing(name):
    """curriculum=plr scores episodes with agent.values(): asking must not alter training."""
    kw = dict(obs_dim=3, num_envs=4, seed=5)
    a, b = make_agent(SMALL[name], **kw), make_agent(SMALL[name], **kw)
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    for t in range(20):
        obs, other = rng_a.normal(size=(4, 2, 3)), rng_b.normal(size=(4, 2, 3))
        acts = a.act(obs)
        v = a.values(obs)
        assert v.shape == (4,) and np.isfinite(v).all()
        np.testing.assert_array_equal(acts, b.act(other))  # b never asked
        reward, done = rng_a.normal(size=4) * 3, rng_a.random(4) < 0.2
        step(a, obs, acts, reward, done)
        step(b, other, acts, rng_b.normal(size=4) * 3, rng_b.random(4) < 0.2)
    x = a._normalised(obs)
    x = x if torch.is_tensor(x) else torch.from_numpy(x)
    with torch.no_grad():
        if name == "ppo":  # the critic's output undone from reward scaling
            expected = a._value(x).mean(1).double().numpy() * float(a.ret_norm.std)
            assert float(a.ret_norm.std) != 1.0
        else:
            expected = a.value_net(x).squeeze(-1).mean(1).double().numpy()
    np.testing.assert_allclose(a.values(obs), expected, rtol=1e-6)


def test_ppo_min_std_is_a_floor_the_learned_std_cannot_fall_through():
    # the bandit above shrinks PPO's std as it learns; a floor holds it and the samples' spread
    def learn(**over):
        agent = make_agent({**SMALL["ppo"], "squash": "clip", **over}, obs_dim=1, num_envs=16, act_dim=1)
        obs, stats = np.ones((16, 2, 1)), None
        for _ in range(400):
            a = agent.act(obs)
            stats = step(agent, obs, a, -((a[..., 0] - 0.0) ** 2).sum(1), np.ones(16, bool)) or stats
        spread = agent.policy(np.ones((4000, 2, 1)), greedy=False, rng=np.random.default_rng(0)).std()
        return stats["std"], spread
    free, floored = learn(), learn(min_std=0.4)
    assert free[0] < 0.4 and free[1] < 0.4, free
    assert floored[0] >= 0.4 - 1e-6 and 0.35 < floored[1], floored
    with pytest.raises(ConfigError, match="agent.min_std=0.6"):
        make_agent({**SMALL["ppo"], "min_std": 0.6}, obs_dim=1, num_envs=16, act_dim=1)


@pytest.mark.parametrize("name", ["reinforce", "ppo"])
def test_a_learner_learns_only_from_the_environments_marked_valid(name):
    """Environments 2 and 3 are invalid (a mixture's scripted tasks, where the away learner's actions
    are not played): other observations, rewards and episode ends there change nothing it learns."""
    def train(noise, valid):
        agent = make_agent({**SMALL[name], "normalize_obs": False, "episodes_per_update": 4}
                           if name == "reinforce" else {**SMALL[name], "normalize_obs": False},
                           obs_dim=3, num_envs=4, seed=0)
        base, other = np.random.default_rng(7), np.random.default_rng(noise)
        updates = 0
        for t in range(24):
            obs, reward, done = base.normal(size=(4, 2, 3)), base.normal(size=4), np.full(4, t % 6 == 5)
            obs[2:], reward[2:], done[2:] = other.normal(size=(2, 2, 3)), 10 * other.normal(size=2), other.random(2) < 0.3
            a = agent.act(obs)
            stats = agent.step(Transition(obs, a, reward, done, np.zeros(4, bool), obs, valid))
            updates += stats is not None
        return [p.detach().clone() for p in agent.parameters()], updates

    mask = np.array([True, True, False, False])
    (first, n), (second, _) = train(1, mask), train(2, mask)
    assert n >= 2 and all(torch.equal(p, q) for p, q in zip(first, second))
    every, _ = train(1, None)  # learning from all four moves the weights elsewhere
    assert not all(torch.equal(p, q) for p, q in zip(first, every))
    untouched, n = train(1, np.zeros(4, bool))  # nothing valid: no update at all
    fresh = make_agent({**SMALL[name], "normalize_obs": False}, obs_dim=3, num_envs=4, seed=0).parameters()
    assert n == 0 and all(torch.equal(p, q.detach()) for p, q in zip(untouched, fresh))


@pytest.mark.parametrize("name", ["reinforce", "ppo"])
def test_two_updates_side_by_side_equal_each_alone_on_one_thread(name):
    """A self-play run's two learners update on a thread each: the same weights as one after the
    other with one torch thread, and every setting as it was."""
    from agents.base import updates_side_by_side
    cfg = {**SMALL[name], "episodes_per_update": 4} if name == "reinforce" else SMALL[name]

    def due(seed, threads):
        agent = make_agent(cfg, obs_dim=3, num_envs=4, seed=seed)
        agent.update_threads = threads
        rng = np.random.default_rng(seed)
        for t in range(100):
            obs = rng.normal(size=(4, 2, 3))
            update = agent.record(Transition(obs, agent.act(obs), rng.normal(size=4), np.full(4, t % 4 == 3),
                                             np.zeros(4, bool), obs))
            if update is not None:
                return agent, update
        raise AssertionError("no update came due")

    torch.set_num_threads(1)
    alone = [due(s, 1) for s in (1, 2)]
    stats_alone = [u() for _, u in alone]
    pair = [due(s, 2) for s in (1, 2)]
    torch.set_num_threads(2)
    stats = updates_side_by_side([*pair, (None, None)])
    assert stats[2] is None and [s.keys() for s in stats[:2]] == [s.keys() for s in stats_alone]
    for (a, _), (b, _) in zip(alone, pair):
        assert all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters()))
        assert b.update_threads == 2
    assert torch.get_num_threads() == 2
    torch.set_num_threads(1)


@pytest.mark.parametrize("name,extra", [("ppo", {}), ("reinforce", {"policy_optimizer": "adam"})])
def test_a_fused_update_does_not_read_torchs_vector_square_root(monkeypatch, name, extra):
    """agent.fused=true: what the CPU's approximate square roots change (torch.sqrt is MKL's vector
    math) leaves the update alone. torch.sqrt moved by one ulp changes the unfused update's weights
    and stats (curriculum.fingerprint.learning) and not the fused one's."""
    from curriculum.fingerprint import learning
    fused, unfused = learning(name, extra={**extra, "fused": True}), learning(name, extra=extra)
    real = torch._C.TensorBase.sqrt

    def nudged(t, *args, **kwargs):
        out = real(t)
        return torch.nextafter(out, torch.full_like(out, float("inf")))
    monkeypatch.setattr(torch.Tensor, "sqrt", nudged)
    monkeypatch.setattr(torch, "sqrt", nudged)
    monkeypatch.setattr(torch, "_foreach_sqrt", lambda ts: [nudged(t) for t in ts])
    assert learning(name, extra=extra) != unfused
    assert learning(name, extra={**extra, "fused": True}) == fused
