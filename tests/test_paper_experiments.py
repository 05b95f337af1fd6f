"""The first paper's experiments at full length (marked slow: `pytest -m slow`).

These check the paper's qualitative claim on this model, not its printed numbers (which this model
does not reproduce; the README explains why): asinh has the smallest L2 index, atanh the largest.
"""

from __future__ import annotations

import pytest

import robotctl

from .conftest import CONFIGS

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("config", ["compare_setpoint.yaml", "random_setpoints.yaml"])
def test_asinh_beats_pd_beats_atanh_on_the_l2_index(config: str) -> None:
    result = robotctl.run(CONFIGS / config, write=False)
    m = result.metrics
    if (m["segment"] == "mean").any():
        m = m[m["segment"] == "mean"]
    l2 = m.set_index("controller")["l2_deg"]
    assert result.ok
    assert l2["asinh"] < l2["pd"] < l2["atanh"]
