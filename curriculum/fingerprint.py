"""What this machine computes, hashed: tells which component makes a rerun differ.

Each part is a short, fixed computation whose float results depend on the kernels the library
picked for this CPU, and its SHA-256 (first 16 hex digits):

- `physics/<scenario>`: MuJoCo, through the batch backend: a fixed sequence of actions from a
  fixed start, the final physics state of every environment;
- `episode/<scenario>`: the same rollout's observations and events (envs/: layout, touches, goals);
- `torch/<agent>`: each agent's networks built from a fixed seed, one forward pass on fixed
  inputs and one backward pass of a fixed loss: outputs and gradients;
- `learning/<agent>`: each agent acting on fixed observations and rewards until it has updated
  (its own losses, advantages and optimizer: torch and numpy), the weights and update stats
  after. The forward and backward pass alone missed a difference that parts the rows after the
  first update (a CPU emulator whose square roots and exp/log round differently);
  `learning/<agent>.fused` the same with agent.fused=true (the cross-CPU mode's update), for the
  agents whose default optimizers have a fused kernel.

Two machines (or library versions) that agree on `physics` but not on `torch` make the same
environments and different learners: the rows part where the first update lands. Agreement on
all three with different rows points at the code (compare commits).
"""
from __future__ import annotations

import hashlib
from typing import Dict, Optional

import numpy as np

from config_error import ConfigError

SCENARIOS = {"2v0": 0, "2v2": 2}  # defenders on the pitch (Env 3's layout, slots for 2)
STEPS = 30  # control steps of the rollout: 3 s at 0.1 s, several touches and contacts
ENVS = 2


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def rollout(defenders: int, nthread: int = 1, nudge: bool = False) -> Dict[str, str]:
    """Physics and episode digests of one scenario. `nudge` moves the ball's start by one ulp,
    as a kernel that rounds once differently would (tests: the digests must see it)."""
    from envs import make_vec_env
    from envs.config import EnvConfig, SimConfig
    env = make_vec_env(EnvConfig(defenders=defenders, max_defenders=2), SimConfig(num_envs=ENVS, nthread=nthread),
                       seed=12345)
    rng = np.random.default_rng(2024)
    obs, seen = [env.reset()], []
    if nudge:
        env.qpos[:, env.ball_qpos] = np.nextafter(env.qpos[:, env.ball_qpos], np.inf)
    for _ in range(STEPS):
        o, ev, _ = env.step(rng.uniform(-1, 1, (ENVS, 2, 3)).astype(np.float32))
        obs.append(o)
        seen.append(np.concatenate([ev.touch, ev.touched, np.stack([ev.goal, ev.ball_out, ev.done], 1),
                                    ev.ball_distance], 1).astype(float))
    state = env.state_dict()["state"]
    env.close()
    return {"physics": _digest(state), "episode": _digest(np.stack(obs), np.stack(seen))}


def networks(name: str, nudge: bool = False) -> str:
    """Digest of agent `name`'s networks (every torch module it holds): a forward pass on fixed
    inputs (B, attackers, in) and the gradients of a fixed loss. `nudge` moves one weight by
    one ulp (tests: the digest must see it)."""
    import torch

    from agents import make_agent
    from envs import layout
    spec = layout.spec(2, True)
    agent = make_agent({"name": name}, spec.dim, ENVS, seed=7, obs_spec=spec)
    rng = np.random.default_rng(99)
    arrays = []
    for key, module in sorted(vars(agent).items()):
        if not isinstance(module, torch.nn.Module):
            continue
        first = next(m for m in module.modules() if isinstance(m, torch.nn.Linear))
        if nudge:
            with torch.no_grad():
                first.weight[0, 0] = torch.nextafter(first.weight[0, 0], torch.tensor(float("inf")))
        width = first.in_features
        x = torch.from_numpy(rng.normal(size=(64, 2, width)).astype(np.float32))
        module.zero_grad()
        y = module(x)
        (y.pow(2).mean() + y.sin().sum()).backward()
        arrays += [y.detach().numpy()] + [p.grad.numpy() for p in module.parameters() if p.grad is not None]
    return _digest(*arrays)


# small rollouts, so a few updates happen in LEARN_STEPS steps of ENVS environments
LEARN_CONFIG = {"ppo": {"rollout_steps": 32, "minibatches": 2}, "reinforce": {"episodes_per_update": 4}}
LEARN_STEPS, EPISODE = 64, 16


def learning(name: str, nudge: bool = False, extra: Optional[dict] = None) -> str:
    """Digest of agent `name` learning: it acts on fixed random observations for LEARN_STEPS
    steps of 4 environments (episodes of EPISODE steps, alternately ended by the task and by the
    time limit), rewarded by a fixed function of its actions; then its weights and every
    update's stats. `nudge` moves one weight by one ulp first, `extra` sets agent options (tests)."""
    import torch

    from agents import make_agent
    from agents.base import Transition
    from envs import layout
    spec, envs = layout.spec(2, True), 4
    agent = make_agent({"name": name, **LEARN_CONFIG.get(name, {}), **(extra or {})}, spec.dim, envs, seed=7,
                       obs_spec=spec)
    if nudge:
        with torch.no_grad():
            first = next(iter(agent.parameters()))
            first.view(-1)[0] = torch.nextafter(first.view(-1)[0], torch.tensor(float("inf")))
    agent.start_stage(envs, EPISODE, False)
    rng = np.random.default_rng(5)
    stats = []
    for t in range(LEARN_STEPS):
        obs = rng.normal(size=(envs, 2, spec.dim)).astype(np.float32)
        actions = agent.act(obs)
        reward = (actions[:, 0, 0] - 0.3 * actions[:, 1, 1] + rng.normal(size=envs)).astype(np.float32)
        end = np.full(envs, (t + 1) % EPISODE == 0)
        by_task = (t // EPISODE) % 2 == 0
        out = agent.step(Transition(obs, actions, reward, end & by_task, end & (not by_task),
                                    rng.normal(size=(envs, 2, spec.dim)).astype(np.float32)))
        if out:
            stats.append(np.array([v for _, v in sorted(out.items())], dtype=np.float64))
    if not stats:  # the weights alone would hide the update path: a new agent needs LEARN_CONFIG
        raise RuntimeError(f"fingerprint: agent {name} did not update in {LEARN_STEPS} steps")
    return _digest(*[p.detach().numpy() for p in agent.parameters()], *stats)


def fingerprint(nthread: int = 1) -> Dict[str, str]:
    from agents import AGENTS
    out = {}
    for scenario, defenders in SCENARIOS.items():
        for part, value in rollout(defenders, nthread).items():
            out[f"{part}/{scenario}"] = value
    for name in sorted(AGENTS):
        out[f"torch/{name}"] = networks(name)
        out[f"learning/{name}"] = learning(name)
        try:  # agent.fused=true, the cross-CPU mode's update, where the default optimizers have it
            out[f"learning/{name}.fused"] = learning(name, extra={"fused": True})
        except ConfigError:
            pass
    return out
