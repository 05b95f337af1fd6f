"""Statistics over repeated runs: summaries, Kruskal-Wallis, pairwise Mann-Whitney U with Holm's correction.

The second paper compares its methods by the mean, max and variance of a figure over runs and a
Kruskal-Wallis test across the methods; the IK statistics (:mod:`robotctl.ik.statistics`) and the
optimiser studies (:mod:`robotctl.tune.study`) both use these helpers, so both compute them the
same way:

- :func:`describe`: runs, mean, median, min, max and variance (ddof 1) of one sample;
- :func:`kruskal_wallis`: H and p across samples (``scipy.stats.kruskal``);
- :func:`mann_whitney`: two-sided U and p of two samples (``scipy.stats.mannwhitneyu``, its
  ``method="auto"``: exact for small samples without ties, else the normal approximation with
  continuity correction); U counts the pairs (a_i, b_j) with a_i > b_j, ties as one half;
- :func:`holm`: Holm's step-down adjustment of a family of p-values (family-wise error rate;
  ``scipy.stats.false_discovery_control`` is Benjamini-Hochberg's false discovery rate instead);
- :func:`pairwise_mann_whitney`: every pair of samples, their U, p, Holm-adjusted p and the
  probability that a value of the first is below one of the second.

NaN values are left out of every sample (a diverged rollout has no L2 index); infinities are kept
(they rank last). A test that cannot be computed (fewer than two samples, an empty sample, all
values equal) gives NaN, never an exception.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

ALPHA = 0.05
"""Significance level of :func:`pairwise_mann_whitney`'s ``significant`` column (after Holm)."""

PAIRWISE_KEYS = ("a", "b", "n_a", "n_b", "median_a", "median_b", "u", "p", "p_holm", "significant", "p_a_lower")
"""Keys of each row of :func:`pairwise_mann_whitney`, in order."""


def sample(values: object) -> np.ndarray:
    """``values`` as a 1-D float array without its NaNs."""
    a = np.asarray(values, dtype=float).reshape(-1)
    return a[~np.isnan(a)]


def describe(values: object) -> dict[str, float | int]:
    """runs (values that are not NaN), mean, median, min, max and variance (ddof 1) of one sample.

    NaN where a figure needs more values than there are (every figure of an empty sample, the
    variance of one value) or is undefined (the variance of a sample holding an infinity).
    """
    a = sample(values)
    n = int(a.size)
    if n == 0:
        return {"runs": 0, "mean": math.nan, "median": math.nan, "min": math.nan, "max": math.nan, "var": math.nan}
    with np.errstate(invalid="ignore"):
        var = float(a.var(ddof=1)) if n > 1 else math.nan
    return {
        "runs": n,
        "mean": float(a.mean()),
        "median": float(np.median(a)),
        "min": float(a.min()),
        "max": float(a.max()),
        "var": var,
    }


def kruskal_wallis(samples: Sequence[object]) -> tuple[float, float]:
    """Kruskal-Wallis H and p across ``samples`` (``scipy.stats.kruskal``); (nan, nan) when it cannot be computed.

    Needs at least two samples, none of them empty, and not every value equal.
    """
    from scipy.stats import kruskal

    groups = [sample(s) for s in samples]
    if len(groups) < 2 or any(g.size == 0 for g in groups):
        return math.nan, math.nan
    with contextlib.suppress(ValueError), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # every value identical: H, p are nan
        h, p = kruskal(*groups)
        return float(h), float(p)
    return math.nan, math.nan


def mann_whitney(a: object, b: object) -> tuple[float, float]:
    """Two-sided Mann-Whitney U (of ``a``) and p (``scipy.stats.mannwhitneyu``); (nan, nan) if a sample is empty."""
    from scipy.stats import mannwhitneyu

    x, y = sample(a), sample(b)
    if x.size == 0 or y.size == 0:
        return math.nan, math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        u, p = mannwhitneyu(x, y, alternative="two-sided")
    return float(u), float(p)


def holm(pvalues: Sequence[float] | np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values, in the order given; NaN stays NaN and is not counted in the family.

    With the m finite p-values sorted, p_(1) <= ... <= p_(m): adjusted p_(i) = max over j <= i of
    min(1, (m - j + 1) p_(j)). Rejecting where the adjusted p is below alpha keeps the family-wise
    error rate at alpha.
    """
    p = np.asarray(pvalues, dtype=float).reshape(-1)
    out = np.full(p.shape, math.nan)
    finite = np.flatnonzero(~np.isnan(p))
    m = finite.size
    order = finite[np.argsort(p[finite], kind="stable")]
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def pairwise_mann_whitney(samples: Mapping[str, object], *, alpha: float = ALPHA) -> list[dict[str, Any]]:
    """Every pair (a, b) of ``samples`` (in their order): Mann-Whitney U and p, Holm-adjusted over the pairs.

    Each row holds :data:`PAIRWISE_KEYS`: the names, sizes and medians; ``u`` (of a) and the
    two-sided ``p``; ``p_holm`` (adjusted over this family of pairs); ``significant``
    (p_holm < ``alpha``); ``p_a_lower`` = 1 - U / (n_a n_b), the probability that a value of a is
    below one of b (ties counted one half): for a figure to minimise, above 0.5 means a is better.
    """
    names = list(samples)
    rows = []
    for a, b in itertools.combinations(names, 2):
        x, y = sample(samples[a]), sample(samples[b])
        u, p = mann_whitney(x, y)
        pairs = x.size * y.size
        rows.append(
            {
                "a": a,
                "b": b,
                "n_a": int(x.size),
                "n_b": int(y.size),
                "median_a": float(np.median(x)) if x.size else math.nan,
                "median_b": float(np.median(y)) if y.size else math.nan,
                "u": u,
                "p": p,
                "p_a_lower": 1.0 - u / pairs if pairs else math.nan,
            }
        )
    adjusted = holm([r["p"] for r in rows])
    for row, q in zip(rows, adjusted, strict=True):
        row["p_holm"] = float(q)
        row["significant"] = bool(q < alpha)
    return [{k: r[k] for k in PAIRWISE_KEYS} for r in rows]
