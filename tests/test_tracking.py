"""Computed torque and PD+ on configs/tracking_sine.yaml: the tracking laws beat the regulators by far."""

from __future__ import annotations

import numpy as np
import yaml

from robotctl.runner import run
from robotctl.spec import spec_from_dict

from .conftest import CONFIGS


def test_computed_torque_tracks_the_sinusoid_ten_times_better_than_table2_pd_within_the_limits() -> None:
    data = yaml.safe_load((CONFIGS / "tracking_sine.yaml").read_text())
    data["outputs"] = {"rerun": False, "figures": False, "report": False, "timeseries": False}
    result = run(spec_from_dict(data, source=CONFIGS / "tracking_sine.yaml"), write=False)
    rms = result.metrics.set_index("controller")["rms_tracking_error_deg"]
    assert result.ok
    assert rms["computed_torque"] * 10 <= rms["pd"]
    assert rms["computed_torque"] < rms["pd_plus"] < rms["asinh"] < rms["pd"]  # the table in the README
    limits = result.experiment.robot.torque_limits
    for label, traj in result.trajectories.items():
        assert (np.abs(traj.tau_cmd) <= limits).all(), label  # no torque limit exceeded, not even asked for
