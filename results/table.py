"""One row per condition and status: the numbers a paper's results table needs."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Dict, List

import numpy as np

from results.load import Run
from results.stats import bootstrap_ci, episodes_to_level, iqm, normalised_auc

STATUS_ORDER = ("finished", "unfinished", "pruned", "failed")


def run_numbers(run: Run, level: float) -> Dict[str, float]:
    """A run's final success (its last evaluation, else training success over the final stage's
    window), episodes to `level`, normalised AUC, env steps and wall time."""
    episodes = [e["episode"] for e in run.evals]
    rates = [e["success_rate"] for e in run.evals]
    last = run.metrics()[-1] if run.summary is None and run.metrics() else {}
    s = run.summary or {}
    if rates:
        final, source = rates[-1], "eval"
    else:
        final, source = s.get("final_success_rate", float("nan")), "train"
    return {"final": float(final), "source": source, "to_level": episodes_to_level(episodes, rates, level),
            "auc": normalised_auc(episodes, rates),
            "episodes": float(s.get("episodes", last.get("episode", 0))),
            "env_steps": float(s.get("env_steps", last.get("env_steps", 0))),
            "wall": float(s.get("wall_seconds", last.get("wall_seconds", 0)))}


def build(runs: List[Run], level: float, n_boot: int) -> List[dict]:
    groups: Dict[tuple, List[Run]] = {}
    for r in runs:
        groups.setdefault((r.condition, r.status), []).append(r)
    rows = []
    for (condition, status), members in sorted(groups.items(),
                                               key=lambda kv: (kv[0][0], STATUS_ORDER.index(kv[0][1]))):
        nums = [run_numbers(r, level) for r in members]
        final = np.array([n["final"] for n in nums])
        lo, hi = bootstrap_ci(final, n_boot=n_boot)
        reached = [n["to_level"] for n in nums if math.isfinite(n["to_level"])]
        rows.append({
            "condition": condition, "status": status, "seeds": len(members),
            "final_success_mean": float(final.mean()), "final_success_ci_low": lo, "final_success_ci_high": hi,
            "final_success_iqm": iqm(final),
            "final_success_source": "/".join(sorted({n["source"] for n in nums})),
            f"episodes_to_{level:g}_median": float(np.median([n["to_level"] for n in nums])),
            f"reached_{level:g}": f"{len(reached)}/{len(members)}",
            "auc": float(np.nanmean([n["auc"] for n in nums])) if any(np.isfinite(n["auc"]) for n in nums)
            else float("nan"),
            "episodes_mean": float(np.mean([n["episodes"] for n in nums])),
            "env_steps_mean": float(np.mean([n["env_steps"] for n in nums])),
            "wall_minutes_mean": float(np.mean([n["wall"] for n in nums])) / 60,
            "trials": " ".join(str(t) for t in sorted(r.trial for r in members if r.trial is not None)),
        })
    return rows


def _cell(key: str, value) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, int):
        return str(value)
    if math.isinf(value):
        return "never"
    if math.isnan(value):
        return "-"
    if key.startswith("final_success") or key == "auc":
        return f"{value:.3f}"
    if key.startswith(("episodes", "env_steps")):
        return f"{value:.0f}"
    return f"{value:.1f}"


def markdown(rows: List[dict], level: float) -> str:
    head = ["condition", "status", "seeds", "final success (mean)", "95% CI", "IQM",
            f"episodes to {level:g} (median)", f"reached {level:g}", "AUC", "episodes", "env steps", "wall min"]
    with_trials = any(r["trials"] for r in rows)  # a sweep: name the Optuna trials of each row
    head += ["trials"] if with_trials else []
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ci = f"[{_cell('final_success', r['final_success_ci_low'])}, {_cell('final_success', r['final_success_ci_high'])}]"
        cells = [r["condition"], r["status"], str(r["seeds"]), _cell("final_success", r["final_success_mean"]), ci,
                 _cell("final_success", r["final_success_iqm"]),
                 _cell("episodes", r[f"episodes_to_{level:g}_median"]), r[f"reached_{level:g}"],
                 _cell("auc", r["auc"]), _cell("episodes", r["episodes_mean"]),
                 _cell("env_steps", r["env_steps_mean"]), _cell("wall", r["wall_minutes_mean"])]
        cells += [r["trials"]] if with_trials else []
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write(rows: List[dict], level: float, out: Path) -> str:
    """Write results.md and results.csv to out; return the Markdown table."""
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(rows, level)
    (out / "results.md").write_text(text)
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return text
