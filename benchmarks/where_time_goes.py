"""Where a run's time goes, piece by piece, beside the raw ceiling, measured in one invocation.

    python benchmarks/where_time_goes.py [--episodes 400] [--agents reinforce,ppo] [--defenders 0,2] [--selfplay]

For each agent and scenario it runs `python run.py` itself (Env 3, one stage, the default 32
environments, no evaluations) in a subprocess whose methods are wrapped in timers, and prints a
table of each piece's own time (its callees' time excluded) as a share of the run loop:
MuJoCo's physics (`mujoco.batch` rollout and forward), building the stage's environments
(compiling the model), observations, events, scripted defenders, resets, the backend's own
step code, reward terms, each learner's acting, recording and updates (a self-play run's two
updates side by side are one piece, their wall time), metrics rows, checkpoints and the
orchestrator's loop. Beside it: raw `mujoco.batch` stepping of the same model (throughput.py's
ceiling: fresh random attacker controls, a control step's substeps in one call), measured
before and after the run, so run.py's control steps/s read as a share of raw, and "physics
only", the steps/s the run would make if every other piece took no time. A timer costs about a
microsecond a call, a few percent of a run at most.
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# piece -> (module, owner, attribute) wrapped in the child; a learner's pieces get its team's name;
# the physics piece is mujoco.batch's own calls (_TimedBatch in child)
PIECES = {
    "observations": [("envs.batch_backend", "BatchVecEnv", "_observe")],
    "events": [("envs.batch_backend", None, "combine"), ("envs.batch_backend", None, "distances"),
               ("envs.batch_backend", None, "_inside"), ("envs.batch_backend", "BatchVecEnv", "_positions")],
    "scripted defenders": [("opponents.team", "Team", "act"), ("envs.batch_backend", "BatchVecEnv", "_scene")],
    "resets": [("envs.batch_backend", "BatchVecEnv", "_reset_ids"), ("envs.batch_backend", "BatchVecEnv", "_throw_in")],
    "backend step (its own code)": [("envs.batch_backend", "BatchVecEnv", "step")],
    "reward terms": [("rewards", "TaskRewards", "__call__"), ("curriculum.away", "AwayReward", "__call__")],
    "act": [("agents.ppo", "PPO", "act"), ("agents.reinforce", "Reinforce", "act"),
            ("agents.ppo", "PPO", "values"), ("agents.reinforce", "Reinforce", "values")],
    "frozen play": [("agents.ppo", "PPO", "policy"), ("agents.reinforce", "Reinforce", "policy")],
    "record": [("agents.ppo", "PPO", "_record"), ("agents.reinforce", "Reinforce", "record")],
    "update": [("agents.ppo", "PPO", "_update"), ("agents.reinforce", "Reinforce", "_update")],
    # a self-play run's two updates due at once, on a thread each: the wall time of both
    "updates side by side (both teams)": [("curriculum.orchestrator", None, "updates_side_by_side")],
    "rows and logs": [("curriculum.orchestrator", "Orchestrator", "_write_row"),
                      ("curriculum.orchestrator", "Orchestrator", "_curriculum_row"),
                      ("curriculum.orchestrator", "Orchestrator", "_check"), ("curriculum.run_dir", "CsvLog", "write")],
    "checkpoints": [("curriculum.orchestrator", "Orchestrator", "_checkpoint")],
    "orchestrator loop (its own code)": [("curriculum.orchestrator", "Orchestrator", "_run_stage")],
}
LEARNER_PIECES = ("act", "frozen play", "record", "update")


class Timers:
    """Exclusive time per piece: a wrapped call's time less its wrapped callees'."""

    def __init__(self):
        self.own, self.calls, self.stack = defaultdict(float), defaultdict(int), []
        self.active = False  # inside Orchestrator.run only (not the provenance fingerprint before it)

    def timed(self, fn, piece):
        timers = self

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            if not timers.active or threading.current_thread() is not threading.main_thread():
                return fn(*args, **kwargs)  # two updates side by side: their wall time is that piece's
            key = piece
            if piece in LEARNER_PIECES and args:
                key = f"{piece} ({getattr(args[0], '_team', 'attackers')})"
            t0 = time.perf_counter()
            timers.stack.append(0.0)
            try:
                return fn(*args, **kwargs)
            finally:
                dt = time.perf_counter() - t0
                timers.own[key] += dt - timers.stack.pop()
                timers.calls[key] += 1
                if timers.stack:
                    timers.stack[-1] += dt
        return wrapper


def child(out: str, run_args: list) -> None:
    """Wrap the pieces, then run run.py as `python run.py <run_args>` would."""
    import importlib
    import runpy
    timers = Timers()

    class _TimedBatch:
        """mujoco.batch.Batch with its rollout, forward and step timed (other attributes pass through)."""

        def __init__(self, batch):
            object.__setattr__(self, "_batch", batch)
            for name in ("rollout", "forward", "step"):
                object.__setattr__(self, name, timers.timed(getattr(batch, name), "physics (mujoco.batch)"))

        def __getattr__(self, name):
            return getattr(self._batch, name)

        def __setattr__(self, name, value):
            setattr(self._batch, name, value)

    for piece, targets in PIECES.items():
        for module, owner, attr in targets:
            mod = importlib.import_module(module)
            holder = mod if owner is None else getattr(mod, owner)
            setattr(holder, attr, timers.timed(getattr(holder, attr), piece))
    from envs.batch_backend import BatchVecEnv
    from curriculum.away import AwayTeam
    make = BatchVecEnv.__init__

    def init(self, *args, **kwargs):
        make(self, *args, **kwargs)
        self.batch = _TimedBatch(self.batch)
    BatchVecEnv.__init__ = timers.timed(init, "building environments")
    make_team = AwayTeam.__init__

    def team(self, *args, **kwargs):
        make_team(self, *args, **kwargs)
        self.agent._team = "defenders"
    AwayTeam.__init__ = team
    from curriculum.orchestrator import Orchestrator
    loop = {"seconds": 0.0}
    run = Orchestrator.run

    def whole(self):
        t0, timers.active = time.perf_counter(), True
        try:
            return run(self)
        finally:
            loop["seconds"] += time.perf_counter() - t0
            timers.active = False
    Orchestrator.run = whole
    sys.argv = [str(ROOT / "run.py"), *run_args]
    try:
        runpy.run_path(str(ROOT / "run.py"), run_name="__main__")
    except SystemExit as e:
        if e.code not in (0, None):
            raise
    Path(out).write_text(json.dumps({"own": timers.own, "calls": timers.calls, "loop": loop["seconds"]}))


def measure(agent: str, defenders: int, episodes: int, selfplay: bool, n: int, threads: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        run_args = ["env=env3", "curriculum=single", f"agent={agent}",
                    f"+curriculum.stages.train.env.defenders={defenders}",
                    f"curriculum.stages.train.episodes={episodes}", f"sim.num_envs={n}", f"sim.nthread={threads}",
                    "progress=false", "eval.every=0", f"hydra.run.dir={tmp}/run",
                    *(["env.opponents=learn"] if selfplay else [])]
        t0 = time.perf_counter()
        subprocess.run([sys.executable, __file__, "--child", f"{tmp}/timers.json", "--", *run_args],
                       cwd=ROOT, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        out = json.loads(Path(f"{tmp}/timers.json").read_text())
        out["summary"] = json.loads((Path(tmp) / "run" / "summary.json").read_text())
        out["process"] = wall
    return out


def table(name: str, m: dict, raw: float) -> None:
    own, loop = m["own"], m["loop"]
    steps = m["summary"]["env_steps"]
    rate = steps / loop
    physics = own.get("physics (mujoco.batch)", 0.0)
    print(f"\n{name}: run.py {rate:.0f} control steps/s in its loop ({100 * rate / raw:.0f}% of raw {raw:.0f}); "
          f"physics only {steps / physics:.0f} steps/s; loop {loop:.1f} s of a {m['process']:.1f} s process "
          f"(outside it: imports, composing the config, the provenance fingerprint)")
    print("| piece | seconds | share of the loop | ms per control step | calls |")
    print("| --- | --- | --- | --- | --- |")
    count = m["calls"]["backend step (its own code)"]  # control steps of the batch (N environments each)
    for key, seconds in sorted(own.items(), key=lambda kv: -kv[1]):
        print(f"| {key} | {seconds:.2f} | {100 * seconds / loop:.1f}% | {1000 * seconds / count:.3f} | "
              f"{m['calls'][key]} |")
    rest = loop - sum(own.values())
    print(f"| the run loop outside every wrapped piece | {rest:.2f} | {100 * rest / loop:.1f}% | "
          f"{1000 * rest / count:.3f} | |")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=400, help="training episodes per run.py run")
    p.add_argument("--agents", default="reinforce,ppo")
    p.add_argument("--defenders", default="0,2")
    p.add_argument("--selfplay", action="store_true", help="2v2: also each agent with learned defenders")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--seconds", type=float, default=3.0, help="each raw measurement")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args, rest = p.parse_known_args()
    if args.child:
        return child(args.child, [a for a in rest if a != "--"])
    import torch
    from envs.config import EnvConfig
    from throughput import raw_rate
    torch.set_num_threads(1)
    for d in (int(x) for x in args.defenders.split(",")):
        for agent in args.agents.split(","):
            for selfplay in [False] + ([True] if args.selfplay and d == 2 else []):
                cfg = EnvConfig(defenders=d)
                before = raw_rate(cfg, args.envs, args.threads, args.seconds)
                m = measure(agent, d, args.episodes, selfplay, args.envs, args.threads)
                raw = (before + raw_rate(cfg, args.envs, args.threads, args.seconds)) / 2
                table(f"2v{d} {agent}{' self-play' if selfplay else ''}", m, raw)
                sys.stdout.flush()


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
