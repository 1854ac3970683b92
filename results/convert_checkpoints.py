"""Rewrite format-3 checkpoints in the safe format: python -m results.convert_checkpoints DIR [DIR ...]

ONLY FOR FILES YOU TRUST: a format-3 checkpoint holds pickled numpy objects, so converting it
unpickles it, and unpickling a file from an unknown source can run its code. Every
checkpoints/last.pt below each DIR that is still format 3 is loaded once, re-encoded
(curriculum/checkpoint.py: numpy arrays as tensors, nothing pickled but plain data) and
renamed over the old file; files already in the current format are left as they are. Every
converted file is then read back through the safe reader, and the agent weights, counters and
random-generator states compared with the old ones, before the next is touched.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from curriculum import checkpoint as checkpoints
from curriculum.run_dir import RunDirError, write_atomic

OLD = 3


def same(a, b) -> bool:
    """Deep equality for checkpoint trees (arrays and tensors bit for bit, types kept)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (type(a) is type(b) and a.dtype == b.dtype and a.shape == b.shape
                and np.array_equal(a, b, equal_nan=True))
    if isinstance(a, torch.Tensor) or isinstance(b, torch.Tensor):
        return (type(a) is type(b) and a.dtype == b.dtype and a.shape == b.shape
                and torch.equal(torch.nan_to_num(a), torch.nan_to_num(b)))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and (a == b or (a != a and b != b))


def convert(path: Path) -> bool:
    """True if path was format 3 and is now the current format; False if it already was."""
    try:
        checkpoints.read(path, "convert")
        return False
    except RunDirError:
        pass
    old = torch.load(path, weights_only=False, map_location="cpu")  # trusted by the user: see the help
    if not isinstance(old, dict) or old.get("format") != OLD:
        raise RunDirError(f"convert: {path} is not a format-{OLD} stepwise checkpoint "
                          f"(format {old.get('format') if isinstance(old, dict) else None!r})")
    env = old["config"]["env"]
    new = {k: v for k, v in old.items() if k != "format"}
    new["layout"] = checkpoints.layout_of(env["max_defenders"], env.get("history_obs", True))
    data = checkpoints.to_bytes(new)
    back = checkpoints.from_bytes(data, path)
    if not same({k: v for k, v in back.items() if k != "format"}, new):
        raise RunDirError(f"convert: {path} does not read back equal in format {checkpoints.FORMAT}; left as it was")
    write_atomic(path, data)
    return True


def each_checkpoint(dirs, prog: str, act, errors=(RunDirError,)):
    """act(path) -> bool (done or left) for every checkpoints/last.pt below each of dirs, in
    order; the (done, left) counts, or None once `prog: error: ...` is printed for a missing
    directory or an error of act's (the files before it are done, the rest untouched)."""
    done = left = 0
    for d in dirs:
        if not d.is_dir():
            print(f"{prog}: error: {d}: no such directory", file=sys.stderr)
            return None
        for path in sorted(d.rglob(checkpoints.CHECKPOINT)):
            try:
                changed = act(path)
            except errors as e:
                print(f"{prog}: error: {e}", file=sys.stderr)
                return None
            done += changed
            left += not changed
    return done, left


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.convert_checkpoints",
                                description=__doc__.splitlines()[0], epilog="Run it on trusted files only: "
                                "converting unpickles the old file, which can run code from its author.")
    p.add_argument("dirs", type=Path, nargs="+", help="run, study or published directories")
    args = p.parse_args(argv)

    def act(path: Path) -> bool:
        done = convert(path)
        print(f"{'converted' if done else 'already safe'}: {path}")
        return done

    counts = each_checkpoint(args.dirs, "convert_checkpoints", act)
    if counts is None:
        return 2
    print(f"{counts[0]} converted, {counts[1]} already in format {checkpoints.FORMAT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
