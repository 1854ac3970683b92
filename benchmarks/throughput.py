"""Simulation and training throughput, measured side by side in one run.

    python benchmarks/throughput.py [--seconds 3] [--threads 2] [--sizes 1,16,64,256]

Prints, for 2v0, 2v1 and 2v2 at the default decision rate: composer control steps/s
(1 env); the batch backend's control steps/s summed over N environments (observations
and events included); raw mujoco.batch stepping of the same compiled model (the
substeps of a control step in one call, fresh random attacker controls, nothing else) as the ceiling; and training env-steps/s of
each agent as users get it: `python run.py` itself, in a subprocess, with a run
directory in a temporary folder (its env_steps / wall_seconds from summary.json), as a
share of stepping alone at the same N measured just before and after it.

    python benchmarks/throughput.py --sizes 32 --episodes 1200 --agents reinforce,ppo

With --selfplay, 2v2 also runs each agent with learned defenders (env.opponents=learn: both
teams learn, the away learner's acting and updates included) against stepping alone with learned
defenders (their observations computed, fresh random actions for both teams each step). Every
stepping reference draws fresh random actions each step, as a run moves the walkers (a held
action tangles them and flatters the ratio).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from envs.batch_backend import BatchVecEnv  # noqa: E402
from envs.composer_backend import ComposerVecEnv  # noqa: E402
from envs.config import EnvConfig  # noqa: E402


def timed(step, seconds: float, per_call: int) -> float:
    step()  # warm up
    t0, n = time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        step()
        n += per_call
    return n / (time.perf_counter() - t0)


def composer_rate(cfg, seconds):
    env = ComposerVecEnv(cfg, 1, 0)
    env.reset()
    rng = np.random.default_rng(0)
    return timed(lambda: env.step(rng.uniform(-1, 1, (1, 2, 3))), seconds, 1)


def batch_rate(cfg, n, threads, seconds):
    """Stepping alone: fresh random actions each step (learned defenders too, from their own obs)."""
    env = BatchVecEnv(cfg, n, 0, nthread=threads)
    env.reset()
    rng = np.random.default_rng(0)
    if env.learned:
        return timed(lambda: env.step(rng.uniform(-1, 1, (n, 2, 3)), rng.uniform(-1, 1, (n, cfg.defenders, 3))),
                     seconds, n)
    return timed(lambda: env.step(rng.uniform(-1, 1, (n, 2, 3))), seconds, n)


def raw_rate(cfg, n, threads, seconds):
    """The ceiling: mujoco.batch stepping a control step's substeps in one call, the attackers'
    controls set to fresh random actions each control step (as a run moves them), nothing else."""
    env = BatchVecEnv(cfg, n, 0, nthread=threads)
    env.reset()
    rng, substeps = np.random.default_rng(0), cfg.substeps

    def step():
        env.ctrl[:, env.act_idx] = rng.uniform(-1, 1, (n, len(env.act_idx)))
        env.batch.step(nstep=substeps)
    return timed(step, seconds, n)


def training_rate(defenders: int, n: int, threads: int, episodes: int, agent: str, extra=()) -> float:
    """python run.py on one stage of Env 3 with `defenders` (no evaluations: training only);
    control steps/s from its summary."""
    with tempfile.TemporaryDirectory() as tmp:
        args = [sys.executable, str(ROOT / "run.py"), "env=env3", "curriculum=single", f"agent={agent}",
                f"+curriculum.stages.train.env.defenders={defenders}",
                f"curriculum.stages.train.episodes={episodes}", f"sim.num_envs={n}", f"sim.nthread={threads}",
                "progress=false", "eval.every=0", f"hydra.run.dir={tmp}/run", *extra]
        subprocess.run(args, cwd=ROOT, check=True, capture_output=True)
        summary = json.loads((Path(tmp) / "run" / "summary.json").read_text())
    return summary["env_steps"] / summary["wall_seconds"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=3.0, help="measuring time per cell")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--sizes", default="1,16,64,256")
    p.add_argument("--train-envs", type=int, default=32)
    p.add_argument("--episodes", type=int, default=1200, help="training episodes per run.py run")
    p.add_argument("--agents", default="reinforce,ppo")
    p.add_argument("--bf16", action="store_true", help="also measure each agent with agent.bf16=true")
    p.add_argument("--defenders", default="0,1,2")
    p.add_argument("--selfplay", action="store_true", help="2v2: also each agent with learned defenders")
    args = p.parse_args()
    torch.set_num_threads(1)
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"threads={args.threads}, {args.seconds:.0f} s per cell, control_timestep {EnvConfig().control_timestep} s; "
          "control steps/s summed over environments")
    print("| scenario | backend | N | steps/s | x composer | % of ceiling |")
    print("| --- | --- | --- | --- | --- | --- |")
    for d in (int(x) for x in args.defenders.split(",")):
        cfg = EnvConfig(defenders=d)
        name = f"2v{d}"
        comp = composer_rate(cfg, args.seconds)
        print(f"| {name} | composer | 1 | {comp:.0f} | 1.0 | |")
        for n in sizes:
            raw = raw_rate(cfg, n, args.threads, args.seconds)
            bat = batch_rate(cfg, n, args.threads, args.seconds)
            print(f"| {name} | raw mj_step (ceiling) | {n} | {raw:.0f} | {raw / comp:.1f} | 100 |")
            print(f"| {name} | batch + obs + events | {n} | {bat:.0f} | {bat / comp:.1f} | {100 * bat / raw:.0f} |")
        variants = [(bf16, False) for bf16 in ([False, True] if args.bf16 else [False])]
        variants += [(False, True)] if args.selfplay and d == 2 else []
        for agent in args.agents.split(","):
            for bf16, selfplay in variants:
                ref = EnvConfig(defenders=d, opponents="learn") if selfplay else cfg
                before = batch_rate(ref, args.train_envs, args.threads, args.seconds)
                raw_before = raw_rate(cfg, args.train_envs, args.threads, args.seconds)
                tr = training_rate(d, args.train_envs, args.threads, args.episodes, agent,
                                   (["agent.bf16=true"] if bf16 else []) + (["env.opponents=learn"] if selfplay else []))
                alone = (before + batch_rate(ref, args.train_envs, args.threads, args.seconds)) / 2
                raw = (raw_before + raw_rate(cfg, args.train_envs, args.threads, args.seconds)) / 2
                label = f"python run.py ({agent}{', bf16' if bf16 else ''}{', self-play' if selfplay else ''})"
                print(f"| {name} | batch + obs + events | {args.train_envs} | {alone:.0f} | {alone / comp:.1f} | "
                      f"(stepping alone, before and after) |")
                print(f"| {name} | raw mj_step (ceiling) | {args.train_envs} | {raw:.0f} | {raw / comp:.1f} | "
                      f"(before and after) |")
                print(f"| {name} | {label} | {args.train_envs} | {tr:.0f} | {tr / comp:.1f} | "
                      f"{100 * tr / alone:.0f}% of stepping alone, {100 * tr / raw:.0f}% of raw |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
