"""Tests of robotctl.stats: summaries, Kruskal-Wallis, Mann-Whitney U and Holm's correction, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robotctl.stats import PAIRWISE_KEYS, describe, holm, kruskal_wallis, mann_whitney, pairwise_mann_whitney


def test_holm_against_a_hand_computation():
    # sorted: 0.005 x 4 = 0.02; 0.01 x 3 = 0.03; 0.03 x 2 = 0.06; 0.04 x 1 = 0.04 -> max(0.06, 0.04) = 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02], rtol=1e-15)
    # capped at 1; a NaN is not part of the family (m = 2 here) and stays NaN
    out = holm([0.6, math.nan, 0.2])
    assert out[0] == 0.6 and math.isnan(out[1]) and out[2] == pytest.approx(0.4, rel=1e-15)
    assert holm([0.7, 0.8]).tolist() == [1.0, 1.0]
    assert holm([]).size == 0


def test_holm_is_not_benjamini_hochberg():
    from scipy.stats import false_discovery_control

    p = [0.01, 0.02, 0.03, 0.04]
    assert holm(p).tolist() == pytest.approx([0.04, 0.06, 0.06, 0.06])
    assert false_discovery_control(p).tolist() == pytest.approx([0.04, 0.04, 0.04, 0.04])


def test_describe():
    d = describe([3.0, 1.0, np.nan, 2.0, 10.0])  # NaN left out; var = (1 + 9 + 4 + 36) / 3
    assert d == {"runs": 4, "mean": 4.0, "median": 2.5, "min": 1.0, "max": 10.0, "var": pytest.approx(50 / 3)}
    assert describe([5.0])["var"] != describe([5.0])["var"]  # one value: no variance
    assert describe([])["runs"] == 0 and math.isnan(describe([])["mean"])
    inf = describe([1.0, np.inf])
    assert inf["max"] == np.inf and math.isnan(inf["var"])


def test_mann_whitney_u_counts_the_pairs_where_a_is_larger():
    a, b = [1.0, 4.0, 6.0], [2.0, 3.0, 5.0, 7.0]
    u, p = mann_whitney(a, b)
    assert u == sum(x > y for x in a for y in b) == 5  # 4 > 2, 3; 6 > 2, 3, 5
    assert 0 < p <= 1
    # one sample wholly below the other, 10 each: the smallest U and a small p
    u, p = mann_whitney(np.arange(10), np.arange(10, 20))
    assert u == 0 and p < 1e-3
    assert all(math.isnan(v) for v in mann_whitney([], [1.0]))


def test_kruskal_wallis_and_its_degenerate_cases():
    from scipy.stats import kruskal

    groups = [[1.0, 2.0, 3.0], [4.0, 5.0, np.inf], [2.5, 3.5, 0.5]]
    assert kruskal_wallis(groups) == tuple(float(v) for v in kruskal(*groups))
    for bad in ([[1.0, 2.0]], [[1.0], []], [[1.0, 1.0], [1.0, 1.0]]):
        h, p = kruskal_wallis(bad)
        assert math.isnan(h) and math.isnan(p)


def test_pairwise_mann_whitney_adjusts_over_the_pairs():
    rng = np.random.default_rng(0)
    samples = {"x": rng.normal(0, 1, 10), "y": rng.normal(3, 1, 10), "z": rng.normal(0.1, 1, 10)}
    rows = pairwise_mann_whitney(samples)
    assert [(r["a"], r["b"]) for r in rows] == [("x", "y"), ("x", "z"), ("y", "z")]
    assert all(list(r) == list(PAIRWISE_KEYS) for r in rows)
    raw = [mann_whitney(samples[r["a"]], samples[r["b"]]) for r in rows]
    assert [r["u"] for r in rows] == [u for u, _ in raw]
    np.testing.assert_array_equal([r["p_holm"] for r in rows], holm([p for _, p in raw]))
    xy = rows[0]
    assert xy["significant"] and xy["p_a_lower"] > 0.9 and xy["median_a"] < xy["median_b"]
    assert not rows[1]["significant"]
    assert xy["p_a_lower"] == 1 - xy["u"] / 100
