"""The agent seam: what the orchestrator may ask of a learner, and the registry.

The orchestrator owns the curriculum, the rollout and the run directory; an agent
owns when and how it learns. Per control step the orchestrator calls

    actions = agent.act(obs)              # (N, A, D) -> (N, A, act_dim) in [-1, 1]
    stats = agent.step(Transition(...))   # what happened; a dict if it learned, else None
    update = agent.record(Transition(...))  # or: the same, the update (if due) left to run

and around stages `start_stage(...)` / `end_stage()`. `policy(...)` acts for
evaluation and changes nothing. An agent registers itself by name with its own
config schema:

    @register("ppo", PPOConfig)
    class PPO(Agent): ...

so `agent=ppo` in Hydra finds it and a key the schema lacks is one clear error.
"""
from __future__ import annotations

import contextlib
import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Callable, Dict, Optional

import numpy as np
import torch
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from config_error import ConfigError


@dataclass
class Transition:
    """One control step of N environments, as the orchestrator saw it."""
    obs: np.ndarray  # (N, A, D) what the actions were chosen from
    actions: np.ndarray  # (N, A, act_dim) what act() returned
    reward: np.ndarray  # (N,) the team reward of this step (every attacker receives it)
    terminated: np.ndarray  # (N,) bool: ended by the task's rule (goal, own goal, ...)
    truncated: np.ndarray  # (N,) bool: cut by the time limit (the value may be bootstrapped)
    final_obs: np.ndarray  # (N, A, D) the observation after this step, before any reset
    # (N,) bool: the environments whose step the agent learns from (None: all). An environment's
    # episode is valid or not throughout: the away learner acts in every environment of a stage
    # that mixes learned and scripted defenders, and learns only where its actions were played
    valid: Optional[np.ndarray] = None

    @property
    def done(self) -> np.ndarray:
        return self.terminated | self.truncated


class Agent(ABC):
    """A learner for A attackers in N environments."""

    # torch threads for updates: the physics is idle then, so the orchestrator lets an
    # update use every core of the job (sim.nthread); acting stays on sim.torch_threads
    update_threads = 1
    stats_keys: tuple = ()  # what step()/end_stage() return after an update: updates.csv's columns

    def __init__(self, cfg, obs_dim: int, num_envs: int, num_attackers: int, act_dim: int, seed: int):
        self.cfg = cfg

    @contextlib.contextmanager
    def update_context(self):
        """Threads and, with the agent's `bf16` option, bfloat16 autocast for an update."""
        before = torch.get_num_threads()
        torch.set_num_threads(self.update_threads)
        try:
            with torch.autocast("cpu", torch.bfloat16) if self.cfg.bf16 else contextlib.nullcontext():
                yield
        finally:
            torch.set_num_threads(before)

    @abstractmethod
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Training actions for obs (N, A, D); the agent may remember what it needs."""

    @abstractmethod
    def policy(self, obs: np.ndarray, greedy: bool, rng: np.random.Generator) -> np.ndarray:
        """Evaluation actions: no learning state changes, randomness from `rng` only."""

    def step(self, tr: Transition) -> Optional[Dict[str, float]]:
        """Take one step's transitions; learn if the agent decides to (then return its stats)."""
        update = self.record(tr)
        return None if update is None else update()

    @abstractmethod
    def record(self, tr: Transition) -> Optional[Callable[[], Dict[str, float]]]:
        """Take one step's transitions; the update they make due, not yet run (None: none due),
        so two learners' updates can run side by side (updates_side_by_side)."""

    def values(self, obs: np.ndarray) -> Optional[np.ndarray]:
        """The learner's estimate (N,) of the team's return from obs (N, A, D), in the reward's
        own units, averaged over the attackers; changes nothing. For curricula that score tasks
        by the learner's error (curriculum=plr); None: this agent has no value function."""
        return None

    def mid_rollout(self) -> int:
        """Steps recorded towards a fixed-length rollout not yet learned from (0: none, or no
        fixed rollouts). A stopped run goes on to the rollout's end before its checkpoint, which
        then holds no partial rollout (PPO's is over half of its checkpoint's bytes)."""
        return 0

    @abstractmethod
    def start_stage(self, num_envs: int, max_steps: int, reset_optimizer: bool) -> None:
        """Fresh environments begin; weights carry over."""

    @abstractmethod
    def end_stage(self) -> Optional[Dict[str, float]]:
        """The stage ended: learn from what is complete if the agent wants, drop the rest."""

    @abstractmethod
    def parameters(self):
        """Every tensor a NaN check should look at."""

    @abstractmethod
    def state_dict(self) -> dict: ...

    @abstractmethod
    def load_state_dict(self, state: dict) -> None: ...

    def policy_state(self) -> dict:
        """state_dict() without what only training goes on from (an unfinished rollout or episode,
        the optimisers' moments), loadable as it is: a finished run's last checkpoint and a pool
        snapshot play, never train, and travel (results.publish --resumable)."""
        return self.state_dict()

    def finite(self) -> bool:
        return all(bool(np.isfinite(p.detach().float().numpy()).all()) for p in self.parameters())


def without_moments(opt) -> dict:
    """An optimiser's state_dict without its per-parameter state: it loads as a fresh optimiser."""
    return {"state": {}, "param_groups": opt.state_dict()["param_groups"]}


def updates_side_by_side(due: list) -> list:
    """Run the updates `record` made due, [(agent, update or None), ...]; their stats in order.
    Two at once with two threads for updates each (a self-play run's learners on two cores) run
    on a Python thread each with one torch thread apiece: on these two cores that is 1.2-1.3x
    faster than one after the other with two threads each (torch's small matrices scale poorly
    across threads; docs/reference/benchmarks.md). Each update's numbers then are those of one thread."""
    jobs = [(a, u) for a, u in due if u is not None]
    if len(jobs) != 2 or min(a.update_threads for a, _ in jobs) < 2:
        return [None if u is None else u() for _, u in due]
    import threading
    saved = [a.update_threads for a, _ in jobs]
    out, errors = {}, []

    def work(k, update):
        try:
            out[k] = update()
        except BaseException as e:  # raised again below, in the caller's thread
            errors.append(e)
    before = torch.get_num_threads()  # each update sets and restores it: in two threads, restore it here
    for a, _ in jobs:
        a.update_threads = 1
    try:
        threads = [threading.Thread(target=work, args=(k, u)) for k, (_, u) in enumerate(jobs)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        for (a, _), n in zip(jobs, saved):
            a.update_threads = n
        torch.set_num_threads(before)
    if errors:
        raise errors[0]
    results = iter([out[0], out[1]])
    return [None if u is None else next(results) for _, u in due]


AGENTS: Dict[str, tuple] = {}  # name -> (class, config dataclass)
OBS_NORMS = ("slots", "plain")  # the agents' obs_norm option (agents/networks.py: ObsNorm)


def register(name: str, config_cls):
    def wrap(cls):
        AGENTS[name] = (cls, config_cls)
        cls.name = name
        return cls
    return wrap


def agent_config(raw: Dict[str, Any]):
    """The agent's typed config from `agent.*` (a mapping), checked against its schema."""
    raw = dict(raw or {})
    name = raw.get("name", "reinforce")
    if name not in AGENTS:
        raise ConfigError(f"agent.name={name!r}: allowed {', '.join(sorted(AGENTS))}")
    cls, schema = AGENTS[name]
    keys = [f.name for f in dataclasses.fields(schema)]
    for key in raw:
        if key not in keys:
            raise ConfigError(f"agent.{key}: not an option of agent {name!r}; its options: {', '.join(keys)}")
    try:
        cfg = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema), raw))
    except OmegaConfBaseException as e:
        key = getattr(e, "full_key", "") or "?"
        raise ConfigError(f"agent.{key}={raw.get(key.split('.')[0])!r}: {str(e).splitlines()[0]}") from None
    cls.validate(cfg)
    return cfg


def make_agent(raw: Dict[str, Any], obs_dim: int, num_envs: int, num_attackers: int = 2,
               act_dim: int = 3, seed: int = 0, obs_spec=None) -> Agent:
    """obs_spec (envs.layout.spec): which observation columns are flags and defender slots,
    for normalisation that survives a stage change; None normalises every column alike."""
    cfg = raw if dataclasses.is_dataclass(raw) else agent_config(raw)
    cls, _ = AGENTS[cfg.name]
    return cls(cfg, obs_dim, num_envs, num_attackers, act_dim, seed, obs_spec=obs_spec)


def fused_kernel(cfg) -> dict:
    """An optimizer's keyword for the agent's `fused` option. torch's fused Adam and SGD compute
    their square roots exactly rounded; the unfused ones take them from MKL's vector math, which
    depends on approximate instructions that differ between CPUs (docs/reference/run.md)."""
    return {"fused": True} if cfg.fused else {}


def positive(cfg, *keys) -> None:
    for key in keys:
        if not getattr(cfg, key) > 0:
            raise ConfigError(f"agent.{key}={getattr(cfg, key)}: must be > 0")


def one_of(cfg, key: str, allowed) -> None:
    if getattr(cfg, key) not in allowed:
        raise ConfigError(f"agent.{key}={getattr(cfg, key)!r}: allowed {', '.join(allowed)}")
