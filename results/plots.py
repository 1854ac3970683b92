"""Learning curves (PNG): success against total and final-stage episodes, reward curves, and the
task weights of curricula that choose tasks as they go."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List

import matplotlib

matplotlib.use("Agg")  # files only, no screen
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from curriculum.samplers import SAMPLERS, Adaptive  # noqa: E402
from results.load import Run, read_csv  # noqa: E402
from results.stats import bootstrap_ci  # noqa: E402


def _groups(runs: List[Run]) -> Dict[str, List[Run]]:
    out: Dict[str, List[Run]] = {}
    for r in runs:
        name = r.condition if r.status == "finished" else f"{r.condition} ({r.status})"
        out.setdefault(name, []).append(r)
    return out


def _mean_band(curves, n_boot: int):
    """curves: (x, y) per seed -> common x, mean and 95% bootstrap band where >= 2 seeds cover x."""
    grid = np.unique(np.concatenate([x for x, _ in curves]))
    ys = np.full((len(curves), len(grid)), np.nan)
    for i, (x, y) in enumerate(curves):
        inside = (grid >= x[0]) & (grid <= x[-1])
        ys[i, inside] = np.interp(grid[inside], x, y)
    mean = np.nanmean(ys, axis=0)
    lo, hi = mean.copy(), mean.copy()
    for j in range(len(grid)):
        col = ys[~np.isnan(ys[:, j]), j]
        if len(col) >= 2:
            lo[j], hi[j] = bootstrap_ci(col, n_boot=n_boot, seed=j)
    return grid, mean, lo, hi


def _stage_lines(ax, members: List[Run], color: str) -> None:
    """Dotted lines where later stages began (median over seeds)."""
    starts: Dict[int, list] = {}
    for r in members:
        for stage in r.stages[1:]:
            starts.setdefault(stage["index"], []).append(stage["first_episode"])
    for episodes in starts.values():
        ax.axvline(float(np.median(episodes)), color=color, linestyle=":", linewidth=1)


def _success_plot(groups, x_key: str, xlabel: str, path: Path, n_boot: int, boundaries: bool) -> bool:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    drawn, top = False, 0.0
    for k, (name, members) in enumerate(sorted(groups.items())):
        curves = []
        for r in members:
            rows = [e for e in r.evals if x_key == "episode" or e["final_stage_episode"] > 0]
            if rows:
                curves.append((np.array([e[x_key] for e in rows], float),
                               np.array([e["success_rate"] for e in rows], float)))
        if not curves:
            continue
        color = f"C{k % 10}"
        x, mean, lo, hi = _mean_band(curves, n_boot)
        style = "-" if "(" not in name else "--"
        ax.plot(x, mean, style, color=color, label=f"{name} (n={len(curves)})")
        ax.fill_between(x, lo, hi, color=color, alpha=0.2)
        top = max(top, float(np.nanmax(hi)))
        if boundaries:
            _stage_lines(ax, members, color)
        drawn = True
    if not drawn:
        plt.close(fig)
        return False
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate on the final task (evaluation)")
    ax.set_ylim(-0.02, min(1.02, max(0.1, 1.15 * top)))  # low rates stay readable
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if boundaries:
        ax.set_title("dotted: stage boundaries", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def _smooth(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to `window` episodes."""
    c = np.cumsum(np.insert(y, 0, 0.0))
    end = np.arange(1, len(y) + 1)
    start = np.maximum(0, end - window)
    return (c[end] - c[start]) / (end - start)


def _reward_plot(groups, path: Path, window: int) -> bool:
    shaped = {n: m for n, m in groups.items() if any(any(r.metrics().get("shaping", ())) for r in m)}
    if not shaped:
        return False
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharex=True)
    for k, (name, members) in enumerate(sorted(shaped.items())):
        n = min(r.episodes() for r in members)
        if n == 0:
            continue
        x = np.arange(1, n + 1)
        for ax, col, title in zip(axes, ("return", "shaping", "extrinsic"), ("total", "shaping", "extrinsic")):
            y = np.mean([_smooth(np.array(r.metrics()[col][:n], float), window)
                         for r in members], axis=0)
            ax.plot(x, y, color=f"C{k % 10}", label=f"{name} (n={len(members)})")
            _stage_lines(ax, members, f"C{k % 10}")
            ax.set_title(f"{title} reward per episode (mean of last {window})", fontsize=9)
            ax.set_xlabel("training episodes")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


ADAPTIVE = [name for name, cls in SAMPLERS.items() if issubclass(cls, Adaptive)]  # weights that move


def _weights_plot(groups, path: Path) -> bool:
    """Per condition whose weights moved (curriculum.csv, an adaptive sampler: learning_progress,
    learnability), one seed's task weights against training episodes: the seed with the lowest number."""
    moving = {}
    for name, members in groups.items():
        r = min(members, key=lambda m: int(m.config.get("seed", 0)))
        table = [row for row in read_csv(r.path / "curriculum.csv") if row.get("sampler") in ADAPTIVE]
        if len(table) > 1:
            moving[name] = (r, table)
    if not moving:
        return False
    fig, axes = plt.subplots(1, len(moving), figsize=(6.5 * len(moving), 3.8), squeeze=False)
    for ax, (name, (r, table)) in zip(axes[0], sorted(moving.items())):
        for k, key in enumerate(c for c in table[0] if c.startswith("weight_")):
            ys = [row[key] for row in table]
            if all(isinstance(y, float) for y in ys):
                ax.plot([row["episode"] for row in table], ys, color=f"C{k % 10}", label=key[len("weight_"):])
        ax.set_title(f"{name}, seed {r.config.get('seed', 0)}: task weights", fontsize=9)
        ax.set_xlabel("training episodes")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def write(runs: List[Run], out: Path, n_boot: int, smooth: int) -> List[Path]:
    out.mkdir(parents=True, exist_ok=True)
    groups = _groups(runs)
    made = []
    targets = [("episode", "total training episodes (curriculum included)", "success_vs_episodes.png", True),
               ("final_stage_episode", "final-stage episodes", "success_vs_final_stage_episodes.png", False)]
    for key, xlabel, name, boundaries in targets:
        if _success_plot(groups, key, xlabel, out / name, min(n_boot, 1000), boundaries):
            made.append(out / name)
    if _reward_plot(groups, out / "rewards.png", smooth):
        made.append(out / "rewards.png")
    if _weights_plot(groups, out / "curriculum_weights.png"):
        made.append(out / "curriculum_weights.png")
    return made
