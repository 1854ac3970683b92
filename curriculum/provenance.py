"""provenance.json: what made a run. One entry per sitting (a resumed run appends one), each with
the code (commit, dirty flag, the diff of tracked files and of untracked configs and modules
when dirty), the libraries that change results, the CPU and the instruction sets its kernels
are chosen by, thread counts, the host, environment variables that steer numerical kernels, and
this machine's fingerprint (curriculum/fingerprint.py). summary.json repeats the last sitting without its diff.

The fingerprint takes a few seconds; it is a function of everything else recorded here, so it
is kept in $XDG_CACHE_HOME/stepwise (default ~/.cache/stepwise) under a digest of those fields
and computed once per machine, code and library set.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import socket
import subprocess
import time
from importlib import metadata
from pathlib import Path
from typing import List, Optional

from curriculum.run_dir import CONFIG_BYTES, JSON_BYTES, RunDirError, inside, write_json

ROOT = Path(__file__).resolve().parents[1]
FILE = "provenance.json"
PACKAGES = ("mujoco", "dm_control", "torch", "numpy", "hydra-core", "omegaconf", "optuna")
FLAG_PREFIXES = ("avx", "amx", "fma", "f16c", "sse4", "bmi")  # the flags kernels dispatch on
KERNEL_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS",
              "ONEDNN_MAX_CPU_ISA", "DNNL_MAX_CPU_ISA", "ATEN_CPU_CAPABILITY", "OPENBLAS_CORETYPE",
              "NPY_DISABLE_CPU_FEATURES", "MUJOCO_GL")


def _git(root: Path, *args) -> Optional[str]:
    try:
        res = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return res.stdout if res.returncode == 0 else None


RESULTS = ":(top,exclude)docs/results"  # published runs are what runs make, not what makes them
# Untracked files a run can be made of though no commit holds them: a config Hydra composes (a
# preset results.tuned wrote, not yet committed) and a module the code imports
MADE_OF = (":(top)conf", ":(top,glob)**/*.py")


def code(root: Path = ROOT) -> dict:
    """The commit checked out at root, whether the code differs from it, and how: the diff of
    tracked files, then each untracked config or module (MADE_OF) as a new file, whose names
    `untracked` lists. Files under docs/results are left out: a study publishing into its own
    checkout (continue_studies.sh does, every 15 minutes) would otherwise mark every later run
    dirty with its own results."""
    commit = _git(root, "rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None, "diff": None, "note": f"{root} is not a git checkout"}
    diff = _git(root, "diff", "HEAD", "--no-color", "--", RESULTS) or ""
    listed = _git(root, "ls-files", "--others", "--exclude-standard", "-z", "--", *MADE_OF, RESULTS) or ""
    untracked = sorted(p for p in listed.split("\0") if p)
    diff += "".join(new_file(root, p) for p in untracked)
    return {"commit": commit.strip(), "dirty": bool(diff), "diff": diff or None} \
        | ({"untracked": untracked} if untracked else {})


def new_file(root: Path, path: str) -> str:
    """An untracked file as git would show it added."""
    text = (Path(root) / path).read_text(errors="replace")
    body = "".join("+" + line for line in text.splitlines(keepends=True))
    return (f"diff --git a/{path} b/{path}\nnew file (untracked)\n--- /dev/null\n+++ b/{path}\n"
            f"@@ -0,0 +1,{len(text.splitlines())} @@\n{body}" + ("" if not text or text.endswith("\n") else "\n"))


def cpu() -> dict:
    """The CPU's model and the instruction-set flags that select numerical kernels (Linux)."""
    fields = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())  # the first CPU's; the others are alike
    except OSError:
        pass
    import torch
    return {"model": fields.get("model name") or platform.processor() or None,
            "flags": sorted(f for f in fields.get("flags", "").split() if f.startswith(FLAG_PREFIXES)),
            "torch_capability": torch.backends.cpu.get_cpu_capability(), "machine": platform.machine()}


def packages() -> dict:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def machine_fingerprint(fields: dict, mujoco_threads: int, torch_threads: int, cached: bool = True) -> dict:
    """fingerprint.fingerprint() with the run's thread counts (torch's results depend on its
    thread count), from the cache when the same fields computed it before (and `cached`)."""
    key = hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:24]
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "stepwise" / f"fingerprint-{key}.json"
    try:
        if cached:
            return json.loads(cache.read_text())
    except (OSError, ValueError):
        pass
    import torch

    from curriculum.fingerprint import fingerprint
    before = torch.get_num_threads()
    torch.set_num_threads(torch_threads)
    try:
        found = fingerprint(mujoco_threads)
    finally:
        torch.set_num_threads(before)
    try:
        write_json(cache, found)
    except OSError:
        pass  # a read-only home: computed again next time
    return found


def collect(mujoco_threads: int, torch_threads: int, cached: bool = True) -> dict:
    import torch
    entry = {"time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "host": socket.gethostname(),
             "python": platform.python_version(), "packages": packages(), "code": code(), "cpu": cpu(),
             "threads": {"torch": torch_threads, "torch_interop": torch.get_num_interop_threads(),
                         "mujoco": mujoco_threads},
             "environment": {k: os.environ[k] for k in KERNEL_ENV if k in os.environ}}
    same = {k: entry[k] for k in ("python", "packages", "cpu", "environment", "threads")} | {
        "code": {k: entry["code"][k] for k in ("commit", "diff")}}
    entry["fingerprint"] = machine_fingerprint(same, mujoco_threads, torch_threads, cached)
    return entry


def read(run_dir: Path) -> List[dict]:
    """The sittings recorded in run_dir (none if it has no provenance.json: runs made before it)."""
    path = Path(run_dir) / FILE
    if not path.exists():
        return []
    try:
        data = json.loads(inside(path, run_dir, str(run_dir), JSON_BYTES).read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise RunDirError(f"{path} is not valid JSON ({e})") from None
    sittings = data.get("sittings") if isinstance(data, dict) else None
    if not isinstance(sittings, list) or not all(isinstance(s, dict) for s in sittings):
        raise RunDirError(f"{path} has no list of sittings")
    return sittings


def record(run_dir: Path, mujoco_threads: int, torch_threads: int, resumed: bool) -> dict:
    """This sitting's entry, appended to run_dir's provenance.json (a fresh run starts it)."""
    entry = collect(mujoco_threads, torch_threads)
    sittings = read(run_dir) if resumed else []
    write_json(Path(run_dir) / FILE, {"sittings": sittings + [entry]})
    return entry


def brief(entry: dict) -> dict:
    """entry without the diff (for summary.json)."""
    return {**entry, "code": {k: v for k, v in entry["code"].items() if k != "diff"}}


def differences(source: dict, here: dict) -> List[str]:
    """What differs between two sittings, one phrase each, in the order they matter."""
    out = []
    a, b = source.get("code", {}), here.get("code", {})
    if a.get("commit") != b.get("commit"):
        out.append(f"commit {str(a.get('commit'))[:12]} -> {str(b.get('commit'))[:12]}")
    if a.get("diff") != b.get("diff"):
        out.append("uncommitted changes differ" if (a.get("dirty") or b.get("dirty")) else "the diffs differ")
    for name in sorted(set(source.get("packages", {})) | set(here.get("packages", {}))):
        va, vb = source.get("packages", {}).get(name), here.get("packages", {}).get(name)
        if va != vb:
            out.append(f"{name} {va} -> {vb}")
    ca, cb = source.get("cpu", {}), here.get("cpu", {})
    if ca.get("model") != cb.get("model"):
        out.append(f"CPU {ca.get('model')} -> {cb.get('model')}")
    lost, gained = sorted(set(ca.get("flags", [])) - set(cb.get("flags", []))), \
        sorted(set(cb.get("flags", [])) - set(ca.get("flags", [])))
    if lost or gained:
        out.append("instruction sets" + (f": this machine lacks {', '.join(lost)}" if lost else "")
                   + (f"; has {', '.join(gained)} as well" if gained else ""))
    if ca.get("torch_capability") != cb.get("torch_capability"):
        out.append(f"torch kernels {ca.get('torch_capability')} -> {cb.get('torch_capability')}")
    for key in ("torch", "mujoco"):
        ta, tb = source.get("threads", {}).get(key), here.get("threads", {}).get(key)
        if ta != tb:
            out.append(f"{key} threads {ta} -> {tb}")
    if source.get("environment", {}) != here.get("environment", {}):
        out.append(f"kernel environment {source.get('environment')} -> {here.get('environment')}")
    return out


def fingerprint_parts(source: dict, here: dict) -> List[str]:
    """Fingerprint entries that differ (both recorded), e.g. ['physics/2v2', 'torch/ppo']."""
    fa, fb = source.get("fingerprint") or {}, here.get("fingerprint") or {}
    return [k for k in sorted(set(fa) & set(fb)) if fa[k] != fb[k]]


def rests_on(entry: str, config: Optional[dict]) -> bool:
    """Whether a run of `config` (its .hydra/config.yaml as plain data; None: unknown, so every
    entry counts) computes what fingerprint `entry` checks: the physics and scenarios always, an
    agent's entries only for the agents it learns with, `learning/<agent>.fused` when fused."""
    kind, _, what = entry.partition("/")
    if config is None or kind not in ("torch", "learning"):
        return True
    from curriculum.away import away_agent_keys
    attackers = config.get("agent") or {}
    away = (config.get("opponent") or {}).get("agent") or {}
    learners = [attackers, away_agent_keys(attackers, away)] if away else [attackers]
    names = {a.get("name") for a in learners} if kind == "torch" else \
        {f"{a.get('name')}.fused" if a.get("fused") else a.get("name") for a in learners}
    return what in names


def split_parts(parts, config: Optional[dict]):
    """Fingerprint entries, sorted, as (those the run of `config` computes with, the others)."""
    parts = sorted(parts)
    return [p for p in parts if rests_on(p, config)], [p for p in parts if not rests_on(p, config)]


def run_config(run_dir: Path) -> Optional[dict]:
    """A run directory's saved config as plain data, read under the same guards as every other
    file of a shared run (run_dir.inside), or None when it has none readable."""
    from omegaconf import OmegaConf

    from curriculum.experiment import load_yaml
    path = Path(run_dir) / ".hydra" / "config.yaml"
    try:
        return OmegaConf.to_container(load_yaml(inside(path, run_dir, str(run_dir), CONFIG_BYTES), str(run_dir)))
    except RunDirError:
        return None


def unrecorded_parts(source: dict, here: dict) -> List[str]:
    """Fingerprint entries `here` has and `source` predates (it records none of them), sorted."""
    return sorted(set(here.get("fingerprint") or {}) - set(source.get("fingerprint") or {}))
