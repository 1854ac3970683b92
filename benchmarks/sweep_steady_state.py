"""Two parallel trials at a time: joblib batches against steady-state sweeper workers, side by side.

    python benchmarks/sweep_steady_state.py [--lengths 8,264,32] [--repeats 1]

Both sweeps run the same grid of trials of unequal length (curriculum.stages.train.episodes
over range(a, b, step), tiny episodes), two at a time on this machine:
  batch:  hydra/launcher=joblib hydra.launcher.n_jobs=2 hydra.sweeper.n_jobs=2
  steady: hydra.sweeper.workers=2 (basic launcher, each worker starts a trial when its last ends)
Prints each sweep's wall time, the trials' summed training time (summary.json wall_seconds),
the slot utilisation (summed training time / (2 x wall time); start-up of processes and
jobs counts as idle) and the ratio of wall times. The grid sampler gives both sweeps the
same set of trials, in different orders.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import optuna  # noqa: E402

from sweeps.study import open_storage  # noqa: E402

MODES = {"batch": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "hydra.sweeper.n_jobs=2"],
         "steady": ["hydra.sweeper.workers=2"]}


def sweep(mode: str, lengths: str, sweep_dir: Path) -> dict:
    a, b, step = (int(x) for x in lengths.split(","))
    cmd = [sys.executable, "run.py", "-m", "hydra/sweeper=optuna", "hydra.sweeper.sampler.name=grid",
           "hydra.sweeper.sampler.seed=0", "hydra.sweeper.n_trials=1000",
           f"curriculum.stages.train.episodes=range({a},{b},{step})", "curriculum=single", "env.time_limit=1.0",
           "sim.num_envs=4", "eval.every=0", "progress=false", "sim.nthread=1", f"hydra.sweep.dir={sweep_dir}",
           *MODES[mode]]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=ROOT, env={**os.environ, "MUJOCO_GL": "disable"}, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(f"{mode} sweep failed:\n{res.stderr[-3000:]}")
    trials = optuna.load_study(study_name="stepwise",
                               storage=open_storage(str(sweep_dir / "optuna.journal"))).get_trials()
    # a job's own training time: Optuna's timestamps would include a batch's idle wait
    busy = sum(json.loads((Path(t.user_attrs["run_dir"]) / "summary.json").read_text())["wall_seconds"]
               for t in trials)
    return {"wall": wall, "trials": len(trials), "busy": busy, "utilisation": busy / (2 * wall)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lengths", default="8,264,32", help="a,b,step: trial lengths in episodes, range(a, b, step)")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            got = {m: sweep(m, args.lengths, Path(tmp) / f"{m}_{r}") for m in MODES}
            for m, g in got.items():
                print(f"{m:7s} wall {g['wall']:6.1f} s  trials {g['trials']}  training {g['busy']:6.1f} s  "
                      f"utilisation {g['utilisation']:.2f}")
            print(f"wall time batch / steady: {got['batch']['wall'] / got['steady']['wall']:.2f}")


if __name__ == "__main__":
    main()
