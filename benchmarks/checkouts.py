"""This checkout's `python run.py` against another checkout's, side by side: what a change to
the training path costs or saves.

    python benchmarks/checkouts.py OTHER_CHECKOUT [--episodes 600] [--repeats 2] [--agent ppo]
                                   [--defenders 0,2] [--envs 32] [--threads 2] [--overrides "KEY=VALUE ..."]
                                   [--env "NAME=VALUE ..."] [--mine "KEY=VALUE ..."]

OTHER_CHECKOUT is a directory holding another version of stepwise (a `git worktree add` of an
earlier commit); its run.py runs with this interpreter and imports that checkout's modules.
--env sets environment variables for this checkout's runs only, so `checkouts.py . --env
MKL_CBWR=COMPATIBLE` prices a numerical-kernel setting on the same code; --mine adds run.py
overrides to this checkout's runs only, so `checkouts.py . --mine agent.fused=true` prices an
option the same way (--overrides go to both).
For each defender count, the two run.py's run alternately (--repeats pairs) on Env 3's task
with that many defenders, one stage of --episodes episodes, no evaluations; each prints its
control steps/s (env_steps / wall_seconds from its summary.json) and the ratio of the means,
this checkout over the other. Run it on an idle machine.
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


def rate(checkout: Path, args, env: dict | None = None) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, str(checkout / "run.py"), *args, f"hydra.run.dir={tmp}/run"],
                       cwd=checkout, check=True, capture_output=True, env={**os.environ, **(env or {})})
        summary = json.loads((Path(tmp) / "run" / "summary.json").read_text())
    return summary["env_steps"] / summary["wall_seconds"]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("other", type=Path, help="another checkout of stepwise")
    p.add_argument("--episodes", type=int, default=600)
    p.add_argument("--repeats", type=int, default=2, help="alternating pairs per defender count")
    p.add_argument("--agent", default="ppo")
    p.add_argument("--defenders", default="0,2")
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--overrides", default="", help="more run.py overrides, space-separated (env.opponents=learn)")
    p.add_argument("--env", default="", help="environment variables for this checkout's runs, space-separated")
    p.add_argument("--mine", default="", help="run.py overrides for this checkout's runs only, space-separated")
    a = p.parse_args()
    if not (a.other / "run.py").is_file():
        sys.exit(f"checkouts.py: error: {a.other} holds no run.py; give a checkout of stepwise")
    bad = [kv for kv in a.env.split() if "=" not in kv]
    if bad:
        sys.exit(f"checkouts.py: error: --env takes NAME=VALUE pairs, not {' '.join(bad)}")
    env = dict(kv.split("=", 1) for kv in a.env.split())
    common = ["env=env3", f"agent={a.agent}", "curriculum=single", f"curriculum.stages.train.episodes={a.episodes}",
              f"sim.num_envs={a.envs}", f"sim.nthread={a.threads}", "progress=false", "eval.every=0", *a.overrides.split()]
    print(f"python run.py, {a.episodes} episodes, {a.agent}, N={a.envs}, {a.threads} thread(s)"
          f"{', ' + a.overrides if a.overrides else ''}; control steps/s")
    mine = " ".join(x for x in (a.env, a.mine) if x)
    print(f"| task | {a.other} | this checkout{' with ' + mine if mine else ''} | this / other |")
    print("| --- | --- | --- | --- |")
    for d in map(int, a.defenders.split(",")):
        args = common + [f"+curriculum.stages.train.env.defenders={d}"]
        pairs = [(rate(a.other, args), rate(ROOT, args + a.mine.split(), env)) for _ in range(a.repeats)]
        other, this = (sum(x) / len(x) for x in zip(*pairs))
        print(f"| 2v{d} | {other:.0f} | {this:.0f} | {this / other:.2f} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
