"""The away learner: a second agent from the agent registry that plays every defender whose
opponent is `learn`, from the defenders' own observations (envs/layout.py, away_pieces).

    python run.py env=env4 opponent=learn                     # both teams learn, with the attackers agent
    python run.py env=env4 opponent=learn agent=ppo +opponent.agent.lr=1e-4 opponent.schedule=alternate

`opponent.agent` is the away team's agent config: keys set there (added with Hydra's `+`) override
the attackers' own (`agent`), so by default both sides learn with the same settings; naming
another agent (`+opponent.agent.name=reinforce`) starts from that agent's own defaults instead. Its reward is
zero-sum by default: each step, minus the attackers' extrinsic reward (a counted goal is -10 for
the defenders), so shaping the attackers never pays the defenders; or reward terms of its own
(rewards/terms.py, computed from the same events: `opponent.reward={terms: {goal: {weight: -10},
ball_out: {weight: 1}}}`).

Schedules: `simultaneous`, both teams learn every step; `alternate`, one team learns for
`team_change` training episodes while the other plays its current policy frozen (sampled, no
learning), then they swap (Unity ML-Agents' self-play, one team at a time); the attackers learn first.
With `latest_ratio` < 1 the frozen team plays, per episode and environment, a past snapshot of
itself instead (curriculum/pool.py: snapshot_every, window, sampler uniform | pfsp).

Every episode with learned defenders is also an Elo game (curriculum/ratings.py); metrics.csv's
`attackers` and `opponent` name who played it (the learner, "attackers" / "defenders", or a
snapshot, "defenders#3"), as the policy playing when the episode ended. In a stage that mixes
learned and scripted tasks it acts everywhere and learns and rates only where it played
(Transition.valid).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import numpy as np

from agents import AGENTS, Transition, agent_config, make_agent
from config_error import ConfigError
from curriculum.run_dir import RunDirError
from curriculum.pool import POOL_SAMPLERS, TEAMS, Pool, player_id, pool_sampler
from curriculum.ratings import Elo
from envs import layout
from rewards import Reward, RewardConfig

SCHEDULES = ("simultaneous", "alternate")
REWARDS = ("zero_sum",)


@dataclass
class OpponentConfig:
    # the away team's agent: keys over the attackers' agent config ({}: the same learner)
    agent: Dict[str, Any] = field(default_factory=dict)
    reward: Any = "zero_sum"  # zero_sum: minus the attackers' extrinsic reward, every step; or {terms: {...}}
    schedule: str = "simultaneous"  # simultaneous | alternate
    team_change: int = 1000  # alternate: training episodes before the learning team swaps
    latest_ratio: float = 1.0  # alternate: the frozen team plays its latest policy with this probability, else a snapshot
    snapshot_every: int = 10  # the learning team's updates between snapshots (latest_ratio < 1)
    window: int = 10  # snapshots kept per team (<run>/pool/)
    sampler: Any = "uniform"  # which snapshot: uniform | pfsp ({name: pfsp, weighting: squared, floor: 0.0, games: 128})
    elo_k: float = 16.0  # the Elo step (ratings.csv)
    # fixed attackers every evaluation plays the defender learner against: finished runs' directories
    # (a path, or {name: ..., run: path}); eval.csv's defended_<name> is the defenders' win rate
    anchors: List[Any] = field(default_factory=list)
    saved: Optional[str] = None  # the finished self-play run whose defenders play tasks of opponent `saved`


def away_agent_keys(attackers: Dict[str, Any], away: Dict[str, Any]) -> Dict[str, Any]:
    """The away learner's agent keys: its own over the attackers' when it is the same kind of
    learner (no name, or theirs), else its own alone."""
    attackers, away = dict(attackers or {}), dict(away or {})
    same = away.get("name", attackers.get("name")) == attackers.get("name")
    return {**attackers, **away} if same else away


def away_agent_config(attackers: Dict[str, Any], away: Dict[str, Any]):
    """The away learner's typed agent config (ConfigError names a bad key as opponent.agent.*)."""
    try:
        return agent_config(away_agent_keys(attackers, away))
    except ConfigError as e:
        raise ConfigError(str(e).replace("agent.", "opponent.agent.", 1)) from None


def validate_opponent(cfg: OpponentConfig) -> None:
    if cfg.schedule not in SCHEDULES:
        raise ConfigError(f"opponent.schedule={cfg.schedule!r}: allowed {', '.join(SCHEDULES)}")
    AwayReward(cfg.reward)
    if isinstance(cfg.team_change, bool) or not isinstance(cfg.team_change, int) or cfg.team_change < 1:
        raise ConfigError(f"opponent.team_change={cfg.team_change!r}: must be a whole number of episodes >= 1")
    if not isinstance(cfg.latest_ratio, (int, float)) or isinstance(cfg.latest_ratio, bool) \
            or not 0 <= cfg.latest_ratio <= 1:
        raise ConfigError(f"opponent.latest_ratio={cfg.latest_ratio!r}: must be a probability in [0, 1]")
    if cfg.latest_ratio < 1 and cfg.schedule != "alternate":
        raise ConfigError(f"opponent.latest_ratio={cfg.latest_ratio}: snapshots play only for a frozen team; "
                          "set opponent.schedule=alternate (or latest_ratio 1)")
    for key in ("snapshot_every", "window"):
        value = getattr(cfg, key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ConfigError(f"opponent.{key}={value!r}: must be a whole number >= 1")
    if isinstance(cfg.elo_k, bool) or not isinstance(cfg.elo_k, (int, float)) or not cfg.elo_k > 0:
        raise ConfigError(f"opponent.elo_k={cfg.elo_k!r}: must be a number > 0")
    pool_sampler(cfg.sampler)
    name = (cfg.agent or {}).get("name")
    if name is not None and name not in AGENTS:
        raise ConfigError(f"opponent.agent.name={name!r}: allowed {', '.join(sorted(AGENTS))}")


class AwayReward:
    """The defenders' reward each step: zero_sum (minus the attackers' extrinsic reward), or
    weighted reward terms of their own from the same events ({terms: {<term>: {weight: w}}})."""

    def __init__(self, spec):
        self.terms = None
        if hasattr(spec, "items"):
            spec = dict(spec.items())
            unknown = sorted(set(spec) - {"terms"})
            if unknown or not spec.get("terms"):
                raise ConfigError(f"opponent.reward: {'unknown key ' + unknown[0] if unknown else 'no terms'}; "
                                  "give zero_sum or {terms: {<term>: {weight: w}, ...}}")
            terms = {k: dict(v.items()) if hasattr(v, "items") else v for k, v in spec["terms"].items()}
            try:
                self.terms = Reward(RewardConfig(name="away", terms=terms))
            except ConfigError as e:
                raise ConfigError(str(e).replace("reward.terms", "opponent.reward.terms", 1)) from None
        elif spec not in REWARDS:
            raise ConfigError(f"opponent.reward={spec!r}: allowed {', '.join(REWARDS)}, or {{terms: {{...}}}}")

    def __call__(self, extrinsic: np.ndarray, ev) -> np.ndarray:
        """(N,) the defenders' step reward from the attackers' extrinsic reward and the step's events."""
        return -extrinsic if self.terms is None else self.terms(ev).sum(1)


def anchor_attackers(cfg: OpponentConfig, attacker_layout: dict, slices: dict) -> list:
    """(name, agent) per opponent.anchors entry: a finished run's attackers, whose observations
    must be laid out as this run's, or scripted attackers (opponents/attackers.py) playing from
    this run's observation `slices`. ConfigError or RunDirError names a bad entry."""
    from curriculum.checkpoint import layout_of
    from curriculum.evaluation import saved_policy
    from opponents.attackers import scripted_attackers
    out = []
    for k, entry in enumerate(cfg.anchors or []):
        where = f"opponent.anchors[{k}]"
        entry = dict(entry.items()) if hasattr(entry, "items") else {"run": entry}
        unknown = sorted(set(entry) - {"name", "run", "scripted"})
        if unknown or ("run" in entry) == ("scripted" in entry):
            raise ConfigError(f"{where}: {'unknown key ' + unknown[0] if unknown else 'give run or scripted'}; "
                              "an anchor is a run directory, {name: ..., run: <run directory>} or "
                              "{name: ..., scripted: relay} (or scripted: {name: relay, speed: 0.5})")
        if "scripted" in entry:
            label, agent = scripted_attackers(entry["scripted"], slices, f"{where}.scripted")
        else:
            try:
                saved, _, agent = saved_policy(Path(str(entry["run"])), defenders=0, opponents="still")
            except (ConfigError, RunDirError) as e:
                raise type(e)(f"{where}: {e}") from None
            theirs = layout_of(saved.env.max_defenders, saved.env.history_obs)
            if theirs != attacker_layout:
                raise ConfigError(f"{where}: {entry['run']}'s attackers observe layout {theirs}, and this run's is "
                                  f"{attacker_layout}; an anchor needs the same env.max_defenders and env.history_obs")
            label = Path(str(entry["run"])).name
        name = str(entry.get("name") or label)
        if name in [n for n, _ in out]:
            raise ConfigError(f"{where}: a second anchor named {name!r}; give it another `name`")
        out.append((name, agent))
    return out


def saved_team(cfg: OpponentConfig, defenders: int, history: bool):
    """The defenders of opponent.saved for stages of `defenders` saved defenders: its away agent.
    ConfigError or RunDirError names what does not fit."""
    from curriculum.evaluation import saved_defenders
    if cfg.saved is None:
        raise ConfigError("env.opponents saved plays a finished self-play run's defenders: give opponent.saved=<run dir>")
    try:
        theirs, count, agent = saved_defenders(Path(str(cfg.saved)))
    except (ConfigError, RunDirError) as e:
        raise type(e)(f"opponent.saved: {e}") from None
    if theirs.env.history_obs != history:
        raise ConfigError(f"opponent.saved: {cfg.saved}'s defenders observe with history_obs {theirs.env.history_obs}, "
                          f"and this run's have {history}; give a run with the same env.history_obs")
    if count != defenders and not getattr(agent.cfg, "shared_policy", False):
        raise ConfigError(f"opponent.saved: {cfg.saved}'s away learner played {count} defenders with a network "
                          f"each, and the stages give it {defenders}")
    return agent


class AwayTeam:
    """The away learner in one run: acts for the learned defenders, takes their transitions, keeps
    the schedule (which team learns now), the pools the frozen team plays from, and the ratings."""

    def __init__(self, cfg: OpponentConfig, attacker_agent: Dict[str, Any], defenders: int, num_envs: int,
                 history: bool, seed: int, threads: int, attackers=None, make_attacker: Optional[Callable] = None,
                 run_dir: Optional[Path] = None, attacker_layout: Optional[dict] = None):
        self.cfg = cfg
        spec = layout.away_spec(history)
        config = away_agent_config(attacker_agent, cfg.agent)
        make = lambda: make_agent(config, spec.dim, num_envs, num_attackers=defenders, seed=seed, obs_spec=spec)
        self.agent = make()
        self.agent.update_threads = threads
        self.live = {"attackers": attackers, "defenders": self.agent}
        self.rng = np.random.default_rng([seed, 41])  # a frozen team's sampled actions
        self.state = {"learning": "attackers" if cfg.schedule == "alternate" else "both", "since": 0,
                      "updates": {t: 0 for t in TEAMS}}
        self.elo = Elo(cfg.elo_k)
        # the pools: only when a frozen team may play a snapshot
        self.pooled = cfg.latest_ratio < 1
        self.sampler, self.sampler_options = pool_sampler(cfg.sampler)
        games = self.sampler_options.get("games", 128)
        self.layouts = {"attackers": attacker_layout, "defenders": {"dim": spec.dim, "history_obs": bool(history)}}
        self.pools = {} if not self.pooled else {
            "attackers": Pool("attackers", run_dir, cfg.window, games, make_attacker),
            "defenders": Pool("defenders", run_dir, cfg.window, games, make)}
        self.who = np.zeros(num_envs, int)  # per environment: the frozen team's policy this episode (0: latest)
        self.draw_rng = np.random.default_rng([seed, 43])

    # --- the schedule -----------------------------------------------------------
    def learns(self, team: str) -> bool:
        """Does `team` ("attackers" or "defenders") learn now?"""
        return self.state["learning"] in ("both", team)

    def frozen(self) -> Optional[str]:
        """The team that plays without learning now (None: both learn)."""
        return {"attackers": "defenders", "defenders": "attackers"}.get(self.state["learning"])

    def episodes_done(self, count: int) -> Optional[str]:
        """count training episodes ended; under `alternate`, the team that learns from now on
        when it swaps (else None). Running episodes go on against the newly frozen team's latest."""
        if self.cfg.schedule != "alternate" or count == 0:
            return None
        self.state["since"] += count
        if self.state["since"] < self.cfg.team_change:
            return None
        self.state["since"] = 0
        self.state["learning"] = "defenders" if self.state["learning"] == "attackers" else "attackers"
        self.who[:] = 0
        return self.state["learning"]

    def updated(self, team: str) -> None:
        """team's learner updated: every snapshot_every updates it joins its pool."""
        self.state["updates"][team] += 1
        if self.pooled and self.state["updates"][team] % self.cfg.snapshot_every == 0:
            k = self.pools[team].snapshot(self.live[team], self.layouts[team])
            self.elo.copy(team, player_id(team, k))
            for gone in set(self.elo.ratings) - self._players():
                self.elo.drop(gone)

    def _players(self) -> set:
        return {*TEAMS, *(player_id(t, k) for t, p in self.pools.items() for k in p.ids)}

    # --- who plays each episode ---------------------------------------------------
    def start_stage(self, num_envs: int) -> None:
        self.who = np.zeros(num_envs, int)
        for i in range(num_envs):
            self._draw(i)

    def _draw(self, i: int) -> None:
        """Env i's next episode: the frozen team's latest, or (1 - latest_ratio) a snapshot."""
        team = self.frozen()
        self.who[i] = 0
        if not self.pooled or team is None or not self.pools[team].ids:
            return
        if self.draw_rng.random() < self.cfg.latest_ratio:
            return
        pool = self.pools[team]
        p = POOL_SAMPLERS[self.sampler][0](pool.win_rates(), **{k: v for k, v in self.sampler_options.items()
                                                               if k != "games"})
        self.who[i] = pool.ids[int(self.draw_rng.choice(len(pool.ids), p=p))]

    def playing(self, i: int) -> tuple:
        """(attackers, defenders): the player ids of env i's episode."""
        team, k = self.frozen(), int(self.who[i])
        return tuple(player_id(t, k if t == team else 0) for t in TEAMS)

    def episode_ended(self, i: int, attackers_won: bool, learned: bool = True) -> None:
        """Env i's episode ended: a rated game and a result for the snapshot it was played
        against (only if its defenders were learned, not a mixture's scripted task), and the
        next episode's draw."""
        if learned:
            attacker, defender = self.playing(i)
            self.elo.game(attacker, defender, attackers_won)
            team = self.frozen()
            if self.pooled and team is not None and self.who[i]:
                self.pools[team].record(int(self.who[i]), attackers_won == (team == "defenders"))
        self._draw(i)

    def ratings_row(self) -> dict:
        """eval.csv's rating_attackers and rating_defenders (the learners')."""
        return {f"rating_{t}": round(self.elo.rating(t), 3) for t in TEAMS}

    def prune(self) -> None:
        """A checkpoint was written: snapshot files it does not name can go."""
        for pool in self.pools.values():
            pool.prune()

    # --- acting and learning -------------------------------------------------------
    def play(self, team: str, obs: np.ndarray) -> np.ndarray:
        """The frozen team's actions: each environment's policy this episode, sampled, no learning."""
        live = self.live[team]
        if not self.who.any():  # every environment on the latest: one batch
            return live.policy(obs, greedy=False, rng=self.rng)
        out = None
        for k in np.unique(self.who):
            rows = np.flatnonzero(self.who == k)
            player = live if k == 0 else self.pools[team].players[int(k)]
            a = player.policy(obs[rows], greedy=False, rng=self.rng)
            if out is None:
                out = np.zeros((len(obs),) + a.shape[1:], a.dtype)
            out[rows] = a
        return out

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.learns("defenders"):
            return self.agent.act(obs)
        return self.play("defenders", obs)

    def record(self, obs, actions, reward, ev, final_obs, valid=None):
        """The defenders' step (reward (N,): theirs); the away learner's update it made due, not
        yet run (agents.base: Agent.record), or None. valid (N,) bool: the environments whose
        defenders it played (None: all)."""
        if not self.learns("defenders"):
            return None
        return self.agent.record(Transition(obs, actions, reward, ev.terminated, ev.timeout, final_obs, valid))


    def state_dict(self) -> dict:
        return {"agent": self.agent.state_dict(), "schedule": {**self.state, "updates": dict(self.state["updates"])},
                "rng": self.rng.bit_generator.state, "elo": self.elo.state_dict(), "who": self.who.copy(),
                "draw_rng": self.draw_rng.bit_generator.state,
                "pools": {t: p.state_dict() for t, p in self.pools.items()}}

    def load_state_dict(self, s: dict) -> None:
        self.agent.load_state_dict(s["agent"])
        self.state = {"updates": {t: 0 for t in TEAMS}, **s["schedule"]}
        self.rng.bit_generator.state = s["rng"]
        if "elo" in s:  # checkpoints from before ratings and pools
            self.elo.load_state_dict(s["elo"])
            self.who = np.array(s["who"], int)
            self.draw_rng.bit_generator.state = s["draw_rng"]
            for t, pool in self.pools.items():
                pool.load_state_dict(s["pools"][t], self.layouts[t])
