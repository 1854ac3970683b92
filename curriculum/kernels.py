"""The cross-CPU mode (sim.cross_cpu=true): MKL's cross-vendor code branch for the process.

MKL picks its matrix-product kernels per CPU maker unless MKL_CBWR pins a branch, and only
COMPATIBLE is documented to compute the same on Intel and AMD CPUs (docs/reference/run.md,
"Across machines"). MKL reads the variable once, at its first call, so a run sets it before it
computes anything, and a process keeps what its first run set: a later run in the same process
(a multirun's next job) that needs another branch is refused, not silently run on the wrong one.
Child processes (joblib's workers, a rerun's) inherit the variable."""
from __future__ import annotations

import os
from typing import Optional

from config_error import ConfigError

BRANCH = "COMPATIBLE"
_first: Optional[str] = None  # MKL_CBWR as this process's first run left it ("" for unset)


def pin(cross_cpu: bool) -> None:
    """Before a run's first computation: set MKL_CBWR for sim.cross_cpu, or refuse."""
    global _first
    have = os.environ.get("MKL_CBWR", "")
    if cross_cpu and have not in ("", BRANCH):
        raise ConfigError(f"sim.cross_cpu=true needs MKL_CBWR={BRANCH} (or unset), but the environment sets "
                          f"MKL_CBWR={have}")
    if _first is None:
        if cross_cpu:
            os.environ["MKL_CBWR"] = BRANCH
        _first = os.environ.get("MKL_CBWR", "")
    elif cross_cpu and _first != BRANCH:
        raise ConfigError("sim.cross_cpu=true after a run in this process without it: MKL reads MKL_CBWR once, "
                          "at its first call; run the two in separate processes (separate commands, or "
                          "hydra/launcher=joblib)")


def made_cross_cpu(config) -> bool:
    """Whether a run of `config` (its saved config as plain data or a DictConfig; None: unknown)
    ran in the cross-CPU mode."""
    return bool(((config or {}).get("sim") or {}).get("cross_cpu"))


def pin_for_runs(configs) -> None:
    """Before playing finished runs' policies (results.probe, results.crossplay): the mode when
    any of them was made in it, so their forward passes compute alike on every CPU kind, as their
    runs did; otherwise MKL's branch is left as the environment sets it."""
    if any(made_cross_cpu(c) for c in configs):
        pin(True)
