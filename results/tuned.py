"""A search's best trial as a config preset: an option of the group it tuned, on top of a base option.

    python -m results.tuned docs/results/search_ppo_env3 --group agent --base ppo --name ppo_tuned
    python run.py agent=ppo_tuned ...                     # the tuned values, the rest as agent=ppo

SOURCE is a sweep or published search directory (its optuna.journal or optuna.journal.gz), a
journal file or an RDB URL. The best completed trial (or --trial N) gives the parameters; every
one must lie under --group (`agent.lr`, `reward.terms.first_touch.weight`, ...). Writes
conf/<group>/<name>.yaml (--conf: another config directory, for run.py's
`hydra.searchpath=[file://<dir>]`): `defaults: [<base>, _self_]` and
the trial's values, with a header naming the study, the trial, its value and this command. A
tuned value is a result only once fresh seeds confirm it: validate the preset with a study whose
conditions are the preset and its base on seeds the search never ran (for search=ppo:
+experiment=validate_ppo_env3). An existing file is kept unless --force; a missing storage, an
unknown study or trial, a parameter outside the group or an unknown base is one line, exit 2.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from config_error import ConfigError
from results.optuna_report import load_study

ROOT = Path(__file__).resolve().parent.parent


def storage_of(source: str) -> str:
    """The storage a search directory holds (its journal, or the published .gz), else SOURCE itself."""
    if Path(source).is_dir():
        for name in ("optuna.journal", "optuna.journal.gz"):
            if (Path(source) / name).is_file():
                return str(Path(source) / name)
        raise ConfigError(f"{source}: no optuna.journal or optuna.journal.gz in it (give a search's directory, "
                          "a journal file or an RDB URL)")
    return source


def chosen_trial(study, number):
    from optuna.trial import TrialState
    if number is None:
        return study.best_trial
    for t in study.get_trials(deepcopy=False):
        if t.number == number:
            if t.state != TrialState.COMPLETE:
                raise ConfigError(f"trial {number} of study {study.study_name!r} is {t.state.name.lower()}, "
                                  "not complete")
            return t
    raise ConfigError(f"study {study.study_name!r} has no trial {number}")


def nested(params: dict, group: str) -> dict:
    """{'agent.lr': 1e-4, 'agent.epochs': 8} under group agent -> {'lr': 1e-4, 'epochs': 8}."""
    out: dict = {}
    for key, value in sorted(params.items()):
        head, _, rest = key.lstrip("+").partition(".")
        if head != group or not rest:
            raise ConfigError(f"parameter {key!r} is not under --group {group}; a preset holds one group's "
                              f"keys (this trial's: {', '.join(sorted(params))})")
        node = out
        *parents, leaf = rest.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def write(args) -> Path:
    conf = args.conf or ROOT / "conf"
    if not (ROOT / "conf" / args.group).is_dir():
        groups = sorted(p.name for p in (ROOT / "conf").iterdir() if p.is_dir())
        raise ConfigError(f"--group {args.group}: no such config group; allowed {', '.join(groups)}")
    options = sorted({p.stem for d in (ROOT / "conf", conf) for p in (d / args.group).glob("*.yaml")})
    if args.base not in options:
        raise ConfigError(f"--base {args.base}: no {args.group} option of that name; allowed {', '.join(options)}")
    if args.name == args.base:
        raise ConfigError(f"--name {args.name} is the base option itself; give the preset a name of its own")
    storage = storage_of(args.source)
    study = load_study(storage, args.study)
    trial = chosen_trial(study, args.trial)
    values = nested(trial.params, args.group)
    out = conf / args.group / f"{args.name}.yaml"
    if out.exists() and not args.force:
        raise ConfigError(f"{out} exists; give another --name, or --force to replace it")
    done = sum(t.state.name == "COMPLETE" for t in study.get_trials(deepcopy=False))
    header = (f"# {args.group}={args.name}: trial {trial.number} of Optuna study {study.study_name!r} "
              f"(value {trial.value:.4g}; {done} of {len(study.trials)} trials complete),\n"
              f"# {args.base}'s values elsewhere. From {storage}, written by `{args.command}`.\n"
              "# A tuned value is a result only once fresh seeds confirm it (docs/reference/tuning.md).\n")
    body = yaml.safe_dump({"defaults": [args.base, "_self_"], **values}, sort_keys=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(header + body)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.tuned", description=__doc__.splitlines()[0])
    p.add_argument("source", help="a search's directory (optuna.journal or .gz), a journal file or an RDB URL")
    p.add_argument("--group", required=True, help="the config group the search tuned (agent, reward, curriculum, ...)")
    p.add_argument("--base", required=True, help="the option the trials ran with (ppo, shaped, three_stage_budget, ...)")
    p.add_argument("--name", required=True, help="the new option's name: conf/<group>/<name>.yaml")
    p.add_argument("--study", help="the study's name (default: the storage's only study)")
    p.add_argument("--trial", type=int, help="this trial instead of the best")
    p.add_argument("--conf", type=Path, help="the config directory (default: the project's conf/)")
    p.add_argument("--force", action="store_true", help="replace an existing file")
    args = p.parse_args(argv)
    args.command = " ".join(["python -m results.tuned", *(sys.argv[1:] if argv is None else argv)])
    try:
        out = write(args)
    except ConfigError as e:
        print(f"tuned: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}: {args.group}={args.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
