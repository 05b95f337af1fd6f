"""A long run's outputs are written a slice at a time (rerun's series, timeseries.parquet's rows), so that memory
holds one slice, not the whole run: the files read back as the whole run's. Shown on a short run with tiny slices."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from rerun.chunk import RrdReader

from robotctl import recording, results
from robotctl.runner import run

from .test_recording import JOINTS, LABELS, ns, series, short_spec


@pytest.fixture(scope="module")
def whole_and_sliced(tmp_path_factory):
    """The same run written as it comes (a slice holds it whole) and in slices of 57 and 61 rows."""
    whole = run(short_spec(), out=tmp_path_factory.mktemp("whole"))
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(recording, "SEND_ROWS", 57)
        patch.setattr(results, "PARQUET_ROWS", 61)
        sliced = run(short_spec(), out=tmp_path_factory.mktemp("sliced"))
    return whole.run_dir, sliced.run_dir


def test_timeseries_parquet_in_row_groups_reads_back_the_same_frame(whole_and_sliced) -> None:
    whole, sliced = (d / "timeseries.parquet" for d in whole_and_sliced)
    frame = pd.read_parquet(whole)
    assert pq.ParquetFile(whole).num_row_groups == 1
    assert pq.ParquetFile(sliced).num_row_groups == -(-len(frame) // 61)
    pd.testing.assert_frame_equal(pd.read_parquet(sliced), frame, check_exact=True)


def test_a_short_frame_is_the_file_pandas_writes(tmp_path) -> None:
    frame = pd.DataFrame({"time": np.arange(300) * 0.0025, "controller": pd.Categorical(["pd"] * 300)})
    results.write_parquet(frame, tmp_path / "mine.parquet")
    frame.to_parquet(tmp_path / "pandas.parquet", index=False)
    assert (tmp_path / "mine.parquet").read_bytes() == (tmp_path / "pandas.parquet").read_bytes()


@pytest.mark.parametrize("label", LABELS)
def test_a_recording_sent_in_slices_holds_every_tick(whole_and_sliced, label) -> None:
    whole, sliced = (RrdReader(d / recording.RECORDING_FILE).stream().collect() for d in whole_and_sliced)
    frame = pd.read_parquet(whole_and_sliced[0] / "timeseries.parquet")
    frame = frame[frame["controller"] == label]
    paths = [f"/{label}/joint/{j}/{q}" for j in JOINTS for q in ("q_meas", "error_deg", "tau_applied", "q_ref")]
    for path in [*paths, f"/{label}/lyapunov"]:
        t, values = series(sliced, path)
        t_whole, values_whole = series(whole, path)
        np.testing.assert_array_equal(t, t_whole)
        np.testing.assert_array_equal(values, values_whole)
    t, _ = series(sliced, f"/{label}/joint/{JOINTS[0]}/q_meas")
    np.testing.assert_array_equal(t, ns(frame["time"].to_numpy()))
