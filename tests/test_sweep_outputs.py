"""What a sweep leaves to read: summary.csv against direct pandas/numpy, the figures' axes, the report's contents.

The rows are synthetic: three controllers x 21 payloads x 20 random friction draws (per joint),
L2 = a + b * payload + 4 * friction(base) + N(0, 0.5) deg from a seeded generator, settled when
below 12 deg; atanh diverges (no L2) on 5 draws of each of the two largest payloads.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import pandas as pd
import pytest

from robotctl.errors import RobotctlError
from robotctl.report import REPORT_FILE
from robotctl.spec import VarySpec
from robotctl.sweep import figures, report, summary
from robotctl.sweep.parameters import Parameter

JOINTS = ("base", "shoulder", "elbow")
LAWS = {"pd": (10.0, 4.0), "asinh": (6.0, 20.0), "atanh": (19.0, 1.0)}
"""L2 = a + b * payload (deg): asinh is best at small payloads, pd at large ones, atanh never."""
PAYLOADS = np.linspace(0.0, 0.5, 21)
DRAWS = 20
SEED = 7
LISTED, DRAWN = VarySpec(values=[0.0]), VarySpec(uniform=([0.0], [1.0]))
"""How a parameter of these tests varies: a grid of listed values, or random draws."""


def parameter(key: str, columns: tuple[str, ...], *, grid: bool, scale: bool = False) -> Parameter:
    vary = (LISTED if grid else DRAWN).model_copy(update={"scale": scale})
    return Parameter(key, vary, columns=columns)


PAYLOAD = parameter("robot.payload.mass", ("robot.payload.mass",), grid=True)
FRICTION = parameter("robot.frictionloss", tuple(f"robot.frictionloss.{j}" for j in JOINTS), grid=False)
PARAMETERS = [PAYLOAD, FRICTION]


def synthetic_rows(*, seed: int = 0, laws: dict[str, tuple[float, float]] = LAWS) -> pd.DataFrame:
    """The sweep's rows (one segment per run) of the module docstring."""
    rng = np.random.default_rng(seed)
    friction = rng.uniform(0.1, 1.0, size=(len(PAYLOADS) * DRAWS, len(JOINTS)))
    records = []
    for sample, payload in enumerate(np.repeat(PAYLOADS, DRAWS)):
        for label, (a, b) in laws.items():
            l2 = a + b * payload + 4.0 * friction[sample, 0] + rng.normal(0.0, 0.5)
            verdict = "settled" if l2 < 12.0 else "not_settled"
            if label == "atanh" and payload > 0.45 and sample % DRAWS < 5:
                l2, verdict = np.nan, "diverged"
            records.append(
                {
                    "sample": sample,
                    "unit": sample // 10,
                    "controller": label,
                    "segment": "0",
                    PAYLOAD.key: payload,
                    **dict(zip(FRICTION.columns, friction[sample], strict=True)),
                    "l2_deg": l2,
                    "final_error_deg": l2 / 10.0,
                    "status": "diverged" if verdict == "diverged" else "ok",
                    "verdict": verdict,
                    "lyapunov_increase_fraction": 0.0,
                }
            )
    return pd.DataFrame.from_records(records)


def two_grid_rows() -> tuple[pd.DataFrame, list[Parameter]]:
    """Rows of a 3-payload x 2-delay grid (with the friction draws pooled) and their parameters."""
    rows = synthetic_rows()
    rows = rows[rows[PAYLOAD.key].isin(PAYLOADS[[0, 10, 20]])].copy()
    rows["sim.delay_ticks"] = rows["sample"] % 2
    delay = parameter("sim.delay_ticks", ("sim.delay_ticks",), grid=True)
    return rows, [PAYLOAD, delay, FRICTION]


@pytest.fixture(scope="module")
def rows() -> pd.DataFrame:
    return synthetic_rows()


@pytest.fixture(scope="module")
def table(rows) -> pd.DataFrame:
    return summary.summary_table(rows, PARAMETERS, seed=SEED)


@pytest.fixture(scope="module")
def folder(tmp_path_factory, rows, table):
    """A sweep folder with the figures and summary.csv of ``rows``."""
    out = tmp_path_factory.mktemp("sweep")
    figures.write_figures(out, rows, PARAMETERS, seed=SEED)
    summary.write_summary(out, table)
    return out


def pick(table: pd.DataFrame, **where) -> pd.DataFrame:
    keep = np.ones(len(table), dtype=bool)
    for column, value in where.items():
        keep &= (table[column] == value).to_numpy()
    return table[keep]


# --- summary.csv ---------------------------------------------------------------------------------


def test_one_row_per_controller_group_and_metric(table):
    groups = 1 + len(PAYLOADS) + len(JOINTS) * summary.N_BINS
    assert list(table.columns) == list(summary.COLUMNS)
    assert len(table) == len(LAWS) * groups * len(summary.METRICS)
    assert list(dict.fromkeys(table["controller"])) == list(LAWS)
    assert set(table["kind"]) == {"all", "grid", "random"}


@pytest.mark.parametrize("metric", summary.METRICS)
def test_all_samples_rows_match_pandas(rows, table, metric):
    for label in LAWS:
        mine = rows[rows["controller"] == label]
        values = mine[metric].to_numpy()
        row = pick(table, controller=label, parameter="all", metric=metric).iloc[0]
        assert row["runs"] == len(mine)
        assert row["n"] == np.isfinite(values).sum()
        assert row["missing"] == np.isnan(values).sum()
        assert row["mean"] == pytest.approx(np.nanmean(values), rel=1e-12)
        assert row["median"] == pytest.approx(np.nanmedian(values), rel=1e-12)
        assert row["success_rate"] == pytest.approx((mine["verdict"] == "settled").mean())
        for verdict in ("settled", "not_settled", "diverged", "oscillating"):
            assert row[f"verdict_{verdict}"] == pytest.approx((mine["verdict"] == verdict).mean())


def test_grid_rows_are_the_listed_values_with_the_rest_pooled(rows, table):
    for label in LAWS:
        got = pick(table, controller=label, parameter=PAYLOAD.key, metric="l2_deg").sort_values("level")
        want = rows[rows["controller"] == label].groupby(PAYLOAD.key)
        np.testing.assert_allclose(got["value"], PAYLOADS)
        assert list(got["label"]) == [f"{p:.6g}" for p in PAYLOADS]
        np.testing.assert_allclose(got["mean"], want["l2_deg"].mean(), rtol=1e-12)
        np.testing.assert_allclose(got["median"], want["l2_deg"].median(), rtol=1e-12)
        np.testing.assert_array_equal(got["n"], want["l2_deg"].count())
        np.testing.assert_allclose(got["success_rate"], want["verdict"].apply(lambda v: (v == "settled").mean()))
        assert got["low"].isna().all() and got["high"].isna().all()


def test_random_parameter_is_binned_at_quintiles_per_joint(rows, table):
    draws = rows.drop_duplicates("sample")
    for column in FRICTION.columns:
        edges = np.quantile(draws[column], np.linspace(0, 1, summary.N_BINS + 1))
        for label in LAWS:
            got = pick(table, controller=label, column=column, metric="l2_deg").sort_values("level")
            np.testing.assert_allclose(got["low"], edges[:-1])
            np.testing.assert_allclose(got["high"], edges[1:])
            assert got["runs"].sum() == len(draws)
            mine = rows[rows["controller"] == label]
            for (_, r), last in zip(got.iterrows(), [False] * (len(got) - 1) + [True], strict=True):
                x = mine[column]
                inside = mine[(x >= r["low"]) & ((x <= r["high"]) if last else (x < r["high"]))]
                assert r["runs"] == len(inside)
                assert r["value"] == pytest.approx(inside[column].mean())
                assert r["mean"] == pytest.approx(inside["l2_deg"].mean())
            assert got["label"].iloc[0].startswith("[") and got["label"].iloc[-1].endswith("]")


def test_quantile_bins_merge_tied_edges():
    edges = summary.quantile_edges(np.array([1.0, 1.0, 1.0, 1.0, 2.0]))
    np.testing.assert_allclose(edges, [1.0, 1.2, 2.0])
    np.testing.assert_array_equal(summary.bin_of(np.array([1.0, 1.5, 2.0]), edges), [0, 1, 1])
    draws = np.arange(6.0)  # the quintiles fall on draws (to rounding): a draw on an edge opens the bin above it
    np.testing.assert_allclose(summary.quantile_edges(draws), draws)
    np.testing.assert_array_equal(summary.bin_of(draws, draws), [0, 1, 2, 3, 4, 4])
    single = summary.quantile_edges(np.full(4, 3.0))
    np.testing.assert_array_equal(summary.bin_of(np.full(4, 3.0), single), np.zeros(4))


def test_intervals_contain_their_estimate_and_shrink_with_n(table):
    finite = table.dropna(subset=["ci_low", "ci_high"])
    assert len(finite) == len(table)
    assert (finite["ci_low"] <= finite["mean"]).all() and (finite["mean"] <= finite["ci_high"]).all()
    assert (table["success_ci_low"] <= table["success_rate"]).all()
    assert (table["success_rate"] <= table["success_ci_high"]).all()
    width = table["ci_high"] - table["ci_low"]
    l2 = table["metric"] == "l2_deg"
    for label in LAWS:
        mine = l2 & (table["controller"] == label)
        # all samples (420 runs) against listed values (20 each); the bins pool the payload, so their spread is larger
        assert width[mine & (table["kind"] == "all")].iloc[0] < width[mine & (table["kind"] == "grid")].min()
    values = np.random.default_rng(1).normal(10.0, 2.0, size=2000)
    small = summary.mean_interval(values[:20], rng=np.random.default_rng(0))
    large = summary.mean_interval(values, rng=np.random.default_rng(0))
    assert large[1] - large[0] < (small[1] - small[0]) / 5


def test_wilson_interval_is_the_score_formula():
    z = 1.959963984540054
    for k, n in ((7, 20), (0, 20), (20, 20), (1, 1)):
        p = k / n
        centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
        half = z / (1 + z**2 / n) * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
        np.testing.assert_allclose(summary.success_interval(k, n), (centre - half, centre + half), atol=1e-12)
    assert np.isnan(summary.success_interval(0, 0)).all()


def test_same_seed_same_bytes_other_seed_other_intervals(rows, table, folder):
    assert (folder / "summary.csv").read_bytes() == table.to_csv(index=False).encode()
    few = rows[rows["controller"] == "pd"]
    first = summary.summary_table(few, [PAYLOAD], seed=SEED)
    other = summary.summary_table(few, [PAYLOAD], seed=SEED + 1)
    pd.testing.assert_series_equal(first["mean"], other["mean"])
    assert not np.allclose(first["ci_low"], other["ci_low"])


def test_an_interval_does_not_depend_on_the_other_controllers(rows, table):
    alone = summary.summary_table(rows[rows["controller"] == "pd"], PARAMETERS, seed=SEED)
    pd.testing.assert_frame_equal(alone, pick(table, controller="pd").reset_index(drop=True))


def test_missing_l2_is_excluded_and_counted(rows, table):
    top = pick(table, controller="atanh", parameter=PAYLOAD.key, metric="l2_deg", level=len(PAYLOADS) - 1).iloc[0]
    mine = rows[(rows["controller"] == "atanh") & (rows[PAYLOAD.key] == PAYLOADS[-1])]
    assert (top["runs"], top["n"], top["missing"]) == (DRAWS, DRAWS - 5, 5)
    assert top["mean"] == pytest.approx(np.nanmean(mine["l2_deg"]))
    assert top["verdict_diverged"] == pytest.approx(5 / DRAWS)
    assert np.isfinite([top["ci_low"], top["ci_high"]]).all()


def test_one_value_has_no_interval_equal_values_a_point_and_neither_warns():
    frame = pd.DataFrame(
        {
            "sample": [0, 1, 2, 3, 4],
            "controller": "pd",
            "segment": "0",
            "x": [0.0, 1.0, 1.0, 1.0, 2.0],
            "l2_deg": [3.0, 5.0, 5.0, 5.0, np.nan],
            "final_error_deg": [0.1, 0.2, 0.3, 0.4, np.nan],
            "verdict": ["settled", "settled", "settled", "not_settled", "diverged"],
        }
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = summary.summary_table(frame, [parameter("x", ("x",), grid=True)], seed=0)
    l2 = pick(got, parameter="x", metric="l2_deg").set_index("label")
    assert np.isnan(l2.loc["0", ["ci_low", "ci_high"]].to_numpy(dtype=float)).all()
    assert tuple(l2.loc["1", ["ci_low", "mean", "ci_high"]]) == (5.0, 5.0, 5.0)
    assert (l2.loc["2", "n"], l2.loc["2", "missing"]) == (0, 1) and np.isnan(l2.loc["2", "mean"])


def test_the_mean_segment_stands_for_a_multi_segment_run(rows):
    segments = [rows.assign(segment=s, l2_deg=rows["l2_deg"] + k) for k, s in enumerate(("0", "1"))]
    mean = rows.assign(segment="mean")
    several = pd.concat([*segments, mean]).sort_values("sample", kind="stable")
    pd.testing.assert_frame_equal(
        summary.summary_table(several, [PAYLOAD], seed=SEED), summary.summary_table(mean, [PAYLOAD], seed=SEED)
    )
    with pytest.raises(RobotctlError, match="no 'mean' row"):
        summary.final_rows(pd.concat(segments))


def test_text_and_vector_grid_values_are_labelled_in_order(rows):
    frame = rows[rows[PAYLOAD.key] == 0.0].copy()
    frame["robot.gravity_model"] = np.where(frame["sample"] % 2, "actual", "nominal")
    for k, j in enumerate(JOINTS):
        frame[f"gain.kp.{j}"] = np.where(frame["sample"] % 3 == 0, 1.0 + k, 2.0 + k)
    model = parameter("robot.gravity_model", ("robot.gravity_model",), grid=True)
    gains = parameter("gain.kp", tuple(f"gain.kp.{j}" for j in JOINTS), grid=True)
    got = summary.summary_table(frame, [model, gains], seed=0)
    text = pick(got, controller="pd", parameter=model.key, metric="l2_deg")
    vector = pick(got, controller="pd", parameter=gains.key, metric="l2_deg")
    assert list(text["label"]) == ["actual", "nominal"] and text["value"].isna().all()
    assert list(vector["label"]) == ["(1, 2, 3)", "(2, 3, 4)"] and list(vector["column"]) == [gains.key] * 2
    assert list(vector["runs"]) == [(frame["sample"] % 3 == 0).sum() // 3, (frame["sample"] % 3 != 0).sum() // 3]
    fig = figures.parameter_figure(got, gains, controllers=list(LAWS))
    assert [t.get_text() for t in fig.axes[1].get_xticklabels()] == ["(1, 2, 3)", "(2, 3, 4)"]


def test_units_by_key():
    assert summary.unit_of(PAYLOAD) == "kg"
    assert summary.unit_of(parameter("sensors.noise_std", ("sensors.noise_std",), grid=True)) == "rad"
    assert summary.unit_of(parameter("sim.delay_ticks", ("sim.delay_ticks",), grid=True)) == "ticks"
    assert summary.unit_of(parameter("robot.scale.mass", ("robot.scale.mass",), grid=True)) == "factor"
    assert summary.unit_of(parameter("robot.damping", ("robot.damping",), grid=True, scale=True)) == "factor"
    assert summary.unit_of(parameter("controllers.pd.gains.kp", ("c",), grid=True)) == ""


def test_sixty_three_intervals_take_well_under_a_second():
    groups = np.random.default_rng(0).lognormal(size=(63, 20))
    summary.mean_interval(groups[0], rng=np.random.default_rng(0))  # scipy imported
    start = time.perf_counter()
    for i, values in enumerate(groups):
        summary.mean_interval(values, rng=np.random.default_rng(i))
    assert time.perf_counter() - start < 0.5


# --- figures -------------------------------------------------------------------------------------


def test_box_plot_has_one_box_per_controller_and_counts_missing_l2(rows):
    fig = figures.box_figure(summary.final_rows(rows))
    (ax,) = fig.axes
    ticks = [t.get_text() for t in ax.get_xticklabels()]
    assert [t.split("\n")[0] for t in ticks] == list(LAWS)
    assert "10 without L2" in ticks[2] and "without" not in ticks[0]
    assert len(ax.patches) == len(LAWS)
    assert ax.get_ylabel() == "L2 index (deg)"


def test_parameter_figure_draws_mean_band_median_and_success_per_controller(table):
    fig = figures.parameter_figure(table, PAYLOAD, controllers=list(LAWS))
    l2_ax, success_ax = fig.axes
    assert len(l2_ax.lines) == 2 * len(LAWS) and len(l2_ax.collections) == len(LAWS)
    assert len(success_ax.lines) == len(LAWS) and len(success_ax.collections) == len(LAWS)
    assert success_ax.get_xlabel() == "robot.payload.mass (kg)"
    assert (l2_ax.get_ylabel(), success_ax.get_ylabel()) == ("L2 index (deg)", "settled (%)")
    for i, label in enumerate(LAWS):
        want = pick(table, controller=label, parameter=PAYLOAD.key, metric="l2_deg").sort_values("level")
        np.testing.assert_allclose(l2_ax.lines[i].get_xdata(), PAYLOADS)
        np.testing.assert_allclose(l2_ax.lines[i].get_ydata(), want["mean"])
        np.testing.assert_allclose(l2_ax.lines[len(LAWS) + i].get_ydata(), want["median"])
        np.testing.assert_allclose(success_ax.lines[i].get_ydata(), 100 * want["success_rate"])
    widths = [line.get_linewidth() for line in success_ax.lines]
    assert len(set(widths)) == len(LAWS), "coincident success lines must be nested by width"
    assert l2_ax.get_legend() is None and success_ax.get_legend() is None
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()][: len(LAWS)] == list(LAWS)


def test_per_joint_random_parameter_has_a_column_of_panels_per_joint(table):
    fig = figures.parameter_figure(table, FRICTION, controllers=list(LAWS))
    assert len(fig.axes) == 2 * len(JOINTS)
    bottom = fig.axes[len(JOINTS) :]
    assert [ax.get_xlabel() for ax in bottom] == [f"{c} (Nm)" for c in FRICTION.columns]
    assert [ax.get_title() for ax in fig.axes[: len(JOINTS)]] == list(JOINTS)
    means = pick(table, controller="pd", column=FRICTION.columns[0], metric="l2_deg").sort_values("level")["value"]
    np.testing.assert_allclose(fig.axes[0].lines[0].get_xdata(), means)


def test_heat_map_only_with_exactly_two_grid_parameters(folder, tmp_path):
    one = sorted(folder.glob("*.png"))
    assert [p.name for p in one] == ["l2_box.png", "vary_robot.frictionloss.png", "vary_robot.payload.mass.png"]
    grid, parameters = two_grid_rows()
    two = figures.write_figures(tmp_path, grid, parameters, seed=SEED)
    assert [p.name for p in two][-1] == figures.HEATMAP_FILE and len(two) == 1 + len(parameters) + 1
    for path in one + two:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_heat_map_panels_share_one_scale_and_show_the_cell_means():
    grid, (payload, delay, _) = two_grid_rows()
    runs = summary.final_rows(grid)
    fig = figures.heatmap_figure(runs, payload, delay)
    panels = [ax for ax in fig.axes if ax.images]
    assert [ax.get_title() for ax in panels] == list(LAWS)
    assert len({ax.images[0].get_clim() for ax in panels}) == 1
    assert len(fig.axes) == len(LAWS) + 1  # and the colour bar
    assert (panels[0].get_ylabel(), panels[0].get_xlabel()) == ("robot.payload.mass (kg)", "sim.delay_ticks (ticks)")
    for ax, label in zip(panels, LAWS, strict=True):
        mine = runs[runs["controller"] == label]
        want = mine.groupby([payload.key, delay.key])["l2_deg"].mean().unstack().to_numpy()
        np.testing.assert_allclose(ax.images[0].get_array().filled(np.nan), want)
        assert len(ax.texts) == want.size


# --- report.md -----------------------------------------------------------------------------------


def write(folder, rows, parameters, table, figure_paths):
    return report.write_report(
        folder,
        rows,
        parameters,
        name="robustness_payload",
        description="PD vs asinh vs atanh with a payload.",
        command="robotctl sweep configs/robustness_payload.yaml --workers 2",
        facts={"samples": 420, "runs": 1260, "wall time (s)": 41.5, "backend": "local", "workers": 2},
        figures=figure_paths,
        summary=table,
    )


def test_report_names_every_controller_links_every_figure_and_gives_the_facts(rows, table, folder):
    paths = sorted(folder.glob("*.png"))
    text = write(folder, rows, PARAMETERS, table, paths).read_text()
    assert (folder / REPORT_FILE).is_file()
    assert text.startswith("# robustness_payload\n")
    assert "`robotctl sweep configs/robustness_payload.yaml --workers 2`" in text
    for fact in ("| samples | 420 |", "| wall time (s) | 41.5 |", "| workers | 2 |"):
        assert fact in text
    for label in LAWS:
        assert f"| {label} |" in text and f"{label} L2 (deg)" in text
    for path in paths:
        assert f"]({path.name})" in text
    assert "[summary.csv](summary.csv)" in text
    assert "| robot.payload.mass (kg) |" in text and "| robot.frictionloss.elbow (Nm) |" in text


def test_best_is_the_lowest_l2_and_worst_the_first_failed_run(rows):
    runs = summary.final_rows(rows)
    for label in LAWS:
        best, worst = report.extremes(runs, label)
        mine = runs[runs["controller"] == label]
        assert runs.loc[best, "l2_deg"] == mine["l2_deg"].min()
        failed = mine[mine["status"] != "ok"]
        want = failed.index[0] if len(failed) else mine["l2_deg"].idxmax()
        assert worst == want and runs.loc[worst, "controller"] == label
    assert runs.loc[report.extremes(runs, "atanh")[1], "verdict"] == "diverged"
    assert report.extremes(runs.assign(l2_deg=np.nan), "pd") is None


def test_findings_follow_the_numbers(rows, table):
    overall, payload, *_ = report.findings(table, PARAMETERS, list(LAWS))
    means = pick(table, parameter="all", metric="l2_deg").set_index("controller")["mean"]
    assert overall.startswith(f"Over all samples, **{means.idxmin()}** has the lowest mean L2")
    # asinh (6 + 20 p) is best below the crossing at p = 0.25, pd (10 + 4 p) above it
    l2_part = payload.split("The highest success rate")[0]
    assert l2_part.index("asinh from 0 to") < l2_part.index("pd from")
    assert "atanh" not in l2_part
    swapped = summary.summary_table(
        synthetic_rows(laws={"pd": LAWS["asinh"], "asinh": LAWS["pd"], "atanh": LAWS["atanh"]}), PARAMETERS, seed=SEED
    )
    _, payload = report.findings(swapped, PARAMETERS, list(LAWS))[:2]
    l2_part = payload.split("The highest success rate")[0]
    assert l2_part.index("pd from 0 to") < l2_part.index("asinh from")


def test_stretches_are_the_per_level_leaders(table):
    rows = report.l2_rows(table, PAYLOAD.key, PAYLOAD.key)
    wide = report.wide(rows, list(LAWS))
    got = report.stretches(wide, "mean", "ci_low", "ci_high", lowest=True)
    per_level = [s.leaders[0] for s in got for _ in range(s.first, s.last + 1)]
    assert per_level == list(wide["mean"].idxmin(axis=1))
    assert got[0].first == 0 and got[-1].last == len(PAYLOADS) - 1
    for s in got:
        assert 0 <= s.clear <= s.last - s.first + 1
