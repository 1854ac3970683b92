"""checkpoints/last.pt: what a run needs to go on exactly, stored so that reading it runs no code.

A checkpoint is written by torch.save and read only by `torch.load(weights_only=True)`, whose
unpickler builds tensors, numbers, strings, lists, tuples and dicts and refuses every other
object (a pickled `os.system` call included). Everything else a run holds is encoded into
those first: a numpy array becomes {"__ndarray__": tensor}, a numpy scalar {"__npscalar__":
0-d tensor}, and a random generator's state is already a dict of numbers. Reading decodes the
markers back, bit for bit, and checks the result against FORMAT's schema before anyone uses it,
so a damaged or foreign file is one RunDirError naming the file and what is wrong.

FORMAT 4 is the first safe one. Format 3 files (numpy pickled as objects) are refused with a
pointer to `python -m results.convert_checkpoints`, which rewrites trusted ones.
"""
from __future__ import annotations

import io
import pickle
import re
from collections import OrderedDict
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from curriculum.run_dir import CHECKPOINT, RunDirError, inside, write_atomic
FORMAT = 4  # 2: agents behind agents/base.py; 3: history observations; 4: no pickled objects
MAX_BYTES = 1 << 30  # a run's checkpoint is a few MB; a larger file is not one of ours
CONVERT = "python -m results.convert_checkpoints"

_ARRAY, _SCALAR = "__ndarray__", "__npscalar__"
_PLAIN = (bool, int, float, str, type(None))


def encode(obj, path: str = "checkpoint"):
    """obj with numpy arrays and scalars as marked tensors; any type the safe reader would
    refuse is a TypeError here, at save time, naming where it is."""
    if isinstance(obj, np.ndarray):
        if obj.dtype == object:
            raise TypeError(f"{path}: a numpy object array cannot be stored safely")
        return {_ARRAY: torch.from_numpy(np.array(obj, order="C", copy=True))}
    if isinstance(obj, np.generic):
        return {_SCALAR: torch.from_numpy(np.asarray(obj).copy())}
    if isinstance(obj, torch.Tensor):
        return obj.detach().clone()
    if isinstance(obj, dict):  # OrderedDict (module state dicts) stays one: load_state_dict accepts both
        if type(obj) not in (dict, OrderedDict):
            raise TypeError(f"{path}: {type(obj).__name__} is not a plain dict")
        out = type(obj)()
        for k, v in obj.items():
            if not isinstance(k, (str, int)):
                raise TypeError(f"{path}: key {k!r} is not a string or an integer")
            out[k] = encode(v, f"{path}.{k}")
        return out
    if isinstance(obj, (list, tuple)) and type(obj) in (list, tuple):
        return type(obj)(encode(v, f"{path}[{i}]") for i, v in enumerate(obj))
    if isinstance(obj, _PLAIN) and type(obj) in _PLAIN:
        return obj
    raise TypeError(f"{path}: {type(obj).__module__}.{type(obj).__name__} cannot be stored safely")


def decode(obj):
    """encode's inverse: marked tensors back to numpy arrays and scalars."""
    if isinstance(obj, dict):
        if len(obj) == 1 and _ARRAY in obj:
            return obj[_ARRAY].numpy().copy()
        if len(obj) == 1 and _SCALAR in obj:
            return obj[_SCALAR].numpy()[()]
        out = type(obj)()
        for k, v in obj.items():
            out[k] = decode(v)
        return out
    if isinstance(obj, (list, tuple)):
        return type(obj)(decode(v) for v in obj)
    return obj


# FORMAT's keys: name -> (allowed types, required). ndarray None means "absent at a stage boundary".
_Array = np.ndarray
SCHEMA = {
    "format": ((int,), True),
    "progress": ((dict,), True),
    "agent": ((dict,), True),
    "config": ((dict,), True),
    "config_digest": ((str,), True),
    "layout": ((dict,), True),
    "mid_stage": ((bool,), True),
    "env": ((dict, type(None)), True),
    "obs": ((_Array, type(None)), True),
    "acc": ((_Array, type(None)), True),
    "length": ((_Array, type(None)), True),
    "promotion": ((dict, type(None)), True),
    "sampler": ((dict,), False),
    "draw_rng": ((dict,), False),
    "scores": ((dict,), False),
    "policy_only": ((bool,), False),  # a finished run's: its learners' policy_state(), to play
}
PROGRESS = {"stage": int, "episodes": int, "env_steps": int, "evals": int, "updates": int,
            "stage_log": list, "final_window": list}
LAYOUT = {"dim": int, "max_defenders": int, "history_obs": bool}


def layout_of(max_defenders: int, history_obs: bool) -> dict:
    """The observation layout a checkpoint's agent was built for (envs/layout.py)."""
    from envs import layout
    return {"dim": layout.obs_dim(max_defenders, history_obs), "max_defenders": int(max_defenders),
            "history_obs": bool(history_obs)}


def to_bytes(state: dict) -> bytes:
    buf = io.BytesIO()
    torch.save(encode({"format": FORMAT, **state}), buf)
    return buf.getvalue()


def from_bytes(data: bytes, path: Path) -> dict:
    """The checkpoint in data (a file's bytes), decoded and checked; as read() without a file."""
    return check(decode(torch.load(io.BytesIO(data), weights_only=True, map_location="cpu")), path)


def policies(state: dict, agent, away_agent=None) -> dict:
    """A finished run's last checkpoint `state` with its learners' policy_state() in place of their
    whole state, marked policy_only: what a finished run keeps (the orchestrator at a run's end,
    results.trim_checkpoints for runs finished before)."""
    out = {k: v for k, v in state.items() if k != "format"}
    out["policy_only"], out["agent"] = True, agent.policy_state()
    if away_agent is not None:
        out["away"] = {**state["away"], "agent": away_agent.policy_state()}
    return out


def save(run_dir: Path, state: dict) -> None:
    write_atomic(Path(run_dir) / CHECKPOINT, to_bytes(state))


def _type_name(types) -> str:
    return " or ".join("None" if t is type(None) else "array" if t is _Array else t.__name__ for t in types)


def check(state, path: Path, layout: Optional[dict] = None) -> dict:
    """state if it is a FORMAT checkpoint (for `layout`, when given); else RunDirError."""
    if not isinstance(state, dict) or "format" not in state:
        raise RunDirError(f"{path} is not a stepwise checkpoint")
    if state["format"] != FORMAT:
        raise RunDirError(f"{path} has checkpoint format {state['format']!r}; this version reads "
                          f"format {FORMAT}" + (f" (convert a trusted format-3 file with {CONVERT} <run dir>)"
                                                if state["format"] == 3 else ""))
    for key, (types, required) in SCHEMA.items():
        if key not in state:
            if required:
                raise RunDirError(f"{path}: checkpoint has no '{key}'")
            continue
        value = state[key]
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            raise RunDirError(f"{path}: checkpoint's '{key}' is {type(value).__name__}, "
                              f"expected {_type_name(types)}")
    for part, fields in (("progress", PROGRESS), ("layout", LAYOUT)):
        for key, t in fields.items():
            value = state[part].get(key)
            if not isinstance(value, t) or (t is int and isinstance(value, bool)):
                raise RunDirError(f"{path}: checkpoint's '{part}.{key}' is "
                                  f"{type(value).__name__ if key in state[part] else 'missing'}, expected {t.__name__}")
    if state["mid_stage"] and state["env"] is not None and state["obs"] is None:
        raise RunDirError(f"{path}: a mid-stage checkpoint without 'obs'")
    if layout is not None and state["layout"] != layout:
        raise RunDirError(f"{path} was written for observation layout {state['layout']}, "
                          f"and this run's is {layout}")
    return state


def read(path: Path, where: str, layout: Optional[dict] = None) -> dict:
    """A checkpoint file, decoded and checked; `where` starts the message (the option that
    named the file). Nothing is unpickled but tensors and plain data."""
    path = Path(path)
    if not path.exists():
        raise RunDirError(f"{where}: no such file {path}")
    inside(path, path.parents[1] if path.parent.name == "checkpoints" else path.parent, where, MAX_BYTES)
    try:
        raw = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as e:  # torch raises several types for a damaged or unsafe file
        text = str(e)
        found = re.search(r"GLOBAL ([\w.]+)", text)
        if isinstance(e, pickle.UnpicklingError) and found:  # the safe unpickler refused an object
            hint = (f"if it is a format-3 checkpoint from a source you trust, convert it: {CONVERT} {path.parents[1]}"
                    if found.group(1).startswith("numpy") else "no stepwise checkpoint holds that")
            raise RunDirError(f"{where}: checkpoint {path} holds a pickled {found.group(1)}, which only unpickling "
                              f"can build, so it is not read (unpickling can run code); {hint}") from None
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
        first = next((ln for ln in lines if ln.startswith("Unsupported")), lines[0] if lines else "")[:160]
        raise RunDirError(f"{where}: checkpoint {path} is corrupt ({type(e).__name__}: {first})") from None
    try:
        return check(decode(raw), path, layout)
    except RunDirError as e:
        raise RunDirError(f"{where}: {e}") from None


def load(run_dir: Path, layout: Optional[dict] = None) -> dict:
    """The checkpoint of run_dir, for resume=."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDirError(f"resume={run_dir}: no such run directory")
    path = run_dir / CHECKPOINT
    if not path.exists():
        raise RunDirError(f"resume={run_dir}: no checkpoint at {path} (the run stopped before its "
                          "first checkpoint; start it again instead)")
    return read(path, f"resume={run_dir}", layout)
