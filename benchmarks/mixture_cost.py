"""What one compiled model for a stage of several tasks costs: a task with fewer defenders than
the model has plays with the others out of play (envs/scene.py), but MuJoCo still steps them.

    python benchmarks/mixture_cost.py [--episodes 600] [--repeats 2] [--agent ppo]

Runs `python run.py` (the path users run; no evaluations) on Env 3 with 0 and with 1 defender,
each two ways, alternating: on today's per-stage model of that task (curriculum=single), and
as the only task drawn in a mixture stage whose model has 2 defenders (curriculum=mixture with
the other weights 0). Prints control steps/s from each run's summary and the ratio, mixture
over per-stage, measured side by side. Run it on an idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
ROOT = Path(__file__).resolve().parents[1]
NAMES = ["no_defenders", "one_defender", "two_defenders"]


def rate(args, common) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, str(ROOT / "run.py"), *args, *common, f"hydra.run.dir={tmp}/run"],
                       cwd=ROOT, check=True, capture_output=True)
        summary = json.loads((Path(tmp) / "run" / "summary.json").read_text())
    return summary["env_steps"] / summary["wall_seconds"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=600)
    p.add_argument("--repeats", type=int, default=2, help="alternating pairs per task")
    p.add_argument("--agent", default="ppo")
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args()
    common = ["env=env3", f"agent={a.agent}", f"sim.num_envs={a.envs}", f"sim.nthread={a.threads}",
              "progress=false", "eval.every=0"]
    print(f"python run.py, {a.episodes} episodes, {a.agent}, N={a.envs}, {a.threads} threads; control steps/s")
    print("| task | per-stage model | 2-defender mixture model | mixture / per-stage |")
    print("| --- | --- | --- | --- |")
    for d in (0, 1):
        single = ["curriculum=single", f"+curriculum.stages.train.env.defenders={d}",
                  f"curriculum.stages.train.episodes={a.episodes}"]
        mixture = ["curriculum=mixture", f"curriculum.stages.mixture.episodes={a.episodes}",
                   *[f"curriculum.stages.mixture.tasks.{n}.weight={int(k == d)}" for k, n in enumerate(NAMES)]]
        pairs = [(rate(single, common), rate(mixture, common)) for _ in range(a.repeats)]
        s, m = (sum(x) / len(x) for x in zip(*pairs))
        print(f"| 2v{d} | {s:.0f} | {m:.0f} | {m / s:.2f} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
