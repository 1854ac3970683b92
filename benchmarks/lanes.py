"""How a study should spend the two cores: two lanes of one-thread jobs, or one job on both.

    python benchmarks/lanes.py [--sizes 16,32,64] [--episodes 400] [--agent ppo] [--defenders 2] [--repeats 2]

For each number of environments N, side by side in one invocation and alternating (--repeats
rounds, the median reported): two `python run.py` jobs started together with sim.nthread=1 (what
results/continue_studies.sh runs: a lane per core), one job alone with sim.nthread=2 (MuJoCo's
threads across environments, the default for a single run; the learner keeps sim.torch_threads=1),
and one job alone with sim.nthread=1. Each job is one stage of
Env 3 with --defenders defenders, --episodes training episodes, no evaluations; its rate is
env_steps / wall_seconds from its summary.json (the path users run, imports excluded). Printed:
control steps/s summed over the jobs that run at once, and each row against two lanes at N=32
(the default study). A learning result also depends on N (samples per update), so this says
what each N costs, not which N learns best.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def jobs_rate(count: int, n: int, nthread: int, args, seed0: int) -> float:
    """`count` run.py jobs started together; their control steps/s summed."""
    with tempfile.TemporaryDirectory() as tmp:
        procs = [subprocess.Popen(
            [sys.executable, str(ROOT / "run.py"), "env=env3", "curriculum=single", f"agent={args.agent}",
             f"+curriculum.stages.train.env.defenders={args.defenders}", f"curriculum.stages.train.episodes={args.episodes}",
             f"sim.num_envs={n}", f"sim.nthread={nthread}", f"seed={seed0 + k}", "progress=false", "eval.every=0",
             f"hydra.run.dir={tmp}/run{k}"], cwd=ROOT, env={**os.environ, "MUJOCO_GL": "disable"},
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) for k in range(count)]
        for p in procs:
            if p.wait() != 0:
                raise SystemExit(f"lanes: a run.py job failed: {p.stderr.read().decode()[-1500:]}")
        rates = []
        for k in range(count):
            s = json.loads((Path(tmp) / f"run{k}" / "summary.json").read_text())
            rates.append(s["env_steps"] / s["wall_seconds"])
    return sum(rates)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="16,32,64", help="environments per job")
    p.add_argument("--episodes", type=int, default=400, help="training episodes per job")
    p.add_argument("--agent", default="ppo")
    p.add_argument("--defenders", type=int, default=2)
    p.add_argument("--repeats", type=int, default=2)
    args = p.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    setups = {"two lanes, sim.nthread=1 each": (2, 1), "one job, sim.nthread=2": (1, 2),
              "one job, sim.nthread=1": (1, 1)}
    got = {(name, n): [] for name in setups for n in sizes}
    for r in range(args.repeats):
        for n in sizes:
            for name, (count, nthread) in setups.items():
                got[name, n].append(jobs_rate(count, n, nthread, args, seed0=10 * r))
    med = {k: statistics.median(v) for k, v in got.items()}
    base = med.get(("two lanes, sim.nthread=1 each", 32))
    print(f"2v{args.defenders}, {args.agent}, {args.episodes} episodes a job, median of {args.repeats}; "
          "control steps/s summed over the jobs running at once")
    print("| setup | N | steps/s | x two lanes at N=32 | each round |")
    print("| --- | --- | --- | --- | --- |")
    for (name, n), v in med.items():
        ratio = f"{v / base:.2f}" if base else ""
        print(f"| {name} | {n} | {v:.0f} | {ratio} | {', '.join(f'{x:.0f}' for x in got[name, n])} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
