"""Running a run again from its own saved config, whatever today's defaults are:

    python run.py rerun=docs/results/<study>/<run> [curriculum.episodes_scale=0.1 | <key>=<value> ...]
                  [hydra.run.dir=<new dir>]

The saved `.hydra/config.yaml` is read as the run made it; options it predates get the value
that reproduces it (experiment.INTRODUCED); `key=value` overrides apply on top (to run part of
its length, for example). It runs into a new directory (default runs/rerun/<date>/<time>),
so the published files are never touched; `rerun.json` there names the source.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import List, Tuple

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from config_error import ConfigError
from curriculum.experiment import ExperimentConfig, saved_node
from curriculum.run_dir import RunDirError, write_json


def rerun_config(source: str, overrides: List[str]) -> Tuple[ExperimentConfig, Path]:
    """The source run's config with `overrides` applied, and the directory to run it in."""
    src = Path(source)
    if not src.is_dir():
        raise RunDirError(f"rerun={source}: no such run directory")
    merged = saved_node(src, f"rerun={source}")
    out = Path(time.strftime("runs/rerun/%Y-%m-%d/%H-%M-%S"))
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
    if out.resolve() == src.resolve():
        raise RunDirError(f"rerun: {out} is the run itself; give a new hydra.run.dir=")
    check_unused(out)
    return OmegaConf.to_object(merged), out


def check_unused(out: Path) -> None:
    if (out / "metrics.csv").exists():
        raise RunDirError(f"rerun: {out} already holds a run; give a new hydra.run.dir=")


def prepare(cfg: ExperimentConfig, out: Path, source: str, overrides: List[str]) -> None:
    """The new run directory's own record: its config and where it came from."""
    (out / ".hydra").mkdir(parents=True, exist_ok=True)
    (out / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.structured(cfg)))
    write_json(out / "rerun.json", {"source": str(source), "overrides": list(overrides)})
