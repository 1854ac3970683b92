"""Run directories on disk -> Run records, and the conditions (config keys that differ) they form."""
from __future__ import annotations

import csv
import functools
import gzip
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from omegaconf import OmegaConf

from results import CompareError

# keys that are not part of a condition: seeds are what a condition is averaged over
NOT_CONDITION = ("seed", "trial.", "resume", "progress", "checkpoint_every", "sim.nthread", "sim.torch_threads")
NAMED_GROUPS = ("env", "reward", "curriculum", "agent")  # a group's `name` stands for its preset
MISSING = "<unset>"


@dataclass
class Run:
    path: Path
    config: dict  # the saved config, nested
    flat: Dict[str, str]  # dotted key -> value as text
    status: str  # finished | pruned | failed | unfinished
    summary: Optional[dict]
    evals: List[dict]
    stages: List[dict]
    condition: str = ""
    reason: Optional[str] = None
    trial: Optional[int] = None  # the Optuna trial number (trial.json) in a sweep
    _metrics: Optional[Dict[str, list]] = field(default=None, repr=False)

    def metrics(self) -> Dict[str, list]:
        """metrics.csv a column at a time (name -> values; a study's metrics are millions of
        cells, and a dict per row was most of compare.py's time): its whole rows with an
        episode number (a running job's last line may be half written)."""
        if self._metrics is None:
            columns = read_columns(self.path / "metrics.csv")
            keep = [isinstance(e, float) for e in columns.get("episode", [])]
            if not all(keep):
                columns = {k: [v for v, ok in zip(c, keep) if ok] for k, c in columns.items()}
            self._metrics = columns
        return self._metrics

    def episodes(self) -> int:
        """How many rows metrics() holds."""
        return len(self.metrics().get("episode", ()))


def checked(path: Path, max_bytes: int) -> Path:
    """path if it is a file of at most max_bytes inside its run directory (curriculum.run_dir.inside)."""
    from curriculum.run_dir import RunDirError, inside
    try:
        return inside(path, path.parent, "compare", max_bytes)
    except RunDirError as e:
        raise CompareError(str(e)) from None


def _reader(path: Path):
    """path open as text, or its gzip copy path.gz (published results, results/publish.py); None if neither."""
    from curriculum.run_dir import CSV_BYTES
    gz = path.with_name(path.name + ".gz")
    if path.exists():
        return open(checked(path, CSV_BYTES), newline="")
    return gzip.open(checked(gz, CSV_BYTES), "rt", newline="") if gz.exists() else None


def read_csv(path: Path) -> List[dict]:
    """path's rows (or its gzip copy's), numbers as floats."""
    f = _reader(path)
    if f is None:
        return []
    with f:
        return _rows(csv.reader(f))


def read_columns(path: Path) -> Dict[str, list]:
    """path's whole rows (or its gzip copy's) as columns, numbers as floats: header -> values."""
    f = _reader(path)
    if f is None:
        return {}
    with f:
        reader = csv.reader(f)
        header = next(reader, None) or []
        whole = [r for r in reader if len(r) == len(header)]
    return dict(zip(header, _columns(header, whole)))


def _rows(reader) -> List[dict]:
    """csv.DictReader's rows with numbers as floats, converted a column at a time. A row of
    another length (a running job's half-written last line) is what DictReader makes of it:
    missing fields None, extra ones a list under None."""
    header = next(reader, None)
    if header is None:
        return []
    lines = [r for r in reader if r]  # DictReader skips blank lines
    whole = [r for r in lines if len(r) == len(header)]
    converted = iter(dict(zip(header, values)) for values in zip(*_columns(header, whole)))
    out = []
    for r in lines:
        if len(r) == len(header):
            out.append(next(converted))
        else:
            row = {k: _number(v) for k, v in zip(header, r)}
            row.update({k: None for k in header[len(r):]})
            if len(r) > len(header):
                row[None] = r[len(header):]
            out.append(row)
    return out


def _columns(header: list, whole: list) -> List[list]:
    """The cells of whole rows (each as long as header) a column at a time, numbers as floats."""
    return [_column(c) for c in zip(*whole)] if whole else [[] for _ in header]


def _column(cells: tuple) -> list:
    try:
        return [float(c) for c in cells]
    except ValueError:  # text in the column: each distinct cell once (a text column holds a few names)
        values = {c: _number(c) for c in set(cells)}
        return [values[c] for c in cells]


def write_csv(path: Path, columns: List[str], rows: List[dict]) -> None:
    """A table compare.py writes beside results.md (keys of a row not in columns are left out)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def _number(text: str):
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def flatten(tree, prefix: str = "") -> Dict[str, str]:
    out = {}
    if isinstance(tree, dict) and tree:
        for k, v in tree.items():
            out.update(flatten(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = json.dumps(tree) if isinstance(tree, (list, dict)) else str(tree)
    return out


def _read_json(path: Path, default):
    """A run's JSON file, of default's type (a dict or a list); default if it is absent."""
    from curriculum.run_dir import JSON_BYTES
    if not path.exists():
        return default
    try:
        value = json.loads(checked(path, JSON_BYTES).read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CompareError(f"{path} is corrupt: {e}") from None
    if not isinstance(value, dict if default is None else type(default)):
        raise CompareError(f"{path} holds a {type(value).__name__}, not a "
                           f"{'dict' if default is None else type(default).__name__}")
    return value


@functools.lru_cache(maxsize=1)
def _defaults():
    """ExperimentConfig's defaults as a plain (untyped, open) config: built once per process."""
    from curriculum.experiment import ExperimentConfig
    return OmegaConf.create(OmegaConf.to_container(OmegaConf.structured(ExperimentConfig)))


def with_defaults(config) -> dict:
    """The run's config with the options added to stepwise since it was made: at the value that
    reproduces it where a default changed behaviour (experiment.INTRODUCED), else at their
    defaults, so an old run does not differ from a new one by a key it never had."""
    from curriculum.experiment import fill_introduced
    from curriculum.stages import LATER_STAGE_KEYS
    config = OmegaConf.create(OmegaConf.to_container(config)) if config is not None else OmegaConf.create()
    fill_introduced(config)
    out = OmegaConf.to_container(OmegaConf.merge(_defaults(), config), resolve=False)
    for stage in (out.get("curriculum", {}).get("stages") or {}).values():  # stages are a free mapping
        for key, default in LATER_STAGE_KEYS.items():
            stage.setdefault(key, default)
    return out


def chosen_presets(path: Path, flat: Dict[str, str]) -> Dict[str, str]:
    """A named group's option as the job chose it (`agent=ppo_tuned` in .hydra/overrides.yaml)
    where that is not the option's `name`: a preset extending another (results.tuned writes
    them) keeps its base's name, and is read by its own."""
    import yaml
    from curriculum.run_dir import CONFIG_BYTES, RunDirError, inside
    try:
        items = yaml.safe_load(inside(path / ".hydra" / "overrides.yaml", path, "compare", CONFIG_BYTES).read_text())
    except (RunDirError, yaml.YAMLError, UnicodeDecodeError):
        return {}  # none (a run made without Hydra's multirun) or unreadable: the config's names stand
    out = {}
    for item in items if isinstance(items, list) else []:
        key, sep, option = str(item).partition("=")
        key = key.lstrip("+")
        if sep and key in NAMED_GROUPS and option != flat.get(f"{key}.name"):
            out[f"{key}.name"] = option
    return out


def load_run(path: Path) -> Run:
    from curriculum.experiment import load_yaml
    from curriculum.run_dir import CONFIG_BYTES, RunDirError, inside
    try:
        config = with_defaults(load_yaml(inside(path / ".hydra" / "config.yaml", path, "compare", CONFIG_BYTES),
                                         "compare"))
    except RunDirError as e:
        raise CompareError(str(e)) from None
    except Exception as e:  # a hand-edited file with values of the wrong kind
        raise CompareError(f"{path}/.hydra/config.yaml cannot be read: {e}") from None
    summary = _read_json(path / "summary.json", None)
    stages = _read_json(path / "stages.json", [])
    evals = read_csv(path / "eval.csv")
    complete = [all(isinstance(row.get(k), float) for k in ("episode", "final_stage_episode", "success_rate"))
                for row in evals]
    if summary is None and complete and not complete[-1]:
        evals, complete = evals[:-1], complete[:-1]  # a running job's last line may be half written
    if not all(complete):
        i = complete.index(False)
        raise CompareError(f"{path}/eval.csv line {i + 2} is not a complete evaluation row: {evals[i]}")
    flat = {k: v for k, v in flatten(config).items() if not k.startswith(NOT_CONDITION)}
    flat.update(chosen_presets(path, flat))
    trial = _read_json(path / "trial.json", {}).get("number")
    return Run(path=path, config=config, flat=flat, status=summary["status"] if summary else "unfinished",
               summary=summary, evals=evals, stages=stages,
               reason=summary.get("reason") if summary else None, trial=trial)


def run_dirs(root: Path) -> List[Path]:
    """The run directories below root (each holds .hydra/config.yaml), sorted."""
    return sorted(c.parent.parent for c in Path(root).rglob(".hydra/config.yaml"))


def find_runs(paths: List[str]) -> List[Run]:
    runs = []
    for p in map(Path, paths):
        if not p.is_dir():
            raise CompareError(f"{p}: no such directory; give run or sweep directories (e.g. runs/multirun/<date>/<time>)")
        found = run_dirs(p)
        if not found:
            raise CompareError(f"{p}: no runs in it (a run directory holds .hydra/config.yaml)")
        runs += [load_run(d) for d in found]
    return runs


def final_task(run: Run) -> dict:
    """What evaluation measures: the env with the last stage's overrides, and the eval settings."""
    env = dict(run.config.get("env", {}))
    stages = list((run.config.get("curriculum", {}).get("stages") or {}).values())
    if stages:
        env.update(stages[-1].get("env") or {})
        tasks = list((stages[-1].get("tasks") or {}).values())
        if tasks:  # evaluation plays the final stage's last task
            env.update((tasks[-1] or {}).get("env") or {})
    env.pop("name", None)
    env.pop("history_obs", None)  # what the learner sees, not what the task is
    env.setdefault("opponents", "still")  # runs from before opponents/ played still defenders
    env.setdefault("opponent_speed", 1.0)
    ev = run.config.get("eval", {})
    task = {"env": env, "eval.episodes": ev.get("episodes"), "eval.greedy": ev.get("greedy")}
    if ev.get("opponents"):  # a panel: evaluation plays its members, not the final task's defenders
        env.pop("opponents"), env.pop("opponent_speed")
        task["eval.opponents"] = ev["opponents"]
    return task


def check_same_task(runs: List[Run]) -> None:
    tasks = {}
    for r in runs:
        tasks.setdefault(json.dumps(final_task(r), sort_keys=True, default=str), []).append(r)
    if len(tasks) > 1:
        groups = list(tasks.values())
        a, b = flatten(final_task(groups[0][0])), flatten(final_task(groups[1][0]))
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        raise CompareError(f"the runs are evaluated on different final tasks ({', '.join(diff)} differ, e.g. "
                           f"{groups[0][0].path} and {groups[1][0].path}), so their success rates are not "
                           "comparable; compare them separately or pass --mixed-tasks")


def _short(text: str) -> str:
    """Sampled floats such as 0.6888544124971352 are shown with 4 significant digits."""
    try:
        value = float(text)
    except ValueError:
        return text
    return text if "." not in text or len(text) <= 6 else f"{value:.4g}"


def label_conditions(runs: List[Run]) -> List[str]:
    """Set run.condition from the keys whose values differ between runs; return those keys.
    A named group that differs (curriculum=none vs three_stage) is shown by its name only,
    plus those of its keys that also differ between runs of the same preset."""
    keys = sorted(set().union(*(r.flat for r in runs)))
    differing = [k for k in keys if len({r.flat.get(k, MISSING) for r in runs}) > 1]
    named = [g for g in NAMED_GROUPS if f"{g}.name" in differing]
    shown = []
    for k in differing:
        group = k.split(".")[0]
        if group in named and k != f"{group}.name":
            by_preset = {}
            for r in runs:
                by_preset.setdefault(r.flat.get(f"{group}.name"), set()).add(r.flat.get(k, MISSING))
            if all(len(v) == 1 for v in by_preset.values()):
                continue
        shown.append(k)
    for r in runs:
        parts = [f"{k.removesuffix('.name')}={_short(r.flat.get(k, MISSING))}" for k in shown]
        r.condition = " ".join(parts) if parts else "all runs"
    return shown
