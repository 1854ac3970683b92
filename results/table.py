"""One row per condition and status: the numbers a paper's results table needs."""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Dict, List

import numpy as np

from results.load import MISSING, Run, write_csv
from results import CompareError
from results.stats import (bootstrap_ci, difference_ci, episodes_to_level, iqm, normalised_auc,
                           paired_difference_ci, permutation_p, sign_flip_p, success_at_final_stage)

STATUS_ORDER = ("finished", "unfinished", "pruned", "failed")


def run_numbers(run: Run, level: float, at: int = None, final_evals: int = 1) -> Dict[str, float]:
    """A run's final success (the mean of its last `final_evals` evaluations, or all it has if fewer;
    without any, training success over the final stage's window), episodes to `level`,
    normalised AUC, success after `at` final-stage episodes, env steps and wall time."""
    episodes = [e["episode"] for e in run.evals]
    rates = [e["success_rate"] for e in run.evals]
    last = {k: c[-1] for k, c in run.metrics().items()} if run.summary is None and run.episodes() else {}
    s = run.summary or {}
    # per member of eval.opponents (eval.csv's success_<member>); success_rate is their mean
    panel = {k[len("success_"):]: float(np.mean([e[k] for e in run.evals[-final_evals:]]))
             for k in (run.evals[-1] if run.evals else {}) if k.startswith("success_") and k != "success_rate"}
    if rates:
        final, source = float(np.mean(rates[-final_evals:])), "eval"
    else:
        final, source = s.get("final_success_rate", float("nan")), "train"
    return {"final": float(final), "source": source, "to_level": episodes_to_level(episodes, rates, level),
            "auc": normalised_auc(episodes, rates),
            "at_final_stage": (success_at_final_stage([e["final_stage_episode"] for e in run.evals], rates, at)
                               if at else float("nan")),
            "episodes": float(s.get("episodes", last.get("episode", 0))),
            "env_steps": float(s.get("env_steps", last.get("env_steps", 0))),
            "wall": float(s.get("wall_seconds", last.get("wall_seconds", 0))), "panel": panel}


def build(runs: List[Run], level: float, n_boot: int, at: int = None, final_evals: int = 1) -> List[dict]:
    """One row per (condition, status); `at`: also success after that many final-stage episodes;
    `final_evals`: final success is each run's mean over its last that many evaluations."""
    groups: Dict[tuple, List[Run]] = {}
    for r in runs:
        groups.setdefault((r.condition, r.status), []).append(r)
    rows = []
    for (condition, status), members in sorted(groups.items(),
                                               key=lambda kv: (kv[0][0], STATUS_ORDER.index(kv[0][1]))):
        nums = [run_numbers(r, level, at, final_evals) for r in members]
        final = np.array([n["final"] for n in nums])
        lo, hi = bootstrap_ci(final, n_boot=n_boot)
        reached = [n["to_level"] for n in nums if math.isfinite(n["to_level"])]
        rows.append({
            "condition": condition, "status": status, "seeds": len(members),
            "final_success_mean": float(final.mean()), "final_success_ci_low": lo, "final_success_ci_high": hi,
            "final_success_iqm": iqm(final),
            "final_success_source": "/".join(sorted({n["source"] for n in nums})), "final_evals": final_evals,
            f"episodes_to_{level:g}_median": float(np.median([n["to_level"] for n in nums])),
            f"reached_{level:g}": f"{len(reached)}/{len(members)}",
            "auc": float(np.nanmean([n["auc"] for n in nums])) if any(np.isfinite(n["auc"]) for n in nums)
            else float("nan"),
            "episodes_mean": float(np.mean([n["episodes"] for n in nums])),
            "env_steps_mean": float(np.mean([n["env_steps"] for n in nums])),
            "wall_minutes_mean": float(np.mean([n["wall"] for n in nums])) / 60,
            "trials": " ".join(str(t) for t in sorted(r.trial for r in members if r.trial is not None)),
            "_final": final, "_auc": np.array([n["auc"] for n in nums]),
            "_seeds": [str(r.config.get("seed", MISSING)) for r in members],
        })
        for member in dict.fromkeys(m for n in nums for m in n["panel"]):
            rows[-1][f"final_success_{member}"] = float(np.mean([n["panel"].get(member, np.nan) for n in nums]))
        if at:
            at_final = np.array([n["at_final_stage"] for n in nums])
            rows[-1].update({f"success_at_final_stage_{at}_mean": float(np.mean(at_final)),
                             "_at_final_stage": at_final})
    return rows


DIFF_METRICS = (("final", "_final"), ("auc", "_auc"), ("at_final_stage", "_at_final_stage"))
DIFF_HEADS = {"final": "Δ {final}", "auc": "Δ AUC", "at_final_stage": "Δ success at final-stage {at}"}


def diff_metrics(rows: List[dict]):
    return [(n, k) for n, k in DIFF_METRICS if all(k in r for r in rows)]


def match_condition(labels: List[str], baseline: str, what: str = "finished conditions") -> str:
    """The one label `baseline` names: the label itself, its key=value pairs separated by commas
    or spaces (--baseline agent=ppo,reward=sparse needs no quotes), or a text only it contains."""
    pairs = set(re.split(r"[,\s]+", baseline.strip()))
    matches = ([c for c in labels if c == baseline] or [c for c in labels if pairs <= set(c.split())]
               or [c for c in labels if baseline in c])
    if len(matches) != 1:
        raise CompareError(f"--baseline {baseline!r} matches {len(matches)} {what}; "
                           f"give one of: {'; '.join(labels)}")
    return matches[0]


def add_differences(rows: List[dict], baseline: str, n_boot: int, n_perm: int, paired: bool = False) -> dict:
    """For each finished condition other than `baseline` (a condition's label, or a text only one
    finished label contains), the difference in final success and in AUC from the baseline with
    a 95% bootstrap interval over seeds and a permutation-test p-value, added to its row.
    paired: seed i of a condition against seed i of the baseline (pairs resampled, signs flipped)."""
    finished = [r for r in rows if r["status"] == "finished"]
    label = match_condition([r["condition"] for r in finished], baseline)
    base = next(r for r in finished if r["condition"] == label)
    base["_paired"] = paired
    for r in finished:
        if r is base:
            continue
        order = seed_pairs(r, base) if paired else None
        for name, key in diff_metrics([r, base]):
            if name == "at_final_stage" and (np.isnan(r[key]).any() or np.isnan(base[key]).any()):
                raise CompareError(f"--at-final-stage: a run of {r['condition']!r} or {base['condition']!r} "
                                   "has fewer final-stage episodes than that; give at most the shortest final stage")
            if paired:
                a, b = r[key][order[0]], base[key][order[1]]
                diff, lo, hi = paired_difference_ci(a, b, n_boot=n_boot)
                p = sign_flip_p(a, b, n_perm=n_perm)
            else:
                diff, lo, hi = difference_ci(r[key], base[key], n_boot=n_boot)
                p = permutation_p(r[key], base[key], n_perm=n_perm)
            r[f"diff_{name}"], r[f"diff_{name}_ci_low"], r[f"diff_{name}_ci_high"] = diff, lo, hi
            r[f"diff_{name}_p"] = p
    return base


def seed_pairs(a: dict, b: dict):
    """Indices into a's and b's runs that put the same seeds side by side; the seeds of two
    paired conditions must be the same, each once."""
    for row in (a, b):
        twice = sorted({s for s in row["_seeds"] if row["_seeds"].count(s) > 1})
        if twice:
            raise CompareError(f"--paired: {row['condition']!r} has seed(s) {', '.join(twice)} more than once; "
                               "pair conditions whose runs have one seed each")
    if set(a["_seeds"]) != set(b["_seeds"]):
        raise CompareError(f"--paired: {a['condition']!r} has seeds {' '.join(sorted(a['_seeds']))} but the "
                           f"baseline {b['condition']!r} has {' '.join(sorted(b['_seeds']))}; pairing needs the "
                           "same seeds (or drop --paired)")
    seeds = sorted(b["_seeds"])
    return [a["_seeds"].index(s) for s in seeds], [b["_seeds"].index(s) for s in seeds]


def differences_markdown(rows: List[dict], base: dict, at: int = None) -> str:
    names = [n for n, _ in diff_metrics([base])]
    head = ["condition", "seeds"] + [c for n in names
                                     for c in (DIFF_HEADS[n].format(at=at, final=final_head(rows)), "95% CI", "p")]
    paired = ", paired by seed" if base.get("_paired") else ""
    lines = [f"Differences from the baseline `{base['condition']}` ({base['seeds']} seeds{paired}):", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "diff_final" not in r:
            continue
        cells = [r["condition"], str(r["seeds"])]
        for name in names:
            cells += [f"{r[f'diff_{name}']:+.3f}",
                      f"[{r[f'diff_{name}_ci_low']:+.3f}, {r[f'diff_{name}_ci_high']:+.3f}]",
                      f"{r[f'diff_{name}_p']:.3f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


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


def final_evals(rows: List[dict]) -> int:
    """How many of each run's last evaluations the rows' final success averages (one build, one K)."""
    return rows[0]["final_evals"] if rows else 1


def final_head(rows: List[dict]) -> str:
    last = final_evals(rows)
    return "final success" + (f", last {last} evaluations" if last > 1 else "")


def markdown(rows: List[dict], level: float, at: int = None) -> str:
    head = ["condition", "status", "seeds", f"{final_head(rows)} (mean)", "95% CI", "IQM",
            f"episodes to {level:g} (median)", f"reached {level:g}", "AUC"]
    head += [f"success at final-stage {at}"] if at else []
    head += ["episodes", "env steps", "wall min"]
    with_trials = any(r["trials"] for r in rows)  # a sweep: name the Optuna trials of each row
    head += ["trials"] if with_trials else []
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ci = f"[{_cell('final_success', r['final_success_ci_low'])}, {_cell('final_success', r['final_success_ci_high'])}]"
        cells = [r["condition"], r["status"], str(r["seeds"]), _cell("final_success", r["final_success_mean"]), ci,
                 _cell("final_success", r["final_success_iqm"]),
                 _cell("episodes", r[f"episodes_to_{level:g}_median"]), r[f"reached_{level:g}"],
                 _cell("auc", r["auc"])]
        cells += [_cell("final_success", r[f"success_at_final_stage_{at}_mean"])] if at else []
        cells += [_cell("episodes", r["episodes_mean"]),
                 _cell("env_steps", r["env_steps_mean"]), _cell("wall", r["wall_minutes_mean"])]
        cells += [r["trials"]] if with_trials else []
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def panel_members(rows: List[dict]) -> List[str]:
    keys = dict.fromkeys(k for r in rows for k in r if k.startswith("final_success_")
                         and k.removeprefix("final_success_") not in PLAIN)
    return [k.removeprefix("final_success_") for k in keys]


PLAIN = ("mean", "ci_low", "ci_high", "iqm", "source")  # final_success_* columns that are not members


def panel_markdown(rows: List[dict]) -> str:
    """Final success per eval.opponents member (the main table's final success is their mean)."""
    members = panel_members(rows)
    lines = [f"Final success per panel member (eval.opponents; the {final_head(rows)} above is their mean):", "",
             "| condition | status | " + " | ".join(members) + " |", "|" + "---|" * (len(members) + 2)]
    for r in rows:
        lines.append(f"| {r['condition']} | {r['status']} | "
                     + " | ".join(_cell("final_success", r.get(f"final_success_{m}", float("nan"))) for m in members) + " |")
    return "\n".join(lines) + "\n"


def write(rows: List[dict], level: float, out: Path, base: dict = None, at: int = None) -> str:
    """Write results.md and results.csv to out; return the Markdown table(s)."""
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(rows, level, at)
    if panel_members(rows):
        text += "\n" + panel_markdown(rows)
    if base is not None:
        text += "\n" + differences_markdown(rows, base, at)
    (out / "results.md").write_text(text)
    # the difference columns come once, after the rest, whichever row is first
    columns = list(dict.fromkeys(k for r in rows for k in r
                                 if not k.startswith(("_", "diff_")) and k not in ("baseline", "paired")))
    if base is not None:  # the difference columns, empty for the baseline and unfinished rows
        columns += [f"diff_{m}{s}" for m, _ in diff_metrics([base]) for s in ("", "_ci_low", "_ci_high", "_p")]
        for r in rows:
            r.setdefault("baseline", base["condition"])
            r.setdefault("paired", bool(base.get("_paired")))
        columns += ["baseline", "paired"]
    write_csv(out / "results.csv", columns, rows)
    return text
