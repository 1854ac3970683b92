"""Statistics over seeds: bootstrap confidence interval, interquartile mean, curve summaries."""
from __future__ import annotations

import numpy as np


def bootstrap_ci(x, n_boot: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean (resampling seeds with replacement)."""
    x = np.asarray(x, float)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1:
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(n_boot, len(x)))].mean(axis=1)
    alpha = (1.0 - level) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return float(lo), float(hi)


def iqm(x) -> float:
    """Interquartile mean: the mean of what is left after cutting floor(n/4) values from each end
    (scipy.stats.trim_mean(x, 0.25), as rliable reports it)."""
    x = np.sort(np.asarray(x, float))
    if len(x) == 0:
        return float("nan")
    k = int(0.25 * len(x))
    return float(x[k:len(x) - k].mean())


def episodes_to_level(episodes, rates, level: float) -> float:
    """Training episodes at the first evaluation whose success rate reached `level`; inf if none did."""
    for e, r in zip(episodes, rates):
        if r >= level:
            return float(e)
    return float("inf")


def success_at_final_stage(final_stage_episodes, rates, at: int) -> float:
    """Success at the last evaluation within the first `at` final-stage episodes (evaluations
    before the final stage excluded); nan if the run's final stage never got to `at` episodes."""
    pairs = [(e, r) for e, r in zip(final_stage_episodes, rates) if 0 < e <= at]
    if not pairs or max(final_stage_episodes) < at:
        return float("nan")
    return float(pairs[-1][1])


def normalised_auc(episodes, rates) -> float:
    """Area under the success curve divided by the episodes it spans: the mean success over training."""
    episodes, rates = np.asarray(episodes, float), np.asarray(rates, float)
    if len(episodes) == 0:
        return float("nan")
    if len(episodes) == 1 or episodes[-1] == episodes[0]:
        return float(rates[-1])
    area = float(np.sum((rates[1:] + rates[:-1]) / 2 * np.diff(episodes)))
    return area / float(episodes[-1] - episodes[0])


def difference_ci(a, b, n_boot: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its percentile bootstrap interval, resampling the seeds of each
    condition independently (with replacement)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    diff = float(a.mean() - b.mean())
    rng = np.random.default_rng(seed)
    boot = (a[rng.integers(0, len(a), size=(n_boot, len(a)))].mean(1)
            - b[rng.integers(0, len(b), size=(n_boot, len(b)))].mean(1))
    alpha = (1.0 - level) / 2
    lo, hi = np.quantile(boot, [alpha, 1 - alpha])
    return diff, float(lo), float(hi)


def permutation_p(a, b, n_perm: int = 10_000, seed: int = 0) -> float:
    """Two-sided permutation test of mean(a) = mean(b): the share of relabellings of the pooled
    seeds whose |difference of means| is at least the observed one. Exact (every relabelling)
    when there are at most n_perm of them; otherwise n_perm random ones, (k + 1) / (n + 1)."""
    from itertools import combinations
    from math import comb

    a, b = np.asarray(a, float), np.asarray(b, float)
    pooled, n = np.concatenate([a, b]), len(a)
    observed = abs(a.mean() - b.mean()) - 1e-12  # ties count as extreme
    total = pooled.sum()
    if comb(len(pooled), n) <= n_perm:
        sums = np.array([pooled[list(c)].sum() for c in combinations(range(len(pooled)), n)])
        diffs = np.abs(sums / n - (total - sums) / len(b))
        return float(np.mean(diffs >= observed))
    rng = np.random.default_rng(seed)
    idx = np.argsort(rng.random((n_perm, len(pooled))), axis=1)[:, :n]
    sums = pooled[idx].sum(1)
    diffs = np.abs(sums / n - (total - sums) / len(b))
    return float((np.sum(diffs >= observed) + 1) / (n_perm + 1))


def paired_difference_ci(a, b, n_boot: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """mean(a - b) over pairs (a[i], b[i] share a seed) and its percentile bootstrap interval,
    resampling the pairs: what the two conditions share per seed cancels out of the interval."""
    d = np.asarray(a, float) - np.asarray(b, float)
    return (float(d.mean()), *bootstrap_ci(d, n_boot=n_boot, level=level, seed=seed))


def sign_flip_p(a, b, n_perm: int = 10_000, seed: int = 0) -> float:
    """Two-sided paired permutation test of mean(a - b) = 0: the share of sign flips of the
    per-pair differences whose |mean| is at least the observed one. Exact (all 2^n flips) when
    there are at most n_perm of them, so with n pairs p is never below 2 / 2^n (0.0625 for 5);
    otherwise n_perm random flips, (k + 1) / (n + 1)."""
    d = np.asarray(a, float) - np.asarray(b, float)
    observed = abs(d.mean()) - 1e-12  # ties count as extreme
    if 2 ** len(d) <= n_perm:
        signs = 1 - 2 * ((np.arange(2 ** len(d))[:, None] >> np.arange(len(d))) & 1)
        return float(np.mean(np.abs((signs * d).mean(1)) >= observed))
    rng = np.random.default_rng(seed)
    signs = rng.choice([-1.0, 1.0], size=(n_perm, len(d)))
    return float((np.sum(np.abs((signs * d).mean(1)) >= observed) + 1) / (n_perm + 1))
