"""Training success split by task (metrics.csv's `task` column): what a mixture, rehearsal or
learning-progress curriculum did on each of its tasks, not only on the evaluated one."""
from __future__ import annotations

from pathlib import Path
from typing import List

import numpy as np

from results.load import Run, write_csv
from results.stats import bootstrap_ci
from results.table import STATUS_ORDER

COLUMNS = ["condition", "status", "task", "seeds", "episodes_mean", "success_mean", "success_ci_low", "success_ci_high"]


def by_task(runs: List[Run], last: int, n_boot: int) -> List[dict]:
    """Per condition, status and task: each run's success over its last `last` episodes of that
    task (runs before the task column count as their stage's name), mean and 95% CI over seeds.
    Unfinished, pruned and failed runs get rows of their own, as in the main table."""
    per = {}
    for r in runs:
        m, tasks = r.metrics(), {}
        names = zip(m.get("task") or [None] * r.episodes(), m.get("stage_name", []))
        for (task, stage), success in zip(names, m.get("success", [])):
            tasks.setdefault(str(task or stage), []).append(success)
        for task, successes in tasks.items():
            tail = successes[-last:]
            per.setdefault((r.condition, STATUS_ORDER.index(r.status), task), []).append((len(successes), float(np.mean(tail))))
    out = []
    for (condition, status, task), vals in sorted(per.items()):
        rates = np.array([v for _, v in vals])
        lo, hi = bootstrap_ci(rates, n_boot=n_boot)
        out.append({"condition": condition, "status": STATUS_ORDER[status], "task": task, "seeds": len(vals),
                    "episodes_mean": float(np.mean([n for n, _ in vals])), "success_mean": float(rates.mean()),
                    "success_ci_low": lo, "success_ci_high": hi})
    return out


def write(rows: List[dict], last: int, out: Path) -> str:
    """tasks.csv and tasks.md in out; return the Markdown."""
    write_csv(out / "tasks.csv", COLUMNS, rows)
    lines = [f"Training success by task (each run's last {last} episodes of the task; 95% CI over seeds)", "",
             "| condition | status | task | seeds | episodes | success [95% CI] |",
             "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['condition']} | {r['status']} | {r['task']} | {r['seeds']} | {r['episodes_mean']:.0f} | "
                     f"{r['success_mean']:.3f} [{r['success_ci_low']:.3f}, {r['success_ci_high']:.3f}] |")
    text = "\n".join(lines) + "\n"
    (out / "tasks.md").write_text(text)
    return text
