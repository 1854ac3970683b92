"""Rerun a published study's seeds here and check its results hold:
python -m results.reproduce DIR [DIR ...] [--seeds 0,1] [--episodes N] [--baseline COND] [--out DIR]

Where bits cannot agree (another kind of CPU, other library builds: provenance.json and
`rerun=` say which), reproducing a study means reproducing its distribution. Every published
run below the given directories (a study, or some of its runs: `docs/results/env2_full/agent=ppo,*`)
whose seed is chosen (--seeds; default all) is run again from its saved config (`python run.py
rerun=...`, with any --set key=value), --lanes at a time, into OUT/<its path below the directories'
common parent> (default runs/reproduce/<that parent's name>); with --episodes N each run is cut at N episodes (curriculum.episodes_scale)
and the published evaluations are compared up to the same episode. Run the same command again
to continue: finished reruns are kept, stopped ones resume from their checkpoints, and a rerun
stopped before its first checkpoint starts again.

It then prints, per condition, published against reproduced (paired by seed: mean difference,
95% bootstrap CI, sign-flip p) in final success (mean of the last --final-evals evaluations)
and AUC; and with --baseline, each condition's difference from the baseline in the published
runs and in the reproduced ones, so a study's verdict can be read off both. The table goes to
OUT/reproduce.md too.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List

ROOT = Path(__file__).resolve().parents[1]


def jobs(dirs: List[Path], seeds, out: Path) -> List[tuple]:
    """(published run dir, its rerun dir) for the chosen seeds."""
    from results.load import find_runs
    runs = [r for r in find_runs([str(d) for d in dirs]) if r.status == "finished"]
    chosen = [r for r in runs if seeds is None or int(r.config.get("seed", 0)) in seeds]
    return [(r.path, out / r.path.resolve().relative_to(common(dirs))) for r in chosen]


def common(dirs: List[Path]) -> Path:
    """The directory the reruns' paths are taken below: the one given, or several's common parent."""
    paths = [Path(d).resolve() for d in dirs]
    return paths[0] if len(paths) == 1 else Path(os.path.commonpath(paths))


def command(src: Path, dst: Path, scale: float, extra: List[str]) -> List[str]:
    """The run.py invocation that makes (or continues) dst from src."""
    from curriculum.checkpoint import CHECKPOINT
    base = [sys.executable, str(ROOT / "run.py")]
    if (dst / CHECKPOINT).exists():
        return base + [f"resume={dst}"]
    if dst.exists():
        shutil.rmtree(dst)  # stopped before its first checkpoint: nothing to keep
    return base + [f"rerun={src}", f"hydra.run.dir={dst}", "progress=false", "sim.nthread=1",
                   *([f"curriculum.episodes_scale={scale:.6g}"] if scale != 1 else []), *extra]


def run_all(pairs: List[tuple], scale: Dict[Path, float], lanes: int, extra: List[str]) -> List[str]:
    """Run every unfinished rerun, `lanes` at a time; the failures' messages."""
    from results.publish import finished
    todo = [(s, d) for s, d in pairs if not finished(d)]
    running, failed = [], []
    env = {**os.environ, "MUJOCO_GL": "disable"}
    while todo or running:
        while todo and len(running) < lanes:
            s, d = todo.pop(0)
            d.parent.mkdir(parents=True, exist_ok=True)
            log = open(d.parent / f"{d.name}.log", "a")
            print(f"reproduce: {'resuming' if d.exists() else 'rerunning'} {s}", file=sys.stderr, flush=True)
            running.append((subprocess.Popen(command(s, d, scale[s], extra), cwd=ROOT, env=env, stdout=log,
                                             stderr=subprocess.STDOUT), s, d, log))
        time.sleep(1)
        for job in list(running):
            proc, s, d, log = job
            if proc.poll() is not None:
                running.remove(job)
                log.close()
                if proc.returncode != 0:
                    failed.append(f"{s}: exit {proc.returncode} (log {d.parent / (d.name + '.log')})")
    return failed


def cut(run, episodes: float):
    """run with only the evaluations at or before `episodes`."""
    return dataclasses.replace(run, evals=[e for e in run.evals if e["episode"] <= episodes])


def compare(pairs: List[tuple], final_evals: int, baseline: str, n_boot: int) -> str:
    """The Markdown report: published against reproduced per condition, and the verdicts."""
    import numpy as np

    from results.load import label_conditions, load_run
    from results.stats import difference_ci, paired_difference_ci, permutation_p, sign_flip_p
    from results.table import match_condition, run_numbers
    published = [load_run(s) for s, _ in pairs]
    here = [load_run(d) for _, d in pairs]
    label_conditions(published)
    for p, h in zip(published, here):
        h.condition = p.condition
        p.evals = cut(p, max(e["episode"] for e in h.evals) if h.evals else 0).evals
    conditions = sorted({p.condition for p in published})
    lines = ["| condition | seeds | metric | published | here | here - published | 95% CI | p |",
             "|---|---|---|---|---|---|---|---|"]
    numbers = {}
    for c in conditions:
        idx = [i for i, p in enumerate(published) if p.condition == c]
        for metric in ("final", "auc"):
            a = np.array([run_numbers(here[i], 0.5, None, final_evals)[metric] for i in idx])
            b = np.array([run_numbers(published[i], 0.5, None, final_evals)[metric] for i in idx])
            numbers[(c, metric)] = (b, a)
            d, lo, hi = paired_difference_ci(a, b, n_boot=n_boot)
            lines.append(f"| {c} | {len(idx)} | {metric} | {b.mean():.3f} | {a.mean():.3f} | {d:+.3f} | "
                         f"[{lo:+.3f}, {hi:+.3f}] | {sign_flip_p(a, b):.3f} |")
    text = "\n".join(lines) + "\n"
    if baseline:
        base = match_condition(conditions, baseline)
        text += (f"\nDifferences from `{base}`, in the published runs and in the reproduced ones:\n\n"
                 "| condition | metric | published | 95% CI | p | here | 95% CI | p |\n|---|---|---|---|---|---|---|---|\n")
        for c in conditions:
            if c == base:
                continue
            for metric in ("final", "auc"):
                cells = []
                for k in (0, 1):
                    a, b = numbers[(c, metric)][k], numbers[(base, metric)][k]
                    d, lo, hi = difference_ci(a, b, n_boot=n_boot)
                    cells += [f"{d:+.3f}", f"[{lo:+.3f}, {hi:+.3f}]", f"{permutation_p(a, b):.3f}"]
                text += f"| {c} | {metric} | " + " | ".join(cells) + " |\n"
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.reproduce", description=__doc__.splitlines()[0])
    p.add_argument("dirs", type=Path, nargs="+", help="a published study, or some of its run directories")
    p.add_argument("--seeds", help="comma-separated seeds to rerun (default: every seed)")
    p.add_argument("--episodes", type=int, help="cut each rerun at this many episodes (default: whole runs)")
    p.add_argument("--baseline", help="a condition: the study's differences from it, published and reproduced")
    p.add_argument("--final-evals", type=int, default=1, metavar="K", help="final success: mean of the last K evaluations")
    p.add_argument("--lanes", type=int, default=2, help="reruns at a time (2: one per core)")
    p.add_argument("--bootstrap", type=int, default=10_000)
    p.add_argument("--out", type=Path, help="where the reruns go (default runs/reproduce/<study name>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="an override for every rerun (repeatable), e.g. --set sim.num_envs=16")
    args = p.parse_args(argv)
    from config_error import ConfigError
    from curriculum.run_dir import RunDirError
    from curriculum.stages import planned_episodes
    from results import CompareError
    try:
        missing = [str(d) for d in args.dirs if not d.is_dir()]
        if missing:
            raise CompareError(f"{', '.join(missing)}: no such study directory")
        try:
            seeds = None if args.seeds is None else {int(s) for s in args.seeds.split(",")}
        except ValueError:
            raise CompareError(f"--seeds {args.seeds}: expected comma-separated integers, e.g. 0,1") from None
        if args.episodes is not None and args.episodes < 1 or args.lanes < 1 or args.final_evals < 1:
            raise CompareError("--episodes, --lanes and --final-evals must be >= 1")
        out = args.out or ROOT / "runs" / "reproduce" / common(args.dirs).name
        pairs = jobs(args.dirs, seeds, out)
        if not pairs:
            raise CompareError(f"{' '.join(map(str, args.dirs))}: no finished runs"
                               + (f" with seeds {args.seeds}" if seeds else ""))
        from curriculum.experiment import saved_config
        scale = {}
        for s, _ in pairs:
            planned = planned_episodes(saved_config(s, str(s)).curriculum)
            scale[s] = 1.0 if args.episodes is None else min(1.0, args.episodes / planned)
        failed = run_all(pairs, scale, args.lanes, args.overrides)
        if failed:
            raise CompareError("reruns failed: " + "; ".join(failed))
        text = compare(pairs, args.final_evals, args.baseline, args.bootstrap)
    except (CompareError, ConfigError, RunDirError) as e:
        print(f"reproduce: error: {e}", file=sys.stderr)
        return 2
    (out / "reproduce.md").write_text(text)
    print(f"{len(pairs)} runs reproduced into {out}\n\n{text}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
