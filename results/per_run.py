"""One row per run (--per-run N): which seeds learned, and how they play at the end. The
condition table averages seeds away; a paper's appendix, and any claim like "4 of 5 seeds
learn", needs each seed's own numbers."""
from __future__ import annotations

import math
from pathlib import Path
from typing import List

import numpy as np

from results.load import Run, write_csv
from results.table import run_numbers

COLUMNS = ["condition", "seed", "status", "run", "episodes", "final_success", "best_success", "episodes_to_level",
           "auc", "first_success_episode", "train_success", "goal", "both_touched"]


def _share(hits) -> float:
    hits = list(hits)
    return float(np.mean(hits)) if hits else float("nan")


def by_run(runs: List[Run], last: int, level: float) -> List[dict]:
    """Per run, in condition then seed order: its table numbers, its best evaluation, the first
    successful training episode, and over its last `last` training episodes the share that
    succeeded, that ended in a goal, and where both attackers touched the ball."""
    out = []
    for r in runs:
        nums = run_numbers(r, level)
        m = r.metrics()
        tail = {k: c[-last:] for k, c in m.items()}
        first = next((e for e, s in zip(m.get("episode", []), m.get("success", [])) if s == 1), math.inf)
        rates = [e["success_rate"] for e in r.evals]
        has = set(m) if r.episodes() else set()
        out.append({
            "condition": r.condition, "seed": r.config["seed"], "status": r.status, "run": r.path.name,
            "episodes": nums["episodes"], "final_success": nums["final"],
            "best_success": max(rates) if rates else float("nan"), "episodes_to_level": nums["to_level"],
            "auc": nums["auc"], "first_success_episode": first,
            "train_success": _share(s == 1 for s in tail.get("success", [])),
            "goal": _share(g == 1 for g in tail["goal"]) if "goal" in has else float("nan"),
            "both_touched": (_share(a == 1 and b == 1 for a, b in zip(tail["touched_0"], tail["touched_1"]))
                             if {"touched_0", "touched_1"} <= has else float("nan")),
        })
    return sorted(out, key=lambda row: (row["condition"], row["seed"], row["run"]))


COUNTS = ("episodes", "episodes_to_level", "first_success_episode")  # the rest are shares in [0, 1]


def _cell(key: str, value) -> str:
    if math.isinf(value):
        return "never"
    if math.isnan(value):
        return "-"
    return f"{value:.0f}" if key in COUNTS else f"{value:.3f}"


def write(rows: List[dict], last: int, level: float, out: Path) -> str:
    """runs.csv and runs.md in out; return the Markdown."""
    write_csv(out / "runs.csv", COLUMNS, rows)
    lines = [f"Each run (training shares over its last {last} episodes)", "",
             "| condition | seed | status | episodes | final success | best | episodes to "
             f"{level:g} | AUC | first success | training success | goal | both touched |",
             "|" + "---|" * 12]
    for r in rows:
        cells = [r["condition"], str(r["seed"]), r["status"]] + [_cell(k, r[k]) for k in COLUMNS[4:]]
        lines.append("| " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    (out / "runs.md").write_text(text)
    return text
