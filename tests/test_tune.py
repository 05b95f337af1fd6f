"""Gain tuning (robotctl.tune, `robotctl tune`) on shortened real-MuJoCo specs (0.5 s, small swarms)."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import robotctl.tune as tune_module
import robotctl.tune.output as tune_output
from robotctl.build import build
from robotctl.cli import app
from robotctl.errors import SpecError, UnknownNameError
from robotctl.metrics import l2_index
from robotctl.resources import CONFIGS_DIR
from robotctl.robot import MJCF_DIR
from robotctl.sim import simulate
from robotctl.spec import TuneSpec, load_spec, spec_from_dict
from robotctl.tune import DEFAULT_SPEC, PAPER_BOX, Scores, make_problem, tune

SMALL = {"population": 6, "iterations": 3, "seed": 7}


def short_spec_data(config: str = "asinh.yaml", duration: float = 0.5) -> dict:
    data = yaml.safe_load((CONFIGS_DIR / config).read_text())
    data["task"]["duration"] = duration
    return data


def short_spec(config: str = "asinh.yaml", duration: float = 0.5, **tune_section):
    data = short_spec_data(config, duration)
    if tune_section:
        data["tune"] = tune_section
    return spec_from_dict(data, source=CONFIGS_DIR / config)


def history_values(result) -> pd.DataFrame:
    return result.history.drop(columns=["elapsed_s"])


def rerun(spec, label, gains):
    """The single-run loop (what `robotctl run` does) with the given gains."""
    exp = build(spec)
    c = exp.controllers[label]
    one = type(c)({k: np.asarray(v) for k, v in gains.items()})
    return exp, simulate(exp.robot, one, exp.schedule, control_dt=exp.control_dt, encoders=exp.encoders)


def test_tuning_never_worse_than_start_and_respects_torque_limits(tmp_path):
    spec = short_spec()
    result = tune(spec, method="pso", out=tmp_path, **SMALL)
    assert result.best["fitness"] <= result.start["fitness"]
    best_per_iteration = result.history["best"].to_numpy()
    assert np.all(np.diff(best_per_iteration) <= 0)
    # Table 2's gains saturate the 4 Nm elbow on this model: penalised, and the tuned gains do not
    assert result.start["saturated_fraction"] > 0
    assert result.start["fitness"] > TuneSpec().penalty
    assert result.best["saturated_fraction"] == 0 and result.best["fitness"] < 1e6
    # the tuned gains, re-run through the single-run loop: no clipped tick, same fitness
    exp, traj = rerun(spec, "asinh", result.tuned_gains)
    assert not (np.abs(traj.tau_cmd[:-1]) > exp.robot.torque_limits).any()
    l2 = l2_index(traj.time, np.degrees(traj.error))
    assert l2 == pytest.approx(result.best["l2_deg"], rel=1e-12)
    assert l2**2 == pytest.approx(result.best["fitness"], rel=1e-12)
    for gain, (lo, hi) in PAPER_BOX.items():
        assert np.all(np.array(result.tuned_gains[gain]) >= lo) and np.all(np.array(result.tuned_gains[gain]) <= hi)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["rollouts"] == 6 * (3 + 1) and summary["iterations_run"] == 3
    # history.csv: the best in the objective's units beside the penalised fitness, the feasible share
    history = pd.read_csv(tmp_path / "history.csv")
    feasible = history["best_feasible"].to_numpy(dtype=bool)
    assert feasible[-1]
    np.testing.assert_array_equal(history["best"][feasible], history["best_objective"][feasible])
    np.testing.assert_allclose(history["best_l2_deg"] ** 2, history["best_objective"], rtol=1e-12)
    assert history["best_l2_deg"].iloc[-1] == pytest.approx(result.best["l2_deg"], rel=1e-12)
    fractions = history["feasible_fraction"].to_numpy()
    assert np.all((fractions >= 0) & (fractions <= 1)) and np.all(fractions * 6 == np.round(fractions * 6))
    for name in ("tuned.yaml", "history.csv", "convergence.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.parametrize("method", ["pso", "cmaes"])
def test_same_seed_same_history_any_workers(method):
    spec = short_spec(duration=0.25)
    a = tune(spec, method=method, workers=1, write=False, **SMALL)
    b = tune(spec, method=method, workers=2, write=False, **SMALL)
    pd.testing.assert_frame_equal(history_values(a), history_values(b))
    assert a.tuned_gains == b.tuned_gains
    c = tune(spec, method=method, write=False, **{**SMALL, "seed": 8})
    assert not history_values(a).equals(history_values(c))


def test_every_method_tunes_never_worse_than_the_start():
    spec = short_spec(duration=0.25)
    for method in ("ga", "gso", "cmaes"):
        r = tune(spec, method=method, write=False, population=4, iterations=2, seed=1)
        assert r.best["fitness"] <= r.start["fitness"]
        assert len(r.history) == 3 and r.history["phase"].iloc[-1] == {"gso": "pso"}.get(method, method)


def test_cmaes_tunes_inside_the_box_from_the_start_gains():
    spec = short_spec(duration=0.25)
    a = tune(spec, method="cmaes", write=False, **SMALL)
    # the starting gains are candidate 0 of iteration 0: tuning never ends worse; a full budget in rollouts
    exp, traj = rerun(spec, "asinh", a.start["gains"])
    start_l2 = l2_index(traj.time, np.degrees(traj.error))
    assert a.start["l2_deg"] == pytest.approx(start_l2, rel=1e-12)
    assert a.best["fitness"] <= a.start["fitness"] and a.history["best"].is_monotonic_decreasing
    assert a.summary["rollouts"] == 6 * (3 + 1) and a.summary["method_options"]["sigma0"] == 0.25
    for gain, (lo, hi) in PAPER_BOX.items():
        assert np.all(np.array(a.tuned_gains[gain]) >= lo) and np.all(np.array(a.tuned_gains[gain]) <= hi)


@pytest.mark.parametrize("objective", ["paper", "abs_error"])
def test_objectives_match_their_definitions(objective):
    spec = short_spec(duration=0.25, objective=objective, steady_window=0.4, sigma_kv=2.0)
    result = tune(spec, write=False, population=3, iterations=1, seed=0)
    exp, traj = rerun(spec, "asinh", result.tuned_gains)
    err = np.degrees(traj.error)
    dt, T = exp.control_dt, exp.schedule.duration
    if objective == "paper":  # eq. 18a + 18b
        h = (1 - 0.01 * np.exp(-0.01 * np.cosh(traj.qdot_est))) ** 2
        expected = np.sum(err**2) * dt / T + 2.0 * np.sum(h) * dt / T
    else:  # eq. 42 over the last 40 % of the segment
        window = traj.time >= T - 0.4 * T - 1e-9
        expected = np.abs(err[window]).sum(axis=1).mean()
    assert result.best["objective"] == pytest.approx(expected, rel=1e-10)
    penalised = result.best["saturated_fraction"] > 0
    assert result.best["fitness"] == pytest.approx(
        expected + (1e6 * (1 + result.best["saturated_fraction"]) if penalised else 0.0), rel=1e-10
    )


def test_search_space_rules():
    # reyes_3dof with kp/kv: the paper's box, kp_1..kp_3, kv_1..kv_3
    spec = short_spec()
    exp = build(spec)
    p = make_problem(spec, exp, "asinh", TuneSpec())
    assert p.free == [("kp", 0), ("kp", 1), ("kp", 2), ("kv", 0), ("kv", 1), ("kv", 2)]
    assert p.lower.tolist() == PAPER_BOX["kp"][0] + PAPER_BOX["kv"][0]
    # other robots: [0.1 x, 10 x] the starting gains
    spec5 = short_spec("pid_arm5.yaml")
    exp5 = build(spec5)
    p5 = make_problem(spec5, exp5, "pid", TuneSpec())
    assert p5.dim == 15 and np.allclose(p5.upper / p5.lower, 100.0)
    # explicit bounds: lower == upper fixes a joint, a gain left out keeps its start value
    settings = TuneSpec(bounds={"kp": ([1.0, 2.0, 3.0], [10.0, 2.0, 4.0])})
    p = make_problem(spec, exp, "asinh", settings)
    assert p.free == [("kp", 0), ("kp", 2)]
    gains = p.gains(np.array([[5.0, 3.5]]))
    assert gains["kp"].tolist() == [[5.0, 2.0, 3.5]] and gains["kv"].tolist() == [[13.2, 11.5, 2.64]]
    with pytest.raises(SpecError, match="no gain 'kd'"):
        make_problem(spec, exp, "asinh", TuneSpec(bounds={"kd": (1.0, 2.0)}))
    with pytest.raises(SpecError, match=r"expected 3 values"):
        make_problem(spec, exp, "asinh", TuneSpec(bounds={"kp": ([1.0, 2.0], [3.0, 4.0])}))
    data = short_spec_data("pid_arm5.yaml")
    data["controllers"][0]["gains"]["ki"] = 0
    zero = spec_from_dict(data)
    with pytest.raises(SpecError, match="give tune.bounds.ki"):
        make_problem(zero, build(zero), "pid", TuneSpec())
    with pytest.raises(UnknownNameError, match="known: asinh"):
        tune(spec, controller="nope", write=False)


def test_only_asinh_gets_the_papers_box_on_reyes():
    """pd and atanh on reyes_3dof search [0.1 x, 10 x] their own starting gains, unless tune.bounds says otherwise."""
    spec = short_spec("compare_setpoint.yaml")
    exp = build(spec)
    asinh = make_problem(spec, exp, "asinh", TuneSpec())
    assert asinh.lower.tolist() == PAPER_BOX["kp"][0] + PAPER_BOX["kv"][0]
    assert asinh.upper.tolist() == PAPER_BOX["kp"][1] + PAPER_BOX["kv"][1]
    for label in ("pd", "atanh"):
        p = make_problem(spec, exp, label, TuneSpec())
        start = p.x_start()
        np.testing.assert_allclose(p.lower, 0.1 * start, rtol=1e-15)
        np.testing.assert_allclose(p.upper, 10.0 * start, rtol=1e-15)
    # Table 2's atanh elbow Kv = 3.62 lies outside the paper's box (kv_3 <= 3.1): no longer clipped into it
    assert tune_module.plan(spec, controller="atanh").outside is False
    atanh_start = make_problem(spec, exp, "atanh", TuneSpec()).start["kv"]
    assert atanh_start[2] == 3.62 > PAPER_BOX["kv"][1][2]
    given = make_problem(spec, exp, "atanh", TuneSpec(bounds={"kv": ([1.0, 2.0, 3.0], [10.0, 20.0, 30.0])}))
    assert given.free == [("kv", 0), ("kv", 1), ("kv", 2)] and given.upper.tolist() == [10.0, 20.0, 30.0]


class FakeBackend:
    """Hands out the given Scores, one per call (as a backend does per iteration)."""

    workers = 1

    def __init__(self, batches):
        self.batches = list(batches)

    def __call__(self, X):
        return self.batches.pop(0)

    def close(self):
        pass


def scores(fitness, saturated, status):
    fitness = np.array(fitness, dtype=float)
    return Scores(fitness, fitness.copy(), np.sqrt(fitness), np.array(saturated, float), np.array(status))


def test_history_counts_feasible_candidates_and_keeps_the_best_objective():
    from robotctl.interrupts import SigintGuard
    from robotctl.optim import IterationRecord
    from robotctl.tune.driver import Search

    tp = tune_module.plan(short_spec(duration=0.25))
    batches = [  # iteration 0: everything saturates or diverges; iteration 1: two of four feasible
        scores(
            [1e6 + 400.0, 1e6 + 900.0, np.inf, 1e6 + 100.0], [0.1, 0.2, np.nan, 0.01], ["ok", "ok", "diverged", "ok"]
        ),
        scores([1e6 + 50.0, 144.0, 169.0, np.inf], [0.001, 0.0, 0.0, np.nan], ["ok", "ok", "ok", "diverged"]),
    ]
    search = Search(tp, FakeBackend(batches), SigintGuard(enabled=False), progress=None, stop=None)
    x = tp.problem.x_start()
    for i in range(2):
        search.fitness(np.repeat(x[None], 4, axis=0))
        search.callback(IterationRecord(i, search.best["fitness"], 0.0, 0.0, x, "pso"))
    history = pd.DataFrame(search.rows)
    assert history["feasible_fraction"].tolist() == [0.0, 0.5]
    assert history["best_feasible"].tolist() == [False, True]
    assert history["best_objective"].tolist() == [1e6 + 100.0, 144.0]  # Scores.objective of the best
    assert history["best_l2_deg"].tolist() == [np.sqrt(1e6 + 100.0), 12.0]
    assert list(history.columns[:7]) == ["iteration", "phase", "best", "mean", "worst", "rollouts", "elapsed_s"]


def test_readings_cover_every_objective():
    from robotctl.tune.objectives import OBJECTIVES, READINGS

    assert set(READINGS) == set(OBJECTIVES.names())
    assert READINGS["l2"].of(np.array([144.0])).tolist() == [12.0] and READINGS["l2"].unit == "deg"


def test_stop_after_current_iteration_still_writes(tmp_path):
    spec = short_spec(duration=0.25)

    def ctrl_c(record, done, total):
        if record.iteration == 1:
            os.kill(os.getpid(), signal.SIGINT)  # what Ctrl-C sends; handled: stop after this iteration

    result = tune(spec, out=tmp_path, progress=ctrl_c, **{**SMALL, "iterations": 5})
    assert result.interrupted and list(result.history["iteration"]) == [0, 1]
    assert json.loads((tmp_path / "summary.json").read_text())["interrupted"] is True
    assert (tmp_path / "tuned.yaml").is_file()


def test_ray_backend_gives_the_local_result():
    ray = pytest.importorskip("ray")  # the optional extra: pip install -e ".[ray]"
    from robotctl.tune.study import plan_study, run_study

    spec = short_spec(duration=0.25)
    local = tune(spec, backend="local", write=False, **SMALL)
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING", log_to_driver=False)
    try:
        remote = tune(spec, backend="ray", write=False, **SMALL)
        remote3 = tune(spec, backend="ray", workers=3, write=False, **SMALL)
        remote_cmaes = tune(spec, backend="ray", method="cmaes", write=False, **SMALL)
        study = {"methods": ["ga", "cmaes"], "repeats": 2, **SMALL}
        remote_study = run_study(plan_study(spec, backend="ray", **study), write=False)
    finally:
        ray.shutdown()
    local_study = run_study(plan_study(spec, **study), write=False)
    clock = ["wall_time_s", "run_dir"]
    pd.testing.assert_frame_equal(local_study.runs.drop(columns=clock), remote_study.runs.drop(columns=clock))
    pd.testing.assert_frame_equal(history_values(local), history_values(remote))
    pd.testing.assert_frame_equal(history_values(local), history_values(remote3))
    local_cmaes = tune(spec, method="cmaes", write=False, **SMALL)
    pd.testing.assert_frame_equal(history_values(local_cmaes), history_values(remote_cmaes))
    assert remote.summary["workers"] == 2 and remote.summary["backend"] == "ray"


runner = CliRunner()


def test_cli_writes_a_tuned_spec_that_run_accepts(tmp_path, monkeypatch):
    # a spec in another folder, naming its robot by a relative path
    spec_dir = tmp_path / "specs"
    spec_dir.mkdir()
    data = short_spec_data(duration=0.25)
    data["robot"]["model"] = os.path.relpath(MJCF_DIR / "reyes_3dof" / "scene.xml", spec_dir)
    (spec_dir / "mine.yaml").write_text(yaml.safe_dump(data))
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "tuned"
    res = runner.invoke(
        app,
        ["tune", "specs/mine.yaml", "--method", "pso", "--population", "4", "--iterations", "2", "--out", str(out)],
    )
    assert res.exit_code == 0, res.output
    assert "tuned" in res.output and "L2: deg" in res.output
    tuned = out / "tuned.yaml"
    loaded = load_spec(tuned)
    assert loaded.name == "asinh-tuned" and os.path.isabs(loaded.robot.model)
    history = pd.read_csv(out / "history.csv")
    assert list(history.columns[:5]) == ["iteration", "phase", "best", "mean", "worst"]
    assert "kp.base" in history.columns
    run = runner.invoke(app, ["run", str(tuned), "--out", str(tmp_path / "run"), "--quiet"])
    assert run.exit_code == 0, run.output
    metrics = pd.read_csv(tmp_path / "run" / "metrics.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert metrics["l2_deg"].iloc[0] == pytest.approx(summary["best"]["l2_deg"], rel=1e-12)


def test_tuned_yaml_keeps_the_tune_section(tmp_path):
    tune_section = {
        "method": "ga",
        "population": 4,
        "iterations": 1,
        "objective": "abs_error",
        "steady_window": 0.4,
        "bounds": {"kp": [[1.0, 2.0, 3.0], [80.0, 120.0, 5.0]]},
    }
    spec = short_spec(duration=0.25, **tune_section)
    result = tune(spec, out=tmp_path)
    loaded = load_spec(tmp_path / "tuned.yaml")
    assert loaded.tune == spec.tune and loaded.tune.method == "ga" and loaded.tune.steady_window == 0.4
    assert yaml.safe_load((tmp_path / "tuned.yaml").read_text())["tune"]["bounds"] == tune_section["bounds"]
    assert loaded.controllers[0].gains == {g: list(v) for g, v in result.tuned_gains.items()}


def _words(output: str) -> str:
    """Output with rich's box drawing and line wrapping taken out."""
    return " ".join(output.replace("│", " ").split())


def test_cli_bad_input_exits_2_with_one_line(tmp_path):
    res = runner.invoke(app, ["tune", str(DEFAULT_SPEC), "--method", "nelder-mead"])
    assert res.exit_code == 2  # one line, the optimisers listed (--method takes a comma list, so no parser choice)
    assert res.output.strip() == "error: unknown optimiser 'nelder-mead'; known: cmaes, ga, gso, pso"
    res = runner.invoke(app, ["tune", str(DEFAULT_SPEC), "--backend", "slurm"])
    assert res.exit_code == 2 and "'slurm' is not one of 'local', 'ray'" in _words(res.output)
    res = runner.invoke(app, ["tune", str(tmp_path / "missing.yaml")])
    assert res.exit_code == 2 and "no such spec file" in res.output
    spec = yaml.safe_load(DEFAULT_SPEC.read_text())
    spec["tune"] = {"method": "nelder-mead"}
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(spec))
    res = runner.invoke(app, ["tune", str(tmp_path / "bad.yaml")])
    assert res.exit_code == 2
    assert "unknown optimiser 'nelder-mead'; known: cmaes, ga, gso, pso" in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_cli_choices_are_shown_in_the_help():
    help_text = runner.invoke(app, ["tune", "--help"]).output
    assert "[pso|ga|gso|cmaes]" in help_text.replace("<", "[").replace(">", "]")
    assert "[local|ray]" in help_text.replace("<", "[").replace(">", "]")


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--iterations", "0"], "--iterations"),
        (["--population", "1"], "--population"),
        (["--population", "0"], "--population"),
    ],
)
def test_cli_budget_below_the_minimum_exits_2(tmp_path, monkeypatch, args, option):
    def no_tuning(*a, **k):  # pragma: no cover - reaching this means the bad value was accepted
        raise AssertionError("tune() was called")

    monkeypatch.setattr(tune_module, "tune", no_tuning)
    res = runner.invoke(app, ["tune", str(DEFAULT_SPEC), *args, "--out", str(tmp_path / "o")])
    assert res.exit_code == 2, res.output
    assert option in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()


def test_tune_dir_stamps_a_new_folder_each_time(tmp_path, monkeypatch):
    monkeypatch.setattr(tune_output, "EXPERIMENTS_DIR", tmp_path)
    spec = load_spec(DEFAULT_SPEC)
    first = tune_output.tune_dir(spec, "pso")
    second = tune_output.tune_dir(spec, "pso")
    assert first.parent == second.parent == tmp_path / f"{spec.name}-tune-pso"
    assert first != second and first.is_dir() and second.is_dir()
    assert tune_output.tune_dir(spec, "pso", tmp_path / "given") == tmp_path / "given"
    assert (tmp_path / "given").is_dir()


def test_cli_interrupted_exits_130(tmp_path, monkeypatch):
    real = tune_module.tune
    spec = tmp_path / "short.yaml"
    spec.write_text(yaml.safe_dump(short_spec_data(duration=0.25)))
    monkeypatch.setattr(tune_module, "tune", lambda *a, **k: real(*a, **k, stop=lambda: True))
    res = runner.invoke(app, ["tune", str(spec), "--population", "3", "--out", str(tmp_path / "o")])
    assert res.exit_code == 130, res.output
    assert (tmp_path / "o" / "tuned.yaml").is_file()


def test_default_spec_is_the_papers_asinh_experiment():
    spec = load_spec(DEFAULT_SPEC)
    assert spec.name == "asinh" and spec.controllers[0].kind == "asinh"


@pytest.mark.parametrize("label", ["computed_torque", "pd_plus"])
def test_tuning_a_tracking_law_scores_the_error_to_the_moving_reference_as_the_run_does(tmp_path, label) -> None:
    from robotctl.runner import run

    data = yaml.safe_load((CONFIGS_DIR / "tracking_sine.yaml").read_text())
    data["task"]["duration"] = 0.5
    data["outputs"] = {"rerun": False, "figures": False, "report": False, "timeseries": False}
    spec = spec_from_dict(data, source=CONFIGS_DIR / "tracking_sine.yaml")
    exp = build(spec)
    problem = make_problem(spec, exp, label, TuneSpec(controller=label))
    scores = problem.evaluate(problem.x_start()[None], problem.engine(1))
    metrics = run(exp, write=False).metrics.set_index("controller")
    assert scores.l2_deg[0] == pytest.approx(metrics.loc[label, "l2_deg"], rel=1e-12)
    assert scores.l2_deg[0] == pytest.approx(metrics.loc[label, "rms_tracking_error_deg"], rel=1e-12)


CARTESIAN = {
    "name": "osc_line",
    "robot": {"model": str(MJCF_DIR / "servo_arm_6dof" / "scene.xml"), "actuators": "torque"},
    "task": {
        "kind": "cartesian",
        "path": {"line": {"start": [0.45, -0.03, 0.28], "end": [0.45, 0.03, 0.3]}},
        "timing": {"profile": "quintic", "duration": 0.25},
    },
    "controllers": [{"kind": "osc", "gains": {"kp": 400, "ko": 400, "zeta": 1.0, "kn": 10}}],
}


def test_a_gain_that_is_one_number_is_one_search_dimension_and_stays_one_number():
    spec = spec_from_dict({**CARTESIAN, "tune": {"bounds": {"kp": [[100], [4000]], "kn": [[1], [20]]}}})
    exp = build(spec)
    problem = make_problem(spec, exp, "osc", spec.tune)
    assert problem.free == [("kp", None)] + [("kn", j) for j in range(6)]
    X = np.array([[1000.0, 1, 2, 3, 4, 5, 6], [2000.0, 6, 5, 4, 3, 2, 1]])
    gains = problem.gains(X)
    np.testing.assert_array_equal(gains["kp"], [[1000.0] * 6, [2000.0] * 6])
    np.testing.assert_array_equal(gains["zeta"], np.ones((2, 6)))  # not in bounds: its start
    problem.controller(X)  # a valid osc: one kp per rollout
    uneven = spec_from_dict({**CARTESIAN, "tune": {"bounds": {"kp": [[100, 100, 100, 100, 100, 200], [4000]]}}})
    with pytest.raises(SpecError, match="tune.bounds.kp: kp is one number for the whole law"):
        make_problem(uneven, build(uneven), "osc", uneven.tune)


def test_the_position_objective_is_the_end_effectors_rms_error_squared_in_mm():
    spec = spec_from_dict({**CARTESIAN, "tune": {"objective": "position", "bounds": {"kp": [[100], [4000]]}}})
    result = tune(spec, write=False, population=3, iterations=1, seed=0)
    ran = robotctl_run(spec, result.tuned_gains)
    rms_mm = 1e3 * float(ran.metrics["rms_position_error_m"].iloc[0])
    assert result.best["objective"] == pytest.approx(rms_mm**2, rel=1e-10)
    assert result.summary["search_space"] == [{"gain": "kp", "joint": "all", "lower": 100.0, "upper": 4000.0}]
    joint_task = short_spec(objective="position", bounds={"kp": [[1, 1, 1], [100, 100, 100]]})
    with pytest.raises(SpecError, match="tune.objective: position needs a cartesian task"):
        make_problem(joint_task, build(joint_task), "asinh", joint_task.tune)


def robotctl_run(spec, gains):
    import robotctl

    data = spec.model_dump(mode="json")
    data["controllers"][0]["gains"] = gains
    return robotctl.run(spec_from_dict(data), write=False)


def test_tuned_gains_that_still_saturate_say_so_in_the_table_and_in_tuned_yaml(tmp_path):
    """The 5-DOF PID tuned by GSO (a short version of `robotctl tune configs/pid_arm5.yaml --method gso --seed 3`):
    no candidate stays inside the torque limits, and the best one is the least-penalised, not feasible."""
    from .conftest import short_spec_file

    spec = short_spec_file(tmp_path, "pid_arm5.yaml", duration=0.5)
    out = tmp_path / "t"
    args = ["tune", str(spec), "--method", "gso", "--seed", "3", "--population", "6", "--iterations", "2"]
    res = runner.invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    said = " ".join(res.output.split())
    assert "warning: the tuned gains still saturate 59.4 % of joint-ticks" in said
    header = [line for line in (out / "tuned.yaml").read_text().splitlines() if line.startswith("#")]
    assert any(line.startswith("# warning: the tuned gains still saturate 59.4 %") for line in header)
    assert json.loads((out / "summary.json").read_text())["warnings"]
    quiet = runner.invoke(app, [*args, "--out", str(tmp_path / "q"), "-q"])
    assert "warning: the tuned gains still saturate" in quiet.output  # on stderr, beside the paths


def test_tuned_gains_that_do_not_saturate_carry_no_warning(tmp_path):
    result = tune(short_spec_file_path(tmp_path), method="pso", population=4, iterations=2, write=False)
    assert result.best["saturated_fraction"] == 0 and result.best["status"] == "ok"
    assert result.warnings == []


def short_spec_file_path(tmp_path):
    path = tmp_path / "asinh.yaml"
    path.write_text(yaml.safe_dump(short_spec_data(duration=0.25)))
    return path
