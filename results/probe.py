"""Finished runs' final policies played on a task of your choosing: what a curriculum kept of its
earlier stages (forgetting), or how a policy transfers to a harder task.

    python -m results.probe runs/studies/curricula_env3 --defenders 0 --episodes 64
    python -m results.probe runs/studies/curricula_env3 --opponents '[keeper, chase]' --opponent-speed 1

Every finished run below the given directories (each needs its checkpoints/last.pt: `results.publish`
drops the checkpoints of finished runs, so probe the study's own run directories) plays
--episodes fresh episodes, one per environment, on its final task with --defenders K (and the
defenders' policies of --opponents, a name or a YAML list as env.opponents takes), with its
evaluation's action rule (`eval.greedy`). Episode seeds depend on the run's seed and --seed only,
so every condition plays the same starts. It prints one row per condition (mean success over
seeds, 95% bootstrap CI), with --baseline COND each other condition's difference from it (95%
bootstrap CI, permutation p, as compare.py), and with --out FILE.csv one row per run. Unfinished
runs are left out and counted.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders

import numpy as np  # noqa: E402

from results import CompareError  # noqa: E402
from results.load import find_runs, label_conditions, write_csv  # noqa: E402
from results.stats import bootstrap_ci  # noqa: E402
from results.table import add_differences, match_condition, seed_pairs  # noqa: E402

COLUMNS = ["condition", "seed", "run", "episodes_trained", "defenders", "opponents", "episodes", "success_rate",
           "mean_length"]


def probe_run(path: Path, defenders, episodes: int, seed: int, opponents=None, speed=None) -> dict:
    from curriculum.evaluation import play_episodes, saved_policy
    from opponents import label, resolve

    cfg, env, agent = saved_policy(path, defenders=defenders, opponents=opponents, opponent_speed=speed)
    success, _, length = play_episodes(agent, env, cfg.sim, episodes, 20_000_003 + seed * 1000 + cfg.seed,
                                       cfg.eval.greedy, np.random.default_rng([cfg.seed, seed, 23]))
    slots = resolve(env.opponents, env.opponent_speed, env.defenders, env.max_defenders)
    return {"seed": cfg.seed, "defenders": env.defenders, "opponents": label(slots), "episodes": episodes,
            "success_rate": float(success.mean()), "mean_length": float(length.mean())}


def _yaml_value(text: str):
    import yaml
    from config_error import ConfigError
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        raise ConfigError(f"--opponents {text!r}: not a name or a YAML list such as '[keeper, chase]'") from None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.probe", description=__doc__.splitlines()[0])
    p.add_argument("dirs", nargs="+", help="run or study directories (searched recursively)")
    p.add_argument("--defenders", type=int, help="defenders in the probed task (default: the final task's)")
    p.add_argument("--opponents", help="the defenders' policies, as env.opponents: chase, or '[keeper, chase]' "
                   "(default: the final task's)")
    p.add_argument("--opponent-speed", type=float, help="as env.opponent_speed, in [0, 1] (default: the final task's)")
    p.add_argument("--episodes", type=int, default=64, help="episodes per run (64)")
    p.add_argument("--seed", type=int, default=0, help="changes every run's episode starts (0)")
    p.add_argument("--baseline", help="a condition (as compare.py's --baseline): the others' differences from it")
    p.add_argument("--paired", action="store_true", help="with --baseline: differences paired by seed (as compare.py)")
    p.add_argument("--out", type=Path, help="also write one row per run to this CSV file")
    args = p.parse_args(argv)
    from config_error import ConfigError
    from curriculum.kernels import pin_for_runs
    from curriculum.run_dir import RunDirError
    try:
        if args.episodes < 1:
            raise ConfigError(f"--episodes {args.episodes}: must be >= 1")
        opponents = None if args.opponents is None else _yaml_value(args.opponents)
        if args.paired and not args.baseline:
            raise CompareError("--paired pairs conditions with a baseline: give --baseline too")
        runs = find_runs(args.dirs)
        done = [r for r in runs if r.status == "finished"]
        if not done:
            raise CompareError(f"no finished runs in {', '.join(args.dirs)} ({len(runs)} unfinished or stopped)")
        label_conditions(done)
        conditions = list(dict.fromkeys(r.condition for r in done))
        base = match_condition(conditions, args.baseline) if args.baseline else None
        # one row per condition, as results.table's (seeds in order), so differences are compare.py's
        by_seed = sorted(done, key=lambda r: r.config.get("seed"))
        groups = {c: {"condition": c, "status": "finished", "_runs": [str(r.path) for r in by_seed if r.condition == c],
                      "_seeds": [str(r.config.get("seed")) for r in by_seed if r.condition == c]} for c in conditions}
        if args.paired:  # refused before any episode is played
            for c in conditions:
                seed_pairs(groups[c], groups[base])
        pin_for_runs(r.config for r in done)
        rows = []
        for r in done:
            row = probe_run(r.path, args.defenders, args.episodes, args.seed, opponents, args.opponent_speed)
            rows.append({"condition": r.condition, "run": str(r.path),
                         "episodes_trained": int(r.summary.get("episodes", 0)), **row})
            print(f"{r.path.name}: {row['success_rate']:.3f}", file=sys.stderr)
    except (CompareError, ConfigError, RunDirError) as e:
        print(f"probe: error: {e}", file=sys.stderr)
        return 2
    if args.out:
        write_csv(args.out, COLUMNS, rows)
    left_out = len(runs) - len(done)
    print(f"{'/'.join(str(d) for d in sorted({r['defenders'] for r in rows}))} defender(s) "
          f"({', '.join(sorted({r['opponents'] for r in rows}))}), "
          f"{args.episodes} episodes a run"
          + (f"; {left_out} unfinished run(s) left out" if left_out else "") + "\n")
    print("| condition | seeds | success (mean) | 95% CI | per seed |\n|---|---|---|---|---|")
    rate = {r["run"]: r["success_rate"] for r in rows}
    for c, g in groups.items():
        g["_final"] = x = np.array([rate[run] for run in g["_runs"]])
        lo, hi = bootstrap_ci(x)
        print(f"| {c} | {len(x)} | {x.mean():.3f} | [{lo:.3f}, {hi:.3f}] | {' '.join(f'{v:.2f}' for v in x)} |")
    if base is not None:
        add_differences(list(groups.values()), base, n_boot=10_000, n_perm=10_000, paired=args.paired)
        print(f"\nDifferences from the baseline `{base}` ({len(groups[base]['_seeds'])} seeds"
              + (", paired by seed" if args.paired else "") + "):\n\n"
              "| condition | seeds | difference | 95% CI | p |\n|---|---|---|---|---|")
        for c, g in groups.items():
            if c != base:
                print(f"| {c} | {len(g['_final'])} | {g['diff_final']:+.3f} | [{g['diff_final_ci_low']:+.3f}, "
                      f"{g['diff_final_ci_high']:+.3f}] | {g['diff_final_p']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
