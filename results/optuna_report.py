"""What Optuna shows about a search: its own figures, the best trials and every trial, from the
study's storage (a sweep's optuna.journal, a published optuna.journal.gz, or an RDB URL).

    python -m results.optuna_report runs/multirun/<date>/<time>/optuna.journal --out runs/optuna
    python -m results.optuna_report docs/results/<search>/optuna.journal.gz --out docs/results/<search>/optuna
    python -m results.optuna_report sqlite:///studies.db --study stage_lengths --top 10 --out runs/optuna
    python -m results.optuna_report docs/results/search_ppo_env3/optuna.journal.gz --out docs/results/search_ppo_env3/optuna \
        --validation docs/results/validate_ppo_env3

Writes to --out: history.png (optimization history), importances.png (parameter importances,
PED-ANOVA, Optuna 5's default evaluator), parallel.png (parallel coordinates), slices.png (one
slice per parameter; the four with `optuna.visualization.matplotlib`), trials.csv (every trial's number, state, value, times, params_<key>
and run directory), and best.md (the trials' counts by state, the episodes they trained against all at full
length: what pruning saved, the --top completed trials by value with their parameters, for a curriculum search the
episodes each completed trial spent in each stage (stage_split: its stages.json), the best
value by the episodes trained (compute_curve: two pruners at equal compute), and, when
trials were pruned, a check of the pruning (pruning_check); with --validation, the validation
study's conditions by the same objective against the best trial's value: how far it fell on fresh
seeds; also printed). The trials.csv is the study's export: `optuna-dashboard` or Optuna's
CLI read the storage itself. With one study in the storage --study may be left out. A missing
file, an unknown study (the message lists the storage's) or no completed trial is one error line
and exit code 2; figures that need more trials than the study has (importances need 2 completed
trials with a parameter that varies) are left out with a line saying so.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def read_storage(storage: str, url: bool):
    """The study storage to read: an RDB URL, a journal file, or a published optuna.journal.gz
    (held in memory, so no unpacked copy is left behind). Only read: nothing is written to it."""
    import optuna
    from optuna.storages.journal import JournalFileBackend
    from config_error import ConfigError
    if url:
        try:
            return optuna.storages.RDBStorage(storage)
        except Exception as e:  # a bad URL, a missing driver, no server: sqlalchemy raises several types
            raise ConfigError(f"{storage}: cannot open the database ({type(e).__name__})") from None
    if storage.endswith(".gz"):
        return optuna.storages.JournalStorage(published_journal(Path(storage)))
    return optuna.storages.JournalStorage(JournalFileBackend(storage))


def published_journal(path: Path):
    """A journal backend over a published optuna.journal.gz, in memory: a journal file is one JSON
    log a line, and Optuna replays them in order."""
    import gzip
    import json

    from optuna.storages.journal import BaseJournalBackend

    class Published(BaseJournalBackend):
        def __init__(self):
            self.logs = [json.loads(line) for line in gzip.decompress(path.read_bytes()).decode().splitlines() if line]

        def read_logs(self, log_number_from):
            return self.logs[log_number_from:]

        def append_logs(self, logs):  # a reader's own writes (none today) stay in this process
            self.logs.extend(logs)
    return Published()


def load_study(storage: str, name=None):
    """The single-objective study `name` (or the storage's only one) with a completed trial, read
    from a journal file, a published optuna.journal.gz or an RDB URL; ConfigError says what is wrong."""
    import optuna
    from optuna.trial import TrialState

    from config_error import ConfigError
    url = "://" in storage
    if not url and not Path(storage).is_file():
        raise ConfigError(f"{storage}: no such file (give a sweep's optuna.journal or an RDB URL)")
    opened = read_storage(storage, url)
    names = [s.study_name for s in optuna.get_all_study_summaries(opened)]
    chosen = name if name is not None else (names[0] if len(names) == 1 else None)
    if chosen not in names:
        raise ConfigError(f"{storage}: " + (f"no study {name!r}" if name else "several studies")
                          + f"; it holds {', '.join(names) or 'none'} (give --study)")
    study = optuna.load_study(study_name=chosen, storage=opened)
    if len(study.directions) > 1:
        raise ConfigError(f"study {chosen!r} has {len(study.directions)} objectives; this reads single-objective studies")
    if not study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        raise ConfigError(f"study {chosen!r} has no completed trial yet")
    return study


def figures(study, out: Path) -> list:
    """Optuna's figures of study as PNGs in out; the names of those it could not draw, and why."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna.visualization.matplotlib as vis
    import warnings
    from functools import partial
    from optuna.trial import TrialState

    # Optuna gathers the parameters in a set, so without a list ties in importance swap bars
    # between processes (the hash seed) and a redrawn figure changes bytes for nothing
    names = sorted({k for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)) for k in t.params})
    skipped = []
    for name, draw in (("history", vis.plot_optimization_history),
                       ("importances", partial(vis.plot_param_importances, params=names)),
                       ("parallel", vis.plot_parallel_coordinate), ("slices", vis.plot_slice)):
        try:
            with warnings.catch_warnings():  # optuna.visualization.matplotlib is "experimental"
                warnings.simplefilter("ignore")
                ax = draw(study)
            fig = (ax.flat[0] if hasattr(ax, "flat") else ax).figure
            fig.savefig(out / f"{name}.png", dpi=110, bbox_inches="tight")  # Optuna lays the figure out
            plt.close(fig)
        except (ValueError, RuntimeError, ZeroDivisionError) as e:  # too few trials for this figure
            skipped.append(f"{name}: {e}")
            plt.close("all")
    return skipped


def write_trials(study, path: Path) -> None:
    """Every trial: number, state, value, start and end, seconds, each parameter (params_<key>),
    its run directory (run_dir), one row each, as Optuna's trials_dataframe without pandas."""
    import csv
    trials = study.get_trials(deepcopy=False)
    keys = sorted({k for t in trials for k in t.params})
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["number", "state", "value", "datetime_start", "datetime_complete", "duration_s",
                    *(f"params_{k}" for k in keys), "run_dir"])
        for t in trials:
            seconds = (t.datetime_complete - t.datetime_start).total_seconds() if t.datetime_complete else ""
            w.writerow([t.number, t.state.name, "" if t.value is None else t.value, t.datetime_start or "",
                        t.datetime_complete or "", seconds, *(t.params.get(k, "") for k in keys),
                        t.user_attrs.get("run_dir", "")])


def completed(study) -> list:
    """The study's completed trials with a value, the best first."""
    from optuna.trial import TrialState
    done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE and t.value is not None]
    return sorted(done, key=lambda t: t.value, reverse=study.direction.name == "MAXIMIZE")


def rank_correlation(x: list, y: list) -> float:
    """Spearman's rho of x against y; nan with fewer than 3 pairs or either side constant."""
    import math

    from scipy import stats
    if len(x) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
        return math.nan
    return float(stats.spearmanr(x, y).statistic)


def best_table(study, top: int) -> str:
    done = completed(study)
    keys = sorted({k for t in done for k in t.params})
    states = {}
    for t in study.get_trials(deepcopy=False):
        states[t.state.name.lower()] = states.get(t.state.name.lower(), 0) + 1
    spent = compute_line(study)
    text = (f"Study `{study.study_name}` ({study.direction.name.lower()}): "
            + ", ".join(f"{n} {s}" for s, n in sorted(states.items())) + ".\n\n"
            + (f"{spent}\n" if spent else "")
            + f"The best {min(top, len(done))}:\n\n| trial | value | {' | '.join(keys)} |\n|---|---|{'---|' * len(keys)}\n")
    for t in done[:top]:
        cells = [f"{t.params[k]:.4g}" if isinstance(t.params.get(k), float) else str(t.params.get(k, "")) for k in keys]
        text += f"| {t.number} | {t.value:.4f} | {' | '.join(cells)} |\n"
    return text


def compute_line(study) -> str:
    """What the study trained, from each trial's last reported step (the episodes at its last
    evaluation): against every trial at the longest's length, the share a pruner saved."""
    last = [max(t.intermediate_values) for t in study.get_trials(deepcopy=False) if t.intermediate_values]
    if not last:
        return ""
    spent, full = sum(last), len(last) * max(last)
    return (f"Trained {spent} episodes by the trials' last evaluations, {spent / full:.0%} of {len(last)} trials "
            f"at the longest's {max(last)}: pruning saved {1 - spent / full:.0%}.\n")


def compute_curve(study, every: int = 5) -> str:
    """The best completed value by the episodes the study had trained, its trials in the order
    they ended (each counted at its last evaluation's episode): a row each time the sum passes
    another `every` trials at the longest's length, and one at the end. Two pruners compare at
    equal compute from their two tables (a trial still running when another ended is not counted yet)."""
    from optuna.trial import TrialState
    ended = sorted((t for t in study.get_trials(deepcopy=False)
                    if t.state in (TrialState.COMPLETE, TrialState.PRUNED) and t.intermediate_values),
                   key=lambda t: (t.datetime_complete, t.number))
    if not ended:
        return ""
    lasts = [max(t.intermediate_values) for t in ended]  # each trial's episodes at its last evaluation
    step = every * max(lasts)
    better = max if study.direction.name == "MAXIMIZE" else min
    text = (f"\nThe best completed value by the episodes trained (trials in the order they ended; a row every "
            f"{step} episodes, {every} trials at the longest's length):\n\n"
            "| episodes trained | trials ended | best value by then |\n|---|---|---|\n")
    spent, best, mark = 0, None, step
    for n, (t, last) in enumerate(zip(ended, lasts), 1):
        spent += last
        if t.state == TrialState.COMPLETE and t.value is not None:
            best = t.value if best is None else better(best, t.value)
        if spent >= mark or n == len(ended):
            text += f"| {spent} | {n} | {'-' if best is None else f'{best:.4f}'} |\n"
            mark = (spent // step + 1) * step  # the next multiple of step past what was spent
    return text


def pruning_check(study) -> str:
    """Whether the pruner could be trusted, from the completed trials: at each episode where trials
    were pruned, Spearman's rho between the completed trials' evaluation there and their final
    values (near 1: a trial trailing there stayed behind; near 0 or below: pruning there dropped
    trials on noise, or on a slow start such as a long first stage), and where the pruned trials'
    parameters lay against the completed ones' (numbers: medians and a rank-sum p; choices: counts)."""
    import math
    import statistics

    from optuna.trial import TrialState
    from scipy import stats
    pruned = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.PRUNED and t.intermediate_values]
    done = completed(study)
    if not pruned:
        return ""
    text = ("\nPruning, checked on the completed trials:\n\n| pruned at episode | trials pruned there "
            "| completed trials evaluated there | Spearman rho, that evaluation against the final value |\n"
            "|---|---|---|---|\n")
    ends = [max(t.intermediate_values) for t in pruned]  # the episode of each pruned trial's last evaluation
    for step in sorted(set(ends)):
        there = [t for t in done if step in t.intermediate_values]
        rho = rank_correlation([t.intermediate_values[step] for t in there], [t.value for t in there])
        text += (f"| {step} | {ends.count(step)} | {len(there)} "
                 f"| {'n/a' if math.isnan(rho) else f'{rho:.2f}'} |\n")
    text += "\n| parameter | pruned trials | completed trials | rank-sum p |\n|---|---|---|---|\n"
    for key in sorted({k for t in pruned + done for k in t.params}):
        a, b = ([t.params[key] for t in group if key in t.params] for group in (pruned, done))
        numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in a + b)
        if numbers:
            p = stats.mannwhitneyu(a, b).pvalue if len(a) >= 2 and len(b) >= 2 and len(set(a + b)) > 1 else math.nan
            cells = [f"median {statistics.median(v):.4g} (n={len(v)})" if v else "none" for v in (a, b)]
            text += f"| {key} | {cells[0]} | {cells[1]} | {'n/a' if math.isnan(p) else f'{p:.3f}'} |\n"
        else:
            cells = [", ".join(f"{c}: {v.count(c)}" for c in sorted(set(v), key=str)) or "none" for v in (a, b)]
            text += f"| {key} | {cells[0]} | {cells[1]} | |\n"
    return text


def stages_of(trial, storage: str):
    """A trial's stages.json, from its run directory beside the storage (a sweep's or a published
    search's trial_<n>) or where it ran (its run_dir attribute); None when neither has a readable one."""
    import json
    dirs = [Path(storage).parent / f"trial_{trial.number}"] if Path(storage).is_file() else []
    dirs += [Path(trial.user_attrs["run_dir"])] if trial.user_attrs.get("run_dir") else []
    for d in dirs:
        try:
            return json.loads((d / "stages.json").read_text())
        except (OSError, ValueError):  # not there, or cut short: the next place, else left out
            continue
    return None


def stage_split(study, storage: str) -> str:
    """A curriculum search's answer as the completed trials played it: the episodes each spent in
    each stage (its stages.json; caps and thresholds only bound them, an early promotion gives
    the rest to the next stage), by value, and Spearman's rho of the value against each stage's episodes."""
    import math
    done = completed(study)
    played = [(t, stages) for t in done if (stages := stages_of(t, storage))]
    names = list(dict.fromkeys(s["name"] for _, stages in played for s in stages))
    if len(names) < 2:
        return ""
    text = ("\nHow the completed trials spent their episodes, stage by stage (their stages.json), by value:\n\n"
            f"| trial | value | {' | '.join(names)} | promoted by |\n|---|---|{'---|' * len(names)}---|\n")
    spent = {n: [] for n in names}
    for t, stages in played:
        by = {s["name"]: s for s in stages}
        for n in names:
            spent[n].append(by[n]["episodes"] if n in by else 0)
        text += (f"| {t.number} | {t.value:.4f} | {' | '.join(str(spent[n][-1]) for n in names)} "
                 f"| {', '.join(s.get('promoted_by', '?') for s in stages[:-1]) or '-'} |\n")
    values = [t.value for t, _ in played]
    rhos = [rank_correlation(spent[n], values) for n in names]
    rhos = ["n/a" if math.isnan(r) else f"{r:.2f}" for r in rhos]
    text += f"| Spearman rho, episodes against value | - | {' | '.join(rhos)} | - |\n"
    if len(played) < len(done):
        text += f"\n{len(done) - len(played)} completed trials have no readable stages.json and are left out.\n"
    return text


def holds(run, params: dict) -> bool:
    """Whether a run's config holds every one of a trial's parameter values."""
    import math
    for key, value in params.items():
        text = run.flat.get(key.lstrip("+"))
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            if text != str(value):
                return False
            continue
        try:
            if not math.isclose(float(text), value, rel_tol=1e-9):
                return False
        except (TypeError, ValueError):
            return False
    return True


def validation(study, dirs: list) -> str:
    """The winner's curse, measured: each condition of a validation study (fresh seeds) by the
    metric the trials were ranked by (summary.json's objective), against the best trial's value;
    the condition whose config holds the best trial's parameters is marked."""
    import numpy as np

    from results import CompareError
    from results.load import find_runs, label_conditions
    from results.stats import bootstrap_ci
    runs = find_runs(dirs)
    done = [r for r in runs if r.status == "finished" and (r.summary or {}).get("objective") is not None]
    if not done:
        raise CompareError(f"--validation {' '.join(dirs)}: no finished runs in it")
    label_conditions(done)
    best = study.best_trial
    text = (f"\nOn fresh seeds ({', '.join(dirs)}): each condition's objective, the metric the trials were "
            f"ranked by, over its finished runs: mean [95% bootstrap CI over them], and the best trial "
            f"({best.number}, value {best.value:.4f}) minus it.\n\n| condition | runs | objective | best trial minus it |\n"
            "|---|---|---|---|\n")
    conditions = {}
    for r in done:
        conditions.setdefault(r.condition, []).append(r)
    fell = []
    for name, members in sorted(conditions.items()):
        x = [r.summary["objective"] for r in members]
        mean, (lo, hi) = float(np.mean(x)), bootstrap_ci(x)
        mine = all(holds(r, best.params) for r in members)
        if mine:
            fell.append((name, best.value - mean))
        mark = " (the best trial's values)" if mine else ""
        text += f"| {name}{mark} | {len(x)} | {mean:.3f} [{lo:.2f}, {hi:.2f}] | {best.value - mean:+.3f} |\n"
    if len(done) < len(runs):
        text += f"\n{len(runs) - len(done)} of the {len(runs)} runs are not finished and are left out.\n"
    text += ("".join(f"\nThe best trial's values (`{n}`) {'fell' if d >= 0 else 'rose'} by {abs(d):.3f} on fresh seeds.\n"
                     for n, d in fell)
             or "\nNo condition holds the best trial's values.\n")
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.optuna_report", description=__doc__.splitlines()[0])
    p.add_argument("storage", help="a sweep's optuna.journal, or an RDB URL (sqlite:///..., postgresql://...)")
    p.add_argument("--study", help="the study's name (default: the storage's only study)")
    p.add_argument("--top", type=int, default=5, help="best completed trials in best.md (5)")
    p.add_argument("--out", type=Path, required=True, help="a directory for the figures, trials.csv and best.md")
    p.add_argument("--validation", nargs="+", metavar="DIR",
                   help="a validation study's run directories (fresh seeds): each condition's objective against the best trial's")
    args = p.parse_args(argv)
    from config_error import ConfigError
    from results import CompareError
    try:
        if args.top < 1:
            raise ConfigError(f"--top {args.top}: must be >= 1")
        study = load_study(args.storage, args.study)
        fresh = validation(study, args.validation) if args.validation else ""
    except (ConfigError, CompareError) as e:
        print(f"optuna_report: error: {e}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    write_trials(study, args.out / "trials.csv")
    text = (best_table(study, args.top) + stage_split(study, args.storage) + compute_curve(study)
            + pruning_check(study) + fresh)
    (args.out / "best.md").write_text(text)
    print(text, end="")
    for line in figures(study, args.out):
        print(f"left out {line}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
