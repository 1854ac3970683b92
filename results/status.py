"""Where a study stands: every job its sweep would run, with how far it got and how long the rest takes.

    python -m results.status +experiment=paper_env3 agent=ppo        # the jobs `run.py -m` runs
    python -m results.status +experiment=paper_env3 hydra.sweep.dir=docs/results/env3_full

It takes the overrides `python run.py -m` takes and lists the same jobs (Hydra's basic sweeper:
comma lists and range()), each with its run directory's state: finished (or pruned, failed),
running (the pid holding its lock), stopped (its checkpoint's episode: the rows after it are
replayed on resume) or not started. A job's pace is its episodes per minute of its own wall time
over its last 1000 episodes (the median of their 100-episode stretches, so a pause, SIGSTOP or a
machine asleep, does not read as a slow job); a job without rows is given the median pace of its condition's
other seeds, or of the whole study's jobs if none has rows. Nothing is
written and no lock is taken, so it is safe beside a running study.

    python -m results.status search=ppo hydra.sweep.dir=runs/search_ppo_env3   # an Optuna search

With the Optuna sweeper it lists the search's trials from its storage instead (the journal file
in the sweep directory, or the storage URL given): each trial's state, value and run directory
(its episodes, last evaluation and pace; a trial Optuna holds as running whose directory no live
process holds is an orphan the next sweeper adopts and resumes), the best trial, and the hours
left: running trials to their planned end (pruning may end them sooner) and each trial not yet
asked (up to `n_trials`) at the mean wall time of the finished ones (the mean, since the sum is
what is estimated: a pruner stops most trials early, and their median would undercount the rest).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional

ROOT = Path(__file__).resolve().parent.parent
PACE_WINDOW = 1000  # episodes the pace is measured over
PACE_STRETCH = 100  # ... as the median of its stretches of this many episodes


@dataclass
class Job:
    name: str  # the run directory's name (hydra.job.override_dirname)
    path: Path
    planned: int  # episodes the curriculum runs at most (threshold stages may end sooner)
    state: str = "not started"
    episodes: int = 0  # rows in metrics.csv
    resume_from: int = 0  # episodes a restart keeps (the checkpoint's; all of them when finished)
    last_eval: Optional[float] = None
    pace: Optional[float] = None  # episodes per minute of the job's own wall time
    wall_seconds: Optional[float] = None  # a finished job's, from its summary.json

    @property
    def left(self) -> int:
        if self.state in ("finished", "pruned", "failed"):
            return 0
        # a running job goes on from where it is; a stopped one from its checkpoint
        return self.planned - (self.episodes if self.state.startswith("running") else self.resume_from)


class StatusError(ValueError):
    """The overrides do not name a study: the message says what is wrong."""


def parse(overrides: List[str]):
    from hydra.core.override_parser.overrides_parser import OverridesParser
    try:
        return OverridesParser.create().parse_overrides(list(overrides))
    except Exception as e:  # hydra's OverrideParseException, with a caret under the bad character
        raise StatusError(" ".join(str(e).split())) from None


def sweep_config(overrides: List[str]):
    """The config the sweep composes from the overrides that are not sweeps (its sweeper, its params)."""
    return compose([o.input_line for o in parse(overrides) if not o.is_sweep_override()])


def sweeper_kind(cfg) -> str:
    target = str(cfg.hydra.sweeper.get("_target_", ""))
    if "BasicSweeper" in target:
        return "grid"
    if "stepwise_optuna_sweeper" in target:
        return "optuna"
    raise StatusError(f"hydra.sweeper is {target}: status lists a grid's jobs (the basic sweeper) "
                      "or an Optuna search's trials (hydra/sweeper=optuna, search=...)")


def sweep_jobs(overrides: List[str], cfg) -> List[List[str]]:
    """Each job's overrides, in the order Hydra's basic sweeper launches them: the study's
    sweeper params, then the command line's overrides (a key given twice keeps the last)."""
    given = parse(overrides)
    params = [f"{k}={v}" for k, v in (cfg.hydra.sweeper.params or {}).items()]
    choices = {}
    for o in parse(params) + given:
        key = o.get_key_element()
        values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
        choices[key] = [f"{key}={v}" for v in values]
    jobs = [[]]
    for options in choices.values():
        jobs = [job + [o] for job in jobs for o in options]
    return jobs


def compose(overrides: List[str]):
    """The config `python run.py` would compose from overrides (inside configs())."""
    from hydra import compose as hydra_compose
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException
    try:
        return hydra_compose(config_name="config", overrides=list(overrides), return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as e:
        # Hydra's message: a line, then "Available options in 'group':" and one option a line
        text = str(e).split("Config search path")[0]
        head, _, options = text.partition("Available options")
        options = [o.strip() for o in options.splitlines()[1:] if o.strip()]
        raise StatusError(" ".join(head.split()) + (f"; allowed: {', '.join(options)}" if options else "")) from None


def configs():
    """Hydra's config search path set to conf/, for compose()."""
    from hydra import initialize_config_dir

    from curriculum.experiment import register_schema
    register_schema()
    return initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3")


def job_of(overrides: List[str]) -> Job:
    """A job's run directory and planned episodes, from its composed config (or, once the run
    exists, the config it saved, which a later change of defaults does not alter)."""
    from omegaconf import OmegaConf

    from curriculum.experiment import ExperimentConfig, saved_config
    from curriculum.stages import planned_episodes
    from omegaconf.errors import OmegaConfBaseException
    cfg = compose(overrides)
    try:
        path = Path(cfg.hydra.sweep.dir) / cfg.hydra.sweep.subdir
    except OmegaConfBaseException:  # the default subdir is the job's number, known only to a launch
        raise StatusError("hydra.sweep.subdir names jobs by their launch number, which status cannot know: "
                          "give a study (+experiment=...), whose jobs are named by their overrides") from None
    if (path / ".hydra" / "config.yaml").exists():
        exp = saved_config(path, f"status: {path}")
    else:
        node = OmegaConf.merge(OmegaConf.structured(ExperimentConfig), {k: v for k, v in cfg.items() if k != "hydra"})
        exp = OmegaConf.to_object(node)
    return Job(name=path.name, path=path, planned=planned_episodes(exp.curriculum))


def pace(rows: list) -> Optional[float]:
    """Episodes per minute of wall time over rows: the median over stretches of PACE_STRETCH
    episodes (a stretch holding a pause is one outlier), or over all of them if fewer."""
    ends = list(range(0, len(rows), PACE_STRETCH)) + [len(rows) - 1]
    stretches = [(rows[a], rows[b]) for a, b in zip(ends, ends[1:]) if b - a >= min(PACE_STRETCH, len(rows) - 1)]
    paces = [60 * (b["episode"] - a["episode"]) / (b["wall_seconds"] - a["wall_seconds"])
             for a, b in stretches if b["wall_seconds"] > a["wall_seconds"]]
    return statistics.median(paces) if paces else None


def read_state(job: Job) -> Job:
    """job with what its run directory holds (read only)."""
    from results.load import read_csv
    summary = job.path / "summary.json"
    rows = read_csv(job.path / "metrics.csv")
    rows = [r for r in rows if isinstance(r.get("episode"), float) and isinstance(r.get("wall_seconds"), float)]
    job.episodes = int(rows[-1]["episode"]) if rows else 0
    evals = [r for r in read_csv(job.path / "eval.csv") if isinstance(r.get("success_rate"), float)]
    job.last_eval = evals[-1]["success_rate"] if evals else None
    job.pace = pace(rows[-PACE_WINDOW:])
    if summary.exists():
        done = json.loads(summary.read_text())
        job.state, job.wall_seconds = done.get("status", "finished"), done.get("wall_seconds")
        job.resume_from = job.episodes
        return job
    job.resume_from = checkpoint_episodes(job.path)
    pid = holder(job.path)
    if pid is not None:
        job.state = f"running (pid {pid})"
    elif rows or job.resume_from:
        job.state = "stopped"
    return job


def checkpoint_episodes(run_dir: Path) -> int:
    """Episodes the run's checkpoint accounts for (0 without one); a bad checkpoint is
    RunDirError, as for resume= (checkpoints are renamed into place, never half written)."""
    from curriculum.checkpoint import CHECKPOINT, read
    path = run_dir / CHECKPOINT
    if not path.exists():
        return 0
    return read(path, "status")["progress"]["episodes"]


def holder(run_dir: Path) -> Optional[int]:
    """The pid in run_dir's lock file if that process is alive on this machine. The lock itself is
    not tried: holding it for an instant could make a lane that starts the job then skip it."""
    from curriculum.run_dir import LOCK
    try:
        pid = int((run_dir / LOCK).read_text().split()[0])
        os.kill(pid, 0)
    except (OSError, ValueError, IndexError):
        return None
    cmdline = Path(f"/proc/{pid}/cmdline")
    return pid if not cmdline.exists() or b"python" in cmdline.read_bytes() else None


def condition(job: Job) -> str:
    return ",".join(kv for kv in job.name.split(",") if not kv.startswith("seed="))


def table(jobs: List[Job], lanes: int) -> str:
    paces = [j.pace for j in jobs if j.pace]
    typical = statistics.median(paces) if paces else None
    by_condition = {}
    for j in jobs:
        if j.pace:
            by_condition.setdefault(condition(j), []).append(j.pace)
    lines = ["| job | state | episodes | restart from | planned | last eval | pace (ep/min) | left (h) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    hours = 0.0
    for j in jobs:
        pace = j.pace or statistics.median(by_condition.get(condition(j), [typical or 0])) or None
        h = j.left / pace / 60 if j.left and pace else 0.0
        hours += h
        lines.append(f"| {j.name} | {j.state} | {j.episodes} | {j.resume_from} | {j.planned} | "
                     f"{'-' if j.last_eval is None else f'{j.last_eval:.3f}'} | "
                     f"{'-' if not j.pace else f'{j.pace:.1f}'} | {f'{h:.3g}' if j.left and pace else '-'} |")
    counts = {}
    for j in jobs:
        key = "running" if j.state.startswith("running") else j.state
        counts[key] = counts.get(key, 0) + 1
    left = sum(j.left for j in jobs)
    summary = f"{len(jobs)} jobs: " + ", ".join(f"{n} {s}" for s, n in counts.items())
    summary += f"; {left} episodes left"
    if left and typical:
        summary += f", about {hours:.1f} h of one core ({hours / lanes:.1f} h on {lanes} lanes)"
    elif left:
        summary += " (no pace yet: no job has rows)"
    return "\n".join(lines + ["", summary])


def search_table(cfg, lanes: int) -> str:
    """An Optuna search's trials, from its storage (read only), as a table and a summary line."""
    import optuna

    from curriculum.experiment import saved_config
    from curriculum.stages import planned_episodes
    from results.optuna_report import read_storage
    sweep = Path(cfg.hydra.sweep.dir)
    sc = cfg.hydra.sweeper
    storage = sc.storage or str(sweep / "optuna.journal")
    url = "://" in storage
    file = storage.split("sqlite:///", 1)[1] if storage.startswith("sqlite:///") else storage
    if file != storage or not url:  # a file that is not there: said, not created
        if not Path(file).exists():
            return f"{storage}: no such storage yet, so no trial of {sc.study_name!r} has started (n_trials {sc.n_trials})"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        study = optuna.load_study(study_name=sc.study_name, storage=read_storage(storage, url))
    except KeyError:
        raise StatusError(f"{storage} holds no study named {sc.study_name!r}") from None
    trials = study.trials
    lines = ["| trial | state | value | episodes | planned | last eval | pace (ep/min) | left (h) | wall (h) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    hours, walls, counts = 0.0, [], {}
    for t in trials:
        job = Job(name=f"trial_{t.number}", path=sweep / f"trial_{t.number}", planned=0)
        if (job.path / ".hydra" / "config.yaml").exists():
            job.planned = planned_episodes(saved_config(job.path, f"status: {job.path}").curriculum)
            read_state(job)
        state = t.state.name.lower()
        if t.state == optuna.trial.TrialState.RUNNING:
            state = job.state if job.state != "not started" else "running (no rows yet)"
            state = "orphaned (stopped: the next sweeper resumes it)" if state == "stopped" else state
        wall = job.wall_seconds
        if wall and t.state.is_finished():
            walls.append(wall / 3600)
        left = job.left / job.pace / 60 if not t.state.is_finished() and job.planned and job.pace else None
        hours += left or 0.0
        counts[state.split(" (")[0]] = counts.get(state.split(" (")[0], 0) + 1
        value = "-" if t.value is None else f"{t.value:.4g}"
        lines.append(f"| {t.number} | {state} | {value} | {job.episodes} | {job.planned or '-'} | "
                     f"{'-' if job.last_eval is None else f'{job.last_eval:.3f}'} | "
                     f"{'-' if not job.pace else f'{job.pace:.1f}'} | {'-' if left is None else f'{left:.3g}'} | "
                     f"{'-' if not wall else f'{wall / 3600:.3g}'} |")
    unasked = max(0, sc.n_trials - len(trials))
    text = (f"{sweep}: study {sc.study_name!r}, {len(trials)} of {sc.n_trials} trials: "
            + (", ".join(f"{n} {s}" for s, n in counts.items()) or "none yet"))
    done = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    if done and len(study.directions) == 1:
        best = study.best_trial
        text += f"; best value {best.value:.4g} (trial {best.number})"
    if walls:
        hours += unasked_hours(walls, unasked)
        text += f"; about {hours:.1f} h of one core left ({hours / lanes:.1f} h on {lanes} lanes)"
    elif unasked or any(not t.state.is_finished() for t in trials):
        text += "; no trial has finished yet, so no estimate of the hours left"
    return "\n".join(lines + ["", text])


def unasked_hours(walls: List[float], unasked: int) -> float:
    """Hours of one core the trials not yet asked take, each at the finished ones' mean wall hours:
    a sum's estimate is the mean (the median of mostly pruned trials would count the rest as pruned)."""
    return unasked * statistics.mean(walls)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.status", description=__doc__.splitlines()[0])
    p.add_argument("overrides", nargs="+", help="what `python run.py -m` is given, e.g. +experiment=paper_env3")
    p.add_argument("--lanes", type=int, default=2, help="jobs run at a time, for the wall-time estimate (default 2)")
    args = p.parse_args(argv)
    if args.lanes < 1:
        print(f"status: error: --lanes {args.lanes}: must be at least 1", file=sys.stderr)
        return 2
    os.environ.setdefault("MUJOCO_GL", "disable")
    from config_error import ConfigError
    from curriculum.run_dir import RunDirError
    try:
        with configs():
            cfg = sweep_config(args.overrides)
            if sweeper_kind(cfg) == "optuna":
                print(search_table(cfg, args.lanes))
                return 0
            jobs = [read_state(job_of(o)) for o in sweep_jobs(args.overrides, cfg)]
    except (StatusError, ConfigError, RunDirError) as e:
        print(f"status: error: {e}", file=sys.stderr)
        return 2
    sweep = jobs[0].path.parent
    print(f"{sweep}\n" if sweep.is_dir() else f"{sweep}: no such directory yet, so no job has started\n")
    print(table(jobs, args.lanes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
