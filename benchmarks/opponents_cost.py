"""What scripted defenders cost: `python run.py` against `still` and against moving defenders at
the same defender count, and the policies' own share of a control step, side by side in one run.

    python benchmarks/opponents_cost.py [--episodes 600] [--repeats 2] [--agent ppo] [--envs 32]

For 2v1 (one `chase`) and 2v2 (`keeper` + `chase`, env=env4's defenders) it runs run.py on one
Env 3 stage, no evaluations, alternating still / moving `--repeats` times, and prints control
steps/s from each run's summary.json and the ratio moving / still (the median over repeats).
Moving defenders change the physics too (contacts, throw-ins), so it also times the pieces in
one process at N environments, driven by fresh random attacker actions each step: the batch
backend's `step` with still defenders, with the moving ones (their policies included), and
`Team.act` alone on the backend's Scene. `--repeats 0` times the pieces only. Run it on an idle
machine.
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

SCENARIOS = {"2v1": (1, "chase"), "2v2": (2, "[keeper,chase]")}


def run_rate(defenders: int, opponents: str, episodes: int, agent: str, envs: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, str(ROOT / "run.py"), "env=env3", "curriculum=single", f"agent={agent}",
                        f"+curriculum.stages.train.env.defenders={defenders}", f"env.opponents={opponents}",
                        f"curriculum.stages.train.episodes={episodes}", f"sim.num_envs={envs}", "sim.nthread=2",
                        "eval.every=0", "progress=false", f"hydra.run.dir={tmp}/run"],
                       cwd=ROOT, check=True, capture_output=True)
        summary = json.loads((Path(tmp) / "run" / "summary.json").read_text())
    return summary["env_steps"] / summary["wall_seconds"]


def step_times(defenders: int, opponents, envs: int, steps: int = 300) -> tuple:
    """(seconds per BatchVecEnv.step with still defenders, with `opponents`, per Team.act alone)."""
    from envs.batch_backend import BatchVecEnv
    from envs.config import EnvConfig
    from omegaconf import OmegaConf

    def make(opp):
        cfg = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(EnvConfig),
                                                  OmegaConf.load(ROOT / "conf/env/env3.yaml"),
                                                  {"defenders": defenders, "opponents": opp}))
        env = BatchVecEnv(cfg, envs, seed=0, nthread=2)
        env.reset()
        return env
    still, moving = make("still"), make(opponents)
    rng = np.random.default_rng(0)
    t = np.zeros(3)
    for _ in range(steps):  # alternate, so both see the same machine
        actions = rng.uniform(-1, 1, (envs, 2, 3))
        t0 = time.perf_counter()
        still.step(actions)
        t1 = time.perf_counter()
        moving.step(actions)
        t2 = time.perf_counter()
        moving.team.act(moving._scene(), moving.task)
        t += (t1 - t0, t2 - t1, time.perf_counter() - t2)
    return tuple(t / steps)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=600)
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--agent", default="ppo")
    p.add_argument("--envs", type=int, default=32)
    args = p.parse_args()
    print(f"python run.py, Env 3, agent={args.agent}, {args.episodes} episodes, {args.envs} environments, "
          "no evaluations; control steps/s")
    print("| scenario | moving | run.py still | run.py moving | moving / still (median) | "
          "step still | step moving | Team.act | act / step moving |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, (defenders, moving) in SCENARIOS.items():
        still, moved = [], []
        for _ in range(args.repeats):
            still.append(run_rate(defenders, "still", args.episodes, args.agent, args.envs))
            moved.append(run_rate(defenders, moving, args.episodes, args.agent, args.envs))
        ratio = f"{float(np.median(np.array(moved) / np.array(still))):.3f}" if still else "-"
        entries = moving.strip("[]").split(",")
        s_still, s_moving, act = step_times(defenders, entries if len(entries) > 1 else entries[0], args.envs)
        print(f"| {name} | {moving} | {' '.join(f'{v:.0f}' for v in still) or '-'} | "
              f"{' '.join(f'{v:.0f}' for v in moved) or '-'} | {ratio} | {s_still * 1e3:.1f} ms | "
              f"{s_moving * 1e3:.1f} ms | {act * 1e3:.2f} ms | {100 * act / s_moving:.1f}% |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
