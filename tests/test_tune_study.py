"""Optimiser studies (robotctl.tune.study, `robotctl tune --method a,b --repeats N`) on short real-MuJoCo specs."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import robotctl.tune.study as study_module
from robotctl.cli import app
from robotctl.errors import SpecError, UnknownNameError
from robotctl.optim import UnknownOptionError, optimiser_options
from robotctl.stats import holm
from robotctl.tune import tune
from robotctl.tune.study import plan_study, run_study

from .test_tune import history_values, short_spec, short_spec_data

METHODS = ["pso", "ga", "gso", "cmaes"]
TINY = {"population": 6, "iterations": 3, "seed": 5}  # R = 6 x (3 + 1) = 24 rollouts per run


def values(runs: pd.DataFrame) -> pd.DataFrame:
    """A runs table without what depends on the clock or the folder."""
    return runs.drop(columns=["wall_time_s", "run_dir"])


def test_every_method_gets_the_same_population_and_at_most_the_same_rollouts():
    sp = plan_study(short_spec(duration=0.25), methods=METHODS, repeats=2, **TINY)
    assert sp.rollouts == 24
    planned = {m: o.evaluations for m, o in sp.options.items()}
    # pso and cmaes evaluate the whole population every iteration; ga and gso (elite 2) fit more generations
    assert planned == {"pso": 24, "ga": 6 + 4 * 4, "gso": 6 * (1 + 2) + 1 * 4, "cmaes": 24}
    for m, o in sp.options.items():
        assert o.population == 6 and o.evaluations <= sp.rollouts
        grown = optimiser_options(m, population=6, iterations=o.total_iterations + 1)
        assert grown.evaluations > sp.rollouts  # the largest budget that fits
    # the same seeds for every method, from SeedSequence(seed)
    assert sp.seeds == tuple(int(s) for s in np.random.SeedSequence(5).generate_state(2))
    result = run_study(sp, write=False, workers=1)
    runs = result.runs
    assert list(runs["method"]) == METHODS * 2 and list(runs["repeat"]) == [1] * 4 + [2] * 4
    assert list(runs["seed"]) == [sp.seeds[0]] * 4 + [sp.seeds[1]] * 4
    assert list(runs["rollouts"]) == [planned[m] for m in runs["method"]]
    assert (runs["fitness"] <= runs["start_fitness"]).all()  # the start gains are in iteration 0 of every run
    stats = result.stats.set_index(["metric", "method"])
    assert stats.loc[("fitness", "ga"), "rollouts"] == 22


def test_the_study_folder_holds_the_tables_the_figure_and_every_run(tmp_path):
    spec = short_spec(duration=0.25)
    sp = plan_study(spec, methods=["pso", "ga", "cmaes"], repeats=3, **TINY)
    result = run_study(sp, out=tmp_path)
    for name in study_module.FILES:
        assert (tmp_path / name).stat().st_size > 0, name
    runs = pd.read_csv(tmp_path / "runs.csv")
    assert list(runs.columns[: len(study_module.RUN_COLUMNS)]) == list(study_module.RUN_COLUMNS)
    assert "kp.base" in runs.columns and len(runs) == 9
    pd.testing.assert_frame_equal(values(runs), values(result.runs), check_dtype=False)
    # the statistics, by hand from the runs table
    stats = pd.read_csv(tmp_path / "stats.csv")
    assert list(stats.columns) == list(study_module.STAT_COLUMNS)
    from scipy.stats import kruskal

    for metric in ("fitness", "l2_deg"):
        groups = {m: runs.loc[runs["method"] == m, metric].to_numpy() for m in sp.methods}
        rows = stats[stats["metric"] == metric].set_index("method")
        for m, v in groups.items():
            assert rows.loc[m, "mean"] == pytest.approx(v.mean(), rel=1e-12)
            assert rows.loc[m, "max"] == v.max() and rows.loc[m, "median"] == np.median(v)
            assert rows.loc[m, "var"] == pytest.approx(v.var(ddof=1), rel=1e-9)
        h, p = kruskal(*groups.values())
        assert rows["kruskal_h"].iloc[0] == pytest.approx(h) and rows["kruskal_p"].iloc[0] == pytest.approx(p)
    pairs = pd.read_csv(tmp_path / "pairwise.csv")
    assert list(pairs.columns) == list(study_module.PAIRWISE_COLUMNS) and len(pairs) == 2 * 3
    for _, family in pairs.groupby("metric"):
        np.testing.assert_allclose(family["p_holm"], holm(family["p"].to_numpy()), rtol=1e-12)
    # the convergence bands: quartiles over the runs' histories of the best fitness, read as the L2 index
    conv = pd.read_csv(tmp_path / "convergence.csv")
    histories = [pd.read_csv(tmp_path / d / "history.csv") for d in runs.loc[runs["method"] == "ga", "run_dir"]]
    ga = conv[conv["method"] == "ga"]
    best = np.sqrt(np.array([h["best"].to_numpy() for h in histories]))
    np.testing.assert_allclose(ga["median"], np.median(best, axis=0), rtol=1e-12)
    np.testing.assert_allclose(ga["q25"], np.quantile(best, 0.25, axis=0), rtol=1e-12)
    assert ga["rollouts"].tolist() == histories[0]["rollouts"].tolist() == [6, 10, 14, 18, 22]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["runs_done"] == summary["runs_planned"] == 9 and summary["interrupted"] is False
    assert summary["seeds"] == list(sp.seeds) and summary["budget"]["rollouts_max"] == 24
    assert summary["budget"]["per_method"]["ga"]["rollouts"] == 22
    assert summary["files"] == list(study_module.FILES)
    # every run can be repeated from its own folder: its spec.yaml is the study's spec with its tune: section
    row = runs.iloc[4]
    run_dir = tmp_path / row["run_dir"]
    for name in ("tuned.yaml", "history.csv", "convergence.png", "summary.json", "spec.yaml"):
        assert (run_dir / name).is_file()
    again = tune(run_dir / "spec.yaml", write=False)
    assert again.method == row["method"] and again.summary["seed"] == row["seed"]
    pd.testing.assert_frame_equal(
        history_values(again), pd.read_csv(run_dir / "history.csv").drop(columns=["elapsed_s"]), check_dtype=False
    )
    assert again.best["fitness"] == row["fitness"]


def test_same_study_on_any_number_of_workers():
    spec = short_spec(duration=0.25)
    sp = plan_study(spec, methods=["gso", "cmaes"], repeats=2, **TINY)
    one = run_study(sp, write=False, workers=1)
    two = run_study(sp, write=False, workers=2)
    pd.testing.assert_frame_equal(values(one.runs), values(two.runs))
    pd.testing.assert_frame_equal(one.stats, two.stats)
    pd.testing.assert_frame_equal(one.convergence, two.convergence)
    other = run_study(plan_study(spec, methods=["gso", "cmaes"], repeats=2, **{**TINY, "seed": 6}), write=False)
    assert not values(one.runs).equals(values(other.runs))


def test_ctrl_c_keeps_the_finished_runs(tmp_path):
    sp = plan_study(short_spec(duration=0.25), methods=["pso", "cmaes"], repeats=3, **TINY)

    def ctrl_c(what, done, total):
        if 2 < done < 3 and "iteration 1" in what:  # during the third run
            os.kill(os.getpid(), signal.SIGINT)  # what Ctrl-C sends: that run stops after this iteration

    result = run_study(sp, out=tmp_path, progress=ctrl_c)
    assert result.interrupted and len(result.runs) == 2
    assert list(result.runs["method"]) == ["pso", "cmaes"]
    assert len(pd.read_csv(tmp_path / "runs.csv")) == 2
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["runs_done"] == 2 and summary["runs_planned"] == 6
    assert summary["interrupted_run"] == {"method": "pso", "seed": sp.seeds[1], "run_dir": "runs/pso-2"}
    assert json.loads((tmp_path / "runs" / "pso-2" / "summary.json").read_text())["interrupted"] is True
    assert (tmp_path / "stats.csv").is_file() and (tmp_path / "convergence.png").is_file()
    # stop() does the same without a signal; nothing finished: empty tables, still written
    none = run_study(sp, out=tmp_path / "none", stop=lambda: True)
    assert none.interrupted and len(none.runs) == 0 and none.partial is None
    assert json.loads((tmp_path / "none" / "summary.json").read_text())["runs_done"] == 0


def test_an_interrupted_study_resumes_to_the_tables_of_one_without_a_break(tmp_path):
    sp = plan_study(short_spec(duration=0.25), methods=["pso", "cmaes"], repeats=2, **TINY)
    whole = run_study(sp, out=tmp_path / "whole", workers=1)

    def ctrl_c(what, done, total):
        if 2 < done < 3 and "iteration 1" in what:  # during the third run
            os.kill(os.getpid(), signal.SIGINT)

    cut = run_study(sp, out=tmp_path / "cut", progress=ctrl_c, workers=1)
    assert cut.interrupted and len(cut.runs) == 2
    seen = []
    resumed = run_study(sp, resume=tmp_path / "cut", workers=1, progress=lambda what, d, t: seen.append(what))
    assert not resumed.interrupted and len(resumed.runs) == 4
    assert [w for w in seen if "kept" in w] == ["pso 1/2 (kept)", "cmaes 1/2 (kept)"]
    pd.testing.assert_frame_equal(values(resumed.runs), values(whole.runs))
    for name in ("stats.csv", "pairwise.csv", "convergence.csv"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name
    assert json.loads((tmp_path / "cut" / "summary.json").read_text())["runs_done"] == 4


def test_a_folder_of_another_study_or_none_is_refused_before_any_rollout(tmp_path):
    spec = short_spec(duration=0.25)
    sp = plan_study(spec, methods=["pso", "cmaes"], repeats=2, **TINY)
    run_study(sp, out=tmp_path / "s", stop=lambda: True)
    other = plan_study(spec, methods=["pso", "cmaes"], repeats=2, **{**TINY, "seed": 6})
    with pytest.raises(study_module.StudyFolderError, match="the folder holds another study"):
        run_study(other, resume=tmp_path / "s")
    with pytest.raises(study_module.StudyFolderError, match=r"not a study folder \(no plan.json\)"):
        run_study(sp, resume=tmp_path)
    with pytest.raises(study_module.StudyFolderError, match="no such folder"):
        run_study(sp, resume=tmp_path / "nowhere")


def test_the_cli_prints_how_to_resume_and_resumes(tmp_path):
    spec = short_file(tmp_path)
    args = ["tune", spec, "-m", "pso,cmaes", "--repeats", "2", *TINY_ARGS]
    folder = tmp_path / "s"
    run_study(plan_study(spec, methods=["pso", "cmaes"], repeats=2, population=4, iterations=2),
              out=folder, stop=lambda: True)  # nothing ran: every run is left to the resume  # fmt: skip
    res = runner.invoke(app, [*args, "--resume", str(folder)])
    assert res.exit_code == 0, res.output
    assert len(pd.read_csv(folder / "runs.csv")) == 4
    again = runner.invoke(app, [*args, "--seed", "9", "--resume", str(folder)])
    assert again.exit_code == 2
    assert again.output.strip().startswith(f"error: --resume {folder}: the folder holds another study")
    single = runner.invoke(app, ["tune", spec, *TINY_ARGS, "--resume", str(folder)])
    assert single.exit_code == 2 and "--resume: only a study resumes" in single.output


def test_the_plan_is_checked_before_any_rollout():
    spec = short_spec(duration=0.25)
    with pytest.raises(UnknownNameError, match="unknown optimiser 'simplex'; known: cmaes, ga, gso, pso"):
        plan_study(spec, methods=["pso", "simplex"])
    with pytest.raises(SpecError, match="distinct"):
        plan_study(spec, methods=["pso", "pso"])
    with pytest.raises(SpecError, match="repeats: expected an integer >= 1, got 0"):
        plan_study(spec, methods=["pso"], repeats=0)
    with pytest.raises(SpecError, match=r"tune.options.ga_iterations: a study sets every method's budget"):
        plan_study(short_spec(duration=0.25, options={"ga_iterations": 3}), methods=["gso", "pso"])
    with pytest.raises(UnknownOptionError, match="'bogus' is an option of none of pso, ga; known: c1, c2, crossover"):
        plan_study(short_spec(duration=0.25, options={"bogus": 1}), methods=["pso", "ga"])
    # each method takes the names it knows: crossover goes to ga only, velocity_clamp to pso only
    sp = plan_study(short_spec(duration=0.25, options={"crossover": 0.5, "velocity_clamp": 0.2}), methods=["pso", "ga"])
    assert sp.options["ga"].crossover == 0.5 and sp.options["pso"].velocity_clamp == 0.2
    assert sp.run_spec(0, "pso").tune.options == {"velocity_clamp": 0.2}
    # a spec naming several methods is a study: one tuning refuses it
    several = short_spec(duration=0.25, method=["pso", "ga"], repeats=2)
    with pytest.raises(SpecError, match=r"tune.method: names 2 methods \(pso, ga\), a study"):
        tune(several, write=False)
    sp = plan_study(several, **TINY)
    assert sp.methods == ("pso", "ga") and sp.repeats == 2
    assert plan_study(short_spec(duration=0.25, method=["pso", "ga"])).repeats == study_module.DEFAULT_REPEATS


runner = CliRunner()


def short_file(tmp_path, **tune_section) -> str:
    data = short_spec_data(duration=0.25)
    if tune_section:
        data["tune"] = tune_section
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


TINY_ARGS = ["--population", "4", "--iterations", "2"]


def test_cli_study_prints_the_tables_and_writes_the_folder(tmp_path):
    out = tmp_path / "study"
    res = runner.invoke(
        app, ["tune", short_file(tmp_path), "-m", "pso, cmaes", "--repeats", "2", *TINY_ARGS, "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert "Holm" in res.output and "P(a < b)" in res.output and f"study folder: {out}" in res.output
    assert len(pd.read_csv(out / "runs.csv")) == 4
    # --json: the summary, the runs and the folder
    args = ["-m", "ga,gso", *TINY_ARGS, "--repeats", "1", "--json", "-o", str(out / "j")]
    res = runner.invoke(app, ["tune", short_file(tmp_path), *args])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["summary"]["methods"] == ["ga", "gso"] and len(data["runs"]) == 2
    assert data["study_dir"] == str(out / "j") and data["interrupted"] is False
    # -q: only the folder
    res = runner.invoke(app, ["tune", short_file(tmp_path), "-m", "pso", "--repeats", "1", *TINY_ARGS, "-q",
                              "-o", str(out / "q")])  # fmt: skip
    assert res.exit_code == 0 and res.output.strip() == f"study folder: {out / 'q'}"


def test_cli_spec_with_a_study_section_runs_it(tmp_path):
    spec = short_file(tmp_path, method=["cmaes", "pso"], repeats=1, population=4, iterations=1)
    res = runner.invoke(app, ["tune", spec, "-q", "-o", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    assert pd.read_csv(tmp_path / "s" / "runs.csv")["method"].tolist() == ["cmaes", "pso"]
    # --method with one name overrides the spec's list: one ordinary tuning
    res = runner.invoke(app, ["tune", spec, "-m", "pso", "-q", "-o", str(tmp_path / "one")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "one" / "tuned.yaml").is_file() and not (tmp_path / "one" / "runs.csv").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-m", "pso,nelder-mead"], "error: unknown optimiser 'nelder-mead'; known: cmaes, ga, gso, pso"),
        (["-m", "pso,pso"], "error: --method 'pso,pso': 'pso' is named twice"),
        (["-m", ","], "error: --method ',': expected one or more of pso, ga, gso, cmaes"),
    ],
)
def test_cli_bad_method_list_is_one_line_exit_2(tmp_path, args, message):
    res = runner.invoke(app, ["tune", short_file(tmp_path), *args, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and res.output.strip() == message
    assert not (tmp_path / "o").exists()


def test_cli_repeats_below_1_exits_2(tmp_path, monkeypatch):
    def no_study(*a, **k):  # pragma: no cover - reaching this means the bad value was accepted
        raise AssertionError("plan_study() was called")

    monkeypatch.setattr(study_module, "plan_study", no_study)
    res = runner.invoke(app, ["tune", short_file(tmp_path), "-m", "pso,ga", "--repeats", "0"])
    assert res.exit_code == 2 and "--repeats" in res.output and "Traceback" not in res.output


def test_cli_interrupted_study_exits_130_and_keeps_the_finished_runs(tmp_path, monkeypatch):
    real = study_module.run_study
    calls = []

    def after_one_run(*a, **k):
        return real(*a, **k, stop=lambda: calls.append(1) or len(calls) > 4)  # 3 iterations + the check between

    monkeypatch.setattr(study_module, "run_study", after_one_run)
    out = tmp_path / "o"
    res = runner.invoke(app, ["tune", short_file(tmp_path), "-m", "pso,ga", *TINY_ARGS, "--out", str(out)])
    assert res.exit_code == 130, res.output
    assert "interrupted after 1 of 20 runs" in res.output
    assert pd.read_csv(out / "runs.csv")["method"].tolist() == ["pso"]
