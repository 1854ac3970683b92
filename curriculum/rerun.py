"""Running a run again from its own saved config, whatever today's defaults are:

    python run.py rerun=docs/results/<study>/<run> [curriculum.episodes_scale=0.1 | <key>=<value> ...]
                  [hydra.run.dir=<new dir>]

The saved `.hydra/config.yaml` is read as the run made it; options it predates get the value
that reproduces it (experiment.INTRODUCED); `key=value` overrides apply on top (to run part of
its length, for example). It runs into a new directory (default runs/rerun/<date>/<time>, with
-2, -3 for further reruns started in the same second), so the published files are never
touched; `rerun.json` there names the source.

Before it starts, the rerun says what differs from the source's last sitting (provenance.json:
commit, libraries, instruction sets, threads); at its end, whether its rows match the source's,
or the first row that differs and which fingerprint does (MuJoCo, torch, or neither: the code).
"""
from __future__ import annotations

import itertools
import shlex
import time
from pathlib import Path
from typing import List, Optional, Tuple

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from config_error import ConfigError
from curriculum.checkpoint import CHECKPOINT, read as read_checkpoint
from curriculum.experiment import ExperimentConfig, TrialConfig, saved_node
from curriculum import provenance
from curriculum.kernels import made_cross_cpu
from curriculum.run_dir import RunDirError, read_rows, write_json


def rerun_config(source: str, overrides: List[str]) -> Tuple[ExperimentConfig, Optional[Path]]:
    """The source run's config with `overrides` applied, and the directory to run it in
    (None: no hydra.run.dir= was given, so fresh_dir() names one once the config is valid)."""
    src = Path(source)
    if not src.is_dir():
        raise RunDirError(f"rerun={source}: no such run directory")
    merged = saved_node(src, f"rerun={source}")
    if (src / CHECKPOINT).exists():  # the source's own record, checked as resume= checks it
        read_checkpoint(src / CHECKPOINT, f"rerun={source}")
    merged.trial = TrialConfig()  # a rerun is no trial: it never opens the storage its source names
    out = None
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep:
            raise ConfigError(f"rerun: {item!r} is not key=value")
        if key == "hydra.run.dir":
            out = Path(text)
            continue
        key = key.lstrip("+")
        if OmegaConf.select(merged, key, default="<absent>") == "<absent>" and not key.startswith("curriculum.stages."):
            raise ConfigError(f"rerun: {key}: no such option in the run's config")
        try:
            OmegaConf.update(merged, key, yaml.safe_load(text), force_add=key.startswith("curriculum.stages."))
        except OmegaConfBaseException as e:
            raise ConfigError(f"rerun: {item}: {str(e).splitlines()[0]}") from None
    if out is not None:
        if out.resolve() == src.resolve():
            raise RunDirError(f"rerun: {out} is the run itself; give a new hydra.run.dir=")
        check_unused(out)
    return OmegaConf.to_object(merged), out


def fresh_dir(root: Path = Path("runs/rerun")) -> Path:
    """A new directory <root>/<date>/<time>, made here: a second rerun started in the same
    second (two terminals, a script starting several) gets <time>-2, then -3, not the first's."""
    stamp = root / time.strftime("%Y-%m-%d/%H-%M-%S")
    stamp.parent.mkdir(parents=True, exist_ok=True)
    for n in itertools.count(1):
        out = stamp if n == 1 else stamp.with_name(f"{stamp.name}-{n}")
        try:
            out.mkdir()  # atomic: of two processes, one makes it and the other moves on
            return out
        except FileExistsError:
            continue


def check_unused(out: Path) -> None:
    if (out / "metrics.csv").exists():
        raise RunDirError(f"rerun: {out} already holds a run; give a new hydra.run.dir=")


def prepare(cfg: ExperimentConfig, out: Path, source: str, overrides: List[str]) -> None:
    """The new run directory's own record: its config and where it came from."""
    (out / ".hydra").mkdir(parents=True, exist_ok=True)
    (out / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.structured(cfg)))
    write_json(out / "rerun.json", {"source": str(source), "overrides": list(overrides)})


UNCOMPARED = ("wall_seconds",)  # the only column that depends on the machine's speed
COMPONENT = {"physics": "MuJoCo", "episode": "the scenarios' observations and events", "torch": "torch",
             "learning": "the learners' updates (torch and numpy)"}


def components(parts: List[str]) -> str:
    """The components that fingerprint entries such as ['physics/2v2', 'torch/ppo'] belong to: 'MuJoCo and torch'."""
    return " and ".join(sorted({COMPONENT[p.split("/")[0]] for p in parts}))


def _last(source: Path):
    sittings = provenance.read(source)
    return sittings[-1] if sittings else None


def before(source: Path, here: dict) -> List[str]:
    """What the rerun will differ in from the source's last sitting, as lines to print."""
    sittings = provenance.read(source)
    if not sittings:
        return [f"rerun: {source} records no provenance.json (made before runs recorded it): "
                "its commit, libraries and machine are unknown"]
    lines = []
    hosts = {(s.get("cpu", {}).get("model"), tuple(s.get("cpu", {}).get("flags", []))) for s in sittings}
    if len(hosts) > 1:
        mode = made_cross_cpu(provenance.run_config(source))
        lines.append(f"rerun: the source ran in {len(sittings)} sittings on {len(hosts)} kinds of CPU; "
                     + ("in the cross-CPU mode, so they computed alike; " if mode else
                        "each part computed on its own CPU's kernels; ") + "compared with its last")
    diffs = provenance.differences(sittings[-1], here)
    lines.append("rerun: same code, libraries, instruction sets and threads as the source: its rows should "
                 "match row for row" if not diffs else "rerun: differs from the source in: " + "; ".join(diffs))
    return lines + kernel_settings(sittings[-1], here, source)


def kernel_settings(source: dict, here: dict, where: Path) -> List[str]:
    """The line giving the command that reruns under the source sitting's kernel environment
    (MKL_CBWR, which pins MKL's code path, and the like: provenance.KERNEL_ENV), when this
    process's differs; none when they agree."""
    theirs, mine = source.get("environment") or {}, here.get("environment") or {}
    if theirs == mine:
        return []
    changes = [f"-u {k}" for k in sorted(mine) if k not in theirs] + \
        [f"{k}={shlex.quote(v)}" for k, v in sorted(theirs.items()) if mine.get(k) != v]
    return ["rerun: the source ran under other kernel settings; under the same: "
            f"env {' '.join(changes)} python run.py rerun={shlex.quote(str(Path(where).resolve()))}"]


def worktree_command(commit: str, source: Path) -> str:
    where = f"../stepwise-{commit[:12]}"
    return (f"git worktree add {where} {commit} && cd {where} && make install && "
            f".venv/bin/python run.py rerun={Path(source).resolve()}")


def _code_differs(source: dict, here: dict) -> bool:
    a, b = source.get("code") or {}, here.get("code") or {}
    return a.get("commit") != b.get("commit") or a.get("diff") != b.get("diff")


def after(source: Path, out: Path) -> List[str]:
    """Whether the rerun's metrics rows match the source's (as far as both go), and if not, why."""
    mine, theirs = read_rows(out / "metrics.csv"), read_rows(source / "metrics.csv")
    n = min(len(mine), len(theirs))
    columns = [c for c in (mine[0] if mine else {}) if c in (theirs[0] if theirs else {}) and c not in UNCOMPARED]
    differing = [i for i in range(n) if any(mine[i][c] != theirs[i][c] for c in columns)]
    if not differing:
        return [f"rerun: its {n} rows match the source's row for row ({len(columns)} columns each)"]
    i = differing[0]
    col = next(c for c in columns if mine[i][c] != theirs[i][c])
    lines = [f"rerun: row {i + 1} (episode {mine[i].get('episode')}) is the first that differs "
             f"({col} {theirs[i][col]} in the source, {mine[i][col]} here); {len(differing)} of {n} rows differ"]
    src, here = _last(source), _last(out)
    if src is None:
        return lines + ["rerun: the source records no provenance, so the cause cannot be named"]
    config = provenance.run_config(out)
    parts, _ = provenance.split_parts(provenance.fingerprint_parts(src, here), config)
    if parts:
        lines.append(f"rerun: the fingerprints differ in {', '.join(parts)}: {components(parts)} computes "
                     "differently on this machine or library set")
        lines += kernel_settings(src, here, source)
    elif unrecorded := provenance.split_parts(provenance.unrecorded_parts(src, here), config)[0]:
        lines.append(f"rerun: the fingerprint entries the source records agree, but it predates "
                     f"{', '.join(unrecorded)}: " + ("the code, or " if _code_differs(src, here) else "")
                     + "what those would see, differs")
    elif _code_differs(src, here):
        lines.append("rerun: the fingerprints agree, so the code is what differs")
    else:
        lines.append("rerun: code, libraries and fingerprints agree; what differs is not recorded (threads: "
                     + "; ".join(provenance.differences(src, here) or ["none"]) + ")")
    commit = (src.get("code") or {}).get("commit")
    if commit and commit != (here.get("code") or {}).get("commit"):
        lines.append(f"rerun: to rerun at the source's commit: {worktree_command(commit, source)}")
    return lines
