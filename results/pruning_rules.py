"""How pruning rules would have judged a finished search: each completed trial, played back
against the other completed trials' evaluations, under Optuna's percentile rule (the median
pruner is its 50) for each warm-up and percentile asked; what each rule would have saved, and
which of the best trials it would have cut.

    python -m results.pruning_rules docs/results/search_shaping_env2/optuna.journal.gz
    python -m results.pruning_rules docs/results/search_ppo_env3 --warmup 1500 3000 --percentile 50 75

The rule is Optuna's PercentilePruner (tested against it): from step `warmup` on, at each
evaluation before a trial's last, the trial is cut when its best value so far falls outside the
best `percentile` percent of the other trials' values at that step (50: below their median; 75:
below their lowest quarter, which cuts fewer; 25: outside their best quarter). Each trial is
played against every other completed trial of full length (hindsight: the search judged it
against those completed by then), so the table reads as: had this rule run, would the winner
have survived, and at what saving. A rule that cuts the best trials spends its savings on the
answer. SOURCE is as for results.tuned: a search or published search directory, a journal
(.gz) or an RDB URL. A missing storage or fewer than 3 full trials is one line, exit code 2.
"""
from __future__ import annotations

import argparse
import sys


def full_trials(study) -> list:
    """The completed trials that reported evaluations up to the longest's last step, the best first."""
    from results.optuna_report import completed
    done = [t for t in completed(study) if t.intermediate_values]
    last = max((max(t.intermediate_values) for t in done), default=None)
    return [t for t in done if max(t.intermediate_values) == last]


def cut_at(trial, others: list, warmup: int, percentile: float, maximize: bool):
    """The step at which the rule cuts trial against others, or None if it runs to its end."""
    import numpy as np
    steps = sorted(trial.intermediate_values)
    best = None
    for step in steps[:-1]:  # the last evaluation is the trial's value: nothing left to save
        value = trial.intermediate_values[step]
        best = value if best is None else (max(best, value) if maximize else min(best, value))
        if step < warmup:
            continue
        there = [u.intermediate_values[step] for u in others if step in u.intermediate_values]
        if not there:
            continue
        bar = float(np.percentile(there, 100 - percentile if maximize else percentile))
        if (best < bar) if maximize else (best > bar):
            return step
    return None


def table(study, warmups: list, percentiles: list, top: int) -> str:
    from config_error import ConfigError
    trials = full_trials(study)
    if len(trials) < 3:
        raise ConfigError(f"study {study.study_name!r} has {len(trials)} completed trials of full length; "
                          "the rules need 3 or more to play back")
    maximize = study.direction.name == "MAXIMIZE"
    best = trials[:top]
    length = max(trials[0].intermediate_values)
    text = (f"Study `{study.study_name}`: {len(trials)} completed trials of {length} episodes, each played back "
            f"against the other {len(trials) - 1}; the best {len(best)}: "
            + ", ".join(f"{t.number} ({t.value:.4f})" for t in best) + ".\n\n"
            "| percentile | warm-up | trials cut | of the best, cut (at episode) | episodes saved |\n"
            "|---|---|---|---|---|\n")
    for percentile in percentiles:
        for warmup in warmups:
            cuts = {t.number: cut_at(t, [u for u in trials if u is not t], warmup, percentile, maximize)
                    for t in trials}
            cuts = {n: s for n, s in cuts.items() if s is not None}
            saved = sum(length - s for s in cuts.values()) / (length * len(trials))
            lost = ", ".join(f"{t.number} ({cuts[t.number]})" for t in best if t.number in cuts) or "none"
            text += f"| {percentile:g} | {warmup} | {len(cuts)} of {len(trials)} | {lost} | {saved:.0%} |\n"
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.pruning_rules", description=__doc__.splitlines()[0])
    p.add_argument("source", help="a search's directory, its optuna.journal(.gz), or an RDB URL")
    p.add_argument("--study", help="the study's name (default: the storage's only study)")
    p.add_argument("--warmup", type=int, nargs="+", default=[1000, 1500, 2000, 2500, 3000],
                   help="episodes before the rule may cut (n_warmup_steps); default 1000 1500 2000 2500 3000")
    p.add_argument("--percentile", type=float, nargs="+", default=[50, 75],
                   help="Optuna's PercentilePruner percentile: keep trials within the best this many percent "
                        "(50 is the median pruner); default 50 75")
    p.add_argument("--top", type=int, default=5, help="the best trials to follow (5)")
    args = p.parse_args(argv)
    from config_error import ConfigError
    from results.optuna_report import load_study
    from results.tuned import storage_of
    try:
        bad = [x for x in args.percentile if not 0 < x < 100]
        if bad or args.top < 1:
            raise ConfigError(f"--percentile {bad[0]:g}: must be in (0, 100)" if bad else f"--top {args.top}: must be >= 1")
        text = table(load_study(storage_of(args.source), args.study), args.warmup, args.percentile, args.top)
    except ConfigError as e:
        print(f"pruning_rules: error: {e}", file=sys.stderr)
        return 2
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
