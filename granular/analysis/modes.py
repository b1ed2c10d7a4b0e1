"""Whether an ensemble's values fall in two groups: the best split of a set of values in
two and the chance that one Gaussian gives a gap as large between its groups.

Units: the values' own (the split is scale-free); chances 1.
"""

from functools import lru_cache

import numpy as np

DRAWS = 20000
"""Monte Carlo samples of the gap's chance (:func:`gap_p_value`) in the reports."""


def split(values):
    """The best split of ``values`` in two (least within-group sum of squares, each group at
    least one value): ``(mode, gap)`` with ``mode`` 0 for the less compressive (higher) group
    and 1 for the other (NaN where a value is NaN), and ``gap`` the distance between the
    groups' nearest values over the pooled within-group standard deviation (ddof 1 per group;
    inf where both groups are single values; NaN below three values)."""
    v = np.asarray(values, float)
    ok = np.flatnonzero(np.isfinite(v))
    mode = np.full(len(v), np.nan)
    if len(ok) < 3:
        return mode, np.nan
    order = ok[np.argsort(v[ok])]
    s = v[order]
    cost = [((s[:k] - s[:k].mean()) ** 2).sum() + ((s[k:] - s[k:].mean()) ** 2).sum()
            for k in range(1, len(s))]
    k = 1 + int(np.argmin(cost))
    mode[order[:k]] = 1
    mode[order[k:]] = 0
    dof = len(s) - 2
    pooled = np.sqrt(min(cost) / dof) if dof > 0 else 0.0
    gap = (s[k] - s[k - 1]) / pooled if pooled > 0 else np.inf
    return mode, float(gap)


def gap_p_value(gap, n, draws=DRAWS, seed=0):
    """The chance (1) that ``n`` values drawn from one Gaussian give a :func:`split` gap of at
    least ``gap`` (Monte Carlo over ``draws`` samples from generator ``seed``; the gap is
    scale-free, so the standard normal serves); NaN where the gap is NaN."""
    if not np.isfinite(gap) or n < 3:
        return np.nan
    return float((_null_gaps(n, draws, seed) >= gap).mean())


@lru_cache(maxsize=16)
def _null_gaps(n, draws, seed):
    """The :func:`split` gaps of ``draws`` samples of ``n`` standard normal values (kept: the
    chances of an ensemble's several stresses share one ``n``)."""
    rng = np.random.default_rng(seed)
    return np.array([split(rng.standard_normal(n))[1] for _ in range(draws)])
