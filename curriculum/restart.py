"""What a job finds in its run directory when a study is run again: nothing (start),
a finished run (skip it), or an interrupted one (resume it from its checkpoint).

A run is the same run if its config is: `digest` hashes the resolved config without
the keys that do not change results (threads, progress line, checkpoint spacing,
the sweep's trial link).
"""
from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

from omegaconf import OmegaConf

from curriculum.checkpoint import CHECKPOINT, load as load_checkpoint
from curriculum.run_dir import DONE, RunDirError
from curriculum.stages import LATER_STAGE_KEYS

# keys that do not change what a run computes: a job differing only in them is the same job
VOLATILE = ("resume", "progress", "checkpoint_every", "trial", "sim.nthread", "sim.torch_threads",
            "logger.views", "logger.tracking_uri", "logger.experiment", "logger.mode", "logger.entity")
# keys added after runs were published: at these defaults they are not part of a run's identity
LATER_KEYS = {"env.opponents": "still", "env.opponent_speed": 1.0, "eval.opponents": [],
              "opponent.agent": {}, "opponent.reward": "zero_sum", "opponent.schedule": "simultaneous",
              "opponent.team_change": 1000, "opponent.latest_ratio": 1.0, "opponent.snapshot_every": 10,
              "opponent.window": 10, "opponent.sampler": "uniform", "opponent.elo_k": 16.0,
              "opponent.anchors": [], "opponent.saved": None, "agent.fused": False,
              "sim.cross_cpu": False, "eval.final_evals": 1}
LATER_SECTIONS = ("opponent",)  # sections added later: left out of a run's identity when empty


def full_config(cfg) -> dict:
    """The run's config (an ExperimentConfig) as plain data."""
    return OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True)


def config_record(cfg) -> dict:
    """The config (an ExperimentConfig or full_config's dict) without the volatile keys."""
    tree = copy.deepcopy(cfg) if isinstance(cfg, dict) else full_config(cfg)
    for key in VOLATILE:
        *path, last = key.split(".")
        node = tree
        for p in path:
            node = node.get(p, {})
        node.pop(last, None)
    for key, default in LATER_KEYS.items():
        section, last = key.split(".")
        if tree.get(section, {}).get(last, default) == default:
            tree.get(section, {}).pop(last, None)
    for section in LATER_SECTIONS:
        if tree.get(section, None) == {}:
            del tree[section]
    for stage in (tree.get("curriculum", {}).get("stages") or {}).values():
        for key, default in LATER_STAGE_KEYS.items():  # a run from before these keys is the same run
            if key in stage and stage[key] == default:
                del stage[key]
    return tree


def digest(cfg) -> str:
    return hashlib.sha256(json.dumps(config_record(cfg), sort_keys=True, default=str).encode()).hexdigest()[:16]


def _differences(old: dict, new: dict, prefix: str = "") -> list:
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{k}.")
        elif a != b:
            out.append(f"{prefix}{k}: {a!r} -> {b!r}")
    return out


def previous(run_dir: Path, cfg):
    """("start", None), ("skip", summary) or ("resume", checkpoint) for this job's run_dir.
    A different config in the directory is an error naming the first differences."""
    run_dir = Path(run_dir)
    summary_path, ck_path = run_dir / "summary.json", run_dir / CHECKPOINT
    mine = digest(cfg)
    summary = None
    if summary_path.exists():
        try:
            summary = json.loads(summary_path.read_text())
        except json.JSONDecodeError:
            summary = None  # a damaged summary: the checkpoint decides
    if summary and summary.get("status") in DONE and summary.get("config_digest") == mine:
        return "skip", summary
    checkpoint = load_checkpoint(run_dir) if ck_path.exists() else None
    found = (checkpoint or {}).get("config_digest") or (summary or {}).get("config_digest")
    if found is not None and found != mine:
        if checkpoint is not None and "config" in checkpoint:
            changed = _differences(config_record(checkpoint["config"]), config_record(cfg))[:3]
        else:
            changed = []
        raise RunDirError(f"{run_dir} holds a run with a different config ({'; '.join(changed) or 'digest '+found}); "
                          "use another hydra.sweep.dir (or hydra.run.dir), or delete that run")
    if checkpoint is not None:
        return "resume", checkpoint
    if summary is not None and summary.get("status") in DONE:
        raise RunDirError(f"{summary_path} is from a run without a config digest; delete the run to redo it")
    return "start", None
