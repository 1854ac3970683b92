"""stepwise's results table: python compare.py <sweep or runs dir> [...] [options]

Finds every run directory under the given directories, groups runs by condition (the
config keys that differ between them; seeds are averaged over), prints a Markdown table
and writes results.md, results.csv, results.tex (LaTeX) and learning-curve PNGs to --out.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from results import CompareError, latex, per_run, plots, table, tasks
from results.load import check_same_task, find_runs, label_conditions

NOTES = """\
final success: the last evaluation's success rate on the final task (with --final-evals K, the
mean of each run's last K evaluations, or all it has if fewer: steadier than one; with evaluation
off, training success over the final stage's window); 95% CI: percentile bootstrap of the mean over
seeds; IQM: interquartile mean; episodes to {level:g}: total training episodes (curriculum included)
at the first evaluation reaching {level:g}, median over seeds, runs that never reach it count as
never; AUC: area under the evaluation success curve over total episodes, divided by its length;
success at final-stage E (--at-final-stage): the last evaluation within the first E episodes of
the final stage, the paper's Fig. 8 axis. episodes, env steps, wall min: means over seeds; a run's
wall time is its own, summed over the sittings it ran in, so runs made on different machines or
beside other work do not compare by it.
Rows are split by status: unfinished, pruned and failed runs are never mixed with finished ones.
Differences (--baseline): mean over seeds minus the baseline's, 95% percentile bootstrap interval
resampling each condition's seeds, and a two-sided permutation test's p-value; with --paired,
the mean of per-seed differences, the pairs resampled, and a sign-flip test (with n pairs p is
never below 2 / 2^n: 0.0625 for 5).
"""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="compare.py", description=__doc__.splitlines()[0])
    p.add_argument("dirs", nargs="+", help="run, multirun or sweep directories (searched recursively)")
    p.add_argument("--level", type=float, default=0.5, help="success level for 'episodes to level' (0.5)")
    p.add_argument("--out", help="where the table and plots go (default: <first dir>/comparison)")
    p.add_argument("--bootstrap", type=int, default=10_000, help="bootstrap resamples (10000)")
    p.add_argument("--smooth", type=int, default=100, help="episodes averaged in the reward curves (100)")
    p.add_argument("--mixed-tasks", action="store_true", help="allow runs evaluated on different final tasks")
    p.add_argument("--no-plots", action="store_true", help="the table only")
    p.add_argument("--baseline", help="a condition (its label, or text only its label contains): every other "
                                      "finished condition's difference from it, with a 95%% CI and a p-value")
    p.add_argument("--paired", action="store_true",
                   help="with --baseline: pair each condition's seed i with the baseline's seed i (conditions "
                        "that share each seed's start, e.g. a stage 0); every condition needs the baseline's seeds")
    p.add_argument("--at-final-stage", type=int, metavar="E",
                   help="also success at the last evaluation within the first E final-stage episodes, "
                        "and its difference with --baseline (curricula of unequal final stages compared "
                        "on the paper's axis)")
    p.add_argument("--final-evals", type=int, default=1, metavar="K",
                   help="final success is each run's mean over its last K evaluations (1: the last one)")
    p.add_argument("--by-task", type=int, metavar="N",
                   help="also training success per task (each run's last N episodes of it): tasks.md, tasks.csv")
    p.add_argument("--per-run", type=int, metavar="N",
                   help="also one row per run (each seed's final and best success, first success, and "
                        "its last N episodes' training success, goals and both-touched share): runs.md, runs.csv")
    p.add_argument("--permutations", type=int, default=10_000,
                   help="permutation-test relabellings (10000; exact when there are fewer)")
    args = p.parse_args(argv)
    try:
        if not 0.0 <= args.level <= 1.0:
            raise CompareError(f"--level={args.level}: must be in [0, 1]")
        if args.bootstrap < 1 or args.smooth < 1 or args.permutations < 1:
            raise CompareError("--bootstrap, --smooth and --permutations must be >= 1")
        if args.at_final_stage is not None and args.at_final_stage < 1:
            raise CompareError(f"--at-final-stage={args.at_final_stage}: must be >= 1")
        for name, value in (("--by-task", args.by_task), ("--per-run", args.per_run),
                            ("--final-evals", args.final_evals)):
            if value is not None and value < 1:
                raise CompareError(f"{name}={value}: must be >= 1")
        if args.paired and not args.baseline:
            raise CompareError("--paired pairs conditions with a baseline: give --baseline too")
        runs = find_runs(args.dirs)
        if not args.mixed_tasks:
            check_same_task(runs)
        keys = label_conditions(runs)
        rows = table.build(runs, args.level, args.bootstrap, args.at_final_stage, args.final_evals)
        base = (table.add_differences(rows, args.baseline, args.bootstrap, args.permutations, args.paired)
                if args.baseline else None)
        out = Path(args.out) if args.out else Path(args.dirs[0]) / "comparison"
        text = table.write(rows, args.level, out, base, args.at_final_stage)
        (out / "results.tex").write_text(latex.latex(rows, args.level, base, args.at_final_stage))
        if args.by_task:
            text += "\n" + tasks.write(tasks.by_task(runs, args.by_task, args.bootstrap), args.by_task, out)
        if args.per_run:
            text += "\n" + per_run.write(per_run.by_run(runs, args.per_run, args.level), args.per_run, args.level, out)
        made = [] if args.no_plots else plots.write(runs, out, args.bootstrap, args.smooth)
    except CompareError as e:
        print(f"compare.py: error: {e}", file=sys.stderr)
        return 2
    print(f"{len(runs)} runs; conditions differ in: {', '.join(keys) or 'nothing (one condition)'}\n")
    print(text)
    print(NOTES.format(level=args.level))
    for r in runs:
        if r.status != "finished":
            print(f"{r.status}: {r.path}" + (f" ({r.reason})" if r.reason else ""))
    if args.by_task:
        made = [out / "tasks.md", out / "tasks.csv", *made]
    if args.per_run:
        made = [out / "runs.md", out / "runs.csv", *made]
    print(f"wrote {out / 'results.md'}, {out / 'results.csv'}, {out / 'results.tex'}" + "".join(f", {m}" for m in made))
    return 0


if __name__ == "__main__":
    sys.exit(main())
