"""Statistics over seeds: bootstrap intervals and permutation tests (scipy.stats), the interquartile mean,\nand the curve summaries no library computes (episodes to a level, success at E final-stage episodes, AUC)."""
from __future__ import annotations

import numpy as np


def _resampled(samples, statistic, n_boot: int, level: float, seed: int) -> tuple[float, float]:
    """scipy.stats.bootstrap's percentile interval of statistic over the samples (each resampled
    on its own, with replacement)."""
    from scipy.stats import bootstrap
    res = bootstrap(samples, statistic, n_resamples=n_boot, confidence_level=level, method="percentile",
                    vectorized=True, random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _mean(x, axis=-1):
    return np.mean(x, axis=axis)


def bootstrap_ci(x, n_boot: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean (resampling seeds with replacement;
    scipy.stats.bootstrap). One value is its own interval; all equal values too."""
    x = np.asarray(x, float)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1 or np.all(x == x[0]):
        return float(x[0]), float(x[0])
    return _resampled((x,), _mean, n_boot, level, seed)


def iqm(x) -> float:
    """Interquartile mean: the mean of what is left after cutting floor(n/4) values from each end,
    as rliable reports it (scipy.stats.trim_mean(x, 0.25))."""
    from scipy.stats import trim_mean
    x = np.asarray(x, float)
    return float(trim_mean(x, 0.25)) if len(x) else float("nan")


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
    condition independently (with replacement; scipy.stats.bootstrap)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    diff = float(a.mean() - b.mean())
    if len(a) == 1 or len(b) == 1 or np.all(a == a[0]) or np.all(b == b[0]):
        # a single (or constant) sample resamples to itself, and scipy wants two values in each:
        # the interval is the other sample's, shifted
        if np.all(a == a[0]):
            lo, hi = bootstrap_ci(b, n_boot, level, seed)
            return diff, float(a[0] - hi), float(a[0] - lo)
        lo, hi = bootstrap_ci(a, n_boot, level, seed)
        return diff, float(lo - b[0]), float(hi - b[0])
    lo, hi = _resampled((a, b), lambda x, y, axis=-1: x.mean(axis) - y.mean(axis), n_boot, level, seed)
    return diff, lo, hi


def _abs_mean_difference(x, y, axis=-1):
    return np.abs(np.mean(x, axis=axis) - np.mean(y, axis=axis))


def permutation_p(a, b, n_perm: int = 10_000, seed: int = 0) -> float:
    """Two-sided permutation test of mean(a) = mean(b): the share of relabellings of the pooled
    seeds whose |difference of means| is at least the observed one (scipy.stats.permutation_test
    on that statistic). Exact (every relabelling) when there are at most n_perm of them;
    otherwise n_perm random ones, (k + 1) / (n + 1)."""
    from scipy.stats import permutation_test
    a, b = np.asarray(a, float), np.asarray(b, float)
    if min(len(a), len(b)) < 2:  # scipy wants two values in each sample; a single seed's test is small
        return _exact_one_out(a, b)
    res = permutation_test((a, b), _abs_mean_difference,
                           permutation_type="independent", vectorized=True, n_resamples=n_perm,
                           alternative="greater", random_state=np.random.default_rng(seed))
    return float(res.pvalue)


def _exact_one_out(a, b) -> float:
    """The exact permutation p when one sample has a single value: each pooled value in its place."""
    pooled, single = np.concatenate([a, b]), a if len(a) == 1 else b
    others = lambda i: np.delete(pooled, i).mean()
    observed = abs(single[0] - (b if single is a else a).mean()) - 1e-12
    return float(np.mean([abs(pooled[i] - others(i)) >= observed for i in range(len(pooled))]))


def paired_difference_ci(a, b, n_boot: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """mean(a - b) over pairs (a[i], b[i] share a seed) and its percentile bootstrap interval,
    resampling the pairs: what the two conditions share per seed cancels out of the interval."""
    d = np.asarray(a, float) - np.asarray(b, float)
    return (float(d.mean()), *bootstrap_ci(d, n_boot=n_boot, level=level, seed=seed))


def sign_flip_p(a, b, n_perm: int = 10_000, seed: int = 0) -> float:
    """Two-sided paired permutation test of mean(a - b) = 0: the share of sign flips of the
    per-pair differences (swaps within pairs: scipy.stats.permutation_test, permutation_type
    "samples") whose |mean| is at least the observed one. Exact (all 2^n flips) when there are
    at most n_perm of them, so with n pairs p is never below 2 / 2^n (0.0625 for 5); otherwise
    n_perm random flips, (k + 1) / (n + 1)."""
    from scipy.stats import permutation_test
    if len(a) < 2:  # one pair: both of its two flips are as extreme as it
        return 1.0
    res = permutation_test((np.asarray(a, float), np.asarray(b, float)), _abs_mean_difference,
                           permutation_type="samples", vectorized=True, n_resamples=n_perm,
                           alternative="greater", random_state=np.random.default_rng(seed))
    return float(res.pvalue)
