"""IK as minimisation (second paper, eq. 17) on the 5-DOF arm: the nine Table 5 targets, the
reachability verdict, determinism, and the `robotctl ik` command (single solve and statistics).

Budgets: gso and pso use the paper's set 3 in full (population 40; GSO GA 300 + PSO 300; PSO 400
iterations); ga is cut to 150 generations to keep the suite fast, with its stated tolerance 1e-3 m
(set-3 GA reaches ~1e-6 m, the paper reports a mean of 2.8e-5 m) or --refine. Stated tolerances:
gso 1e-12 m, pso and dls 1e-9 m, every refined method 1e-12 m.
"""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.cli.ik_options import parse_methods
from robotctl.errors import SpecError, UnknownNameError
from robotctl.ik import STAT_COLUMNS, TABLE5_TARGETS, IkSolver, load_targets
from robotctl.robot import Robot

from .conftest import TABLE5

runner = CliRunner()

SEEDS = (0, 1, 2)
CASES = {  # label: (method, solve keywords, stated tolerance in m)
    "gso": ("gso", {"tol": 1e-12}, 1e-12),
    "gso+refine": ("gso", {"refine": True}, 1e-12),
    "pso": ("pso", {}, 1e-9),
    "ga (150 generations)": ("ga", {"tol": 1e-3, "options": {"iterations": 150}}, 1e-3),
    "ga (150 generations)+refine": ("ga", {"refine": True, "options": {"iterations": 150}}, 1e-12),
    "dls": ("dls", {}, 1e-9),
    "dls+refine": ("dls", {"refine": True}, 1e-12),
}


@pytest.fixture(scope="module")
def solver() -> IkSolver:
    return IkSolver(Robot.load("amiri_5dof"))


def test_table5_file_holds_the_papers_coordinates() -> None:
    targets = load_targets(TABLE5_TARGETS)
    assert list(targets) == list(TABLE5)
    for name, xyz in TABLE5.items():
        np.testing.assert_array_equal(targets[name], xyz)


def test_default_fixes_the_wrist_and_searches_the_first_four_joints(solver: IkSolver) -> None:
    assert solver.fixed == {"joint5": 1.57}  # eq. 25
    np.testing.assert_array_equal(solver.free, [0, 1, 2, 3])
    np.testing.assert_array_equal(solver.lower, [-3.02, -0.13, -2.22, -2.03])  # eq. 21-24
    np.testing.assert_array_equal(solver.upper, [2.89, 2.16, 2.05, 1.87])


@pytest.mark.parametrize("case", list(CASES))
def test_every_method_reaches_the_nine_table5_targets(solver: IkSolver, case: str) -> None:
    method, kwargs, stated = CASES[case]
    lim = solver.robot.joint_limits
    for seed in SEEDS:
        for name, target in TABLE5.items():
            r = solver.solve(target, method=method, seed=seed, **kwargs)
            assert r.reached and r.residual < stated, f"{case} seed {seed} target {name}: {r.message}"
            assert ((r.q >= lim[:, 0]) & (r.q <= lim[:, 1])).all(), f"{case} {name}: {r.q} outside the limits"
            assert r.q[4] == 1.57
            np.testing.assert_allclose(np.linalg.norm(solver.position(r.q[:4]) - target), r.residual, atol=1e-15)


@pytest.mark.parametrize(
    "names", [("A", "E", "I"), pytest.param(tuple(TABLE5), marks=pytest.mark.slow)], ids=["three", "nine"]
)
def test_cmaes_reaches_table5s_targets(solver: IkSolver, names: tuple[str, ...]) -> None:
    """CMA-ES (not in the paper) through the same registry, pso's 40 x 400 budget; one seed (cma costs ~1.4 ms a
    generation in Python; seeds 0-2 all reach the nine, 6 s: three in the suite, the nine in CI, step 3)."""
    for name in names:
        target = TABLE5[name]
        r = solver.solve(target, method="cmaes", seed=0)
        assert r.reached and r.residual < 1e-9, f"cmaes target {name}: {r.message}"
        assert r.method == "cmaes" and r.nfev <= 3 * 40 * 401


@pytest.mark.parametrize("method", ["gso", "ga", "pso", "cmaes", "dls"])
def test_same_seed_gives_identical_angles(solver: IkSolver, method: str) -> None:
    options = {"iterations": 60} if method in ("ga", "pso", "cmaes") else None
    if method == "gso":
        options = {"ga_iterations": 60, "pso_iterations": 60}
    a = solver.solve(TABLE5["G"], method=method, seed=11, options=options)
    b = solver.solve(TABLE5["G"], method=method, seed=11, options=options)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.residual == b.residual
    if method != "dls":  # a different seed explores differently
        c = solver.solve(TABLE5["G"], method=method, seed=12, options=options)
        assert not np.array_equal(a.q, c.q)


@pytest.mark.parametrize(("target", "unreachable"), [((0.6, 0.0, 0.3), True), ((0.5, 0.0, 0.3), False)])
def test_the_reach_bound_is_the_arms_own(solver: IkSolver, target: tuple, unreachable: bool) -> None:
    """Just beyond the 0.52 m reach: unreachable with no evaluation; just inside: the optimiser runs."""
    r = solver.solve(target, method="gso", seed=0, options={"iterations": 4, "population": 6})
    assert (r.verdict == "unreachable") == unreachable
    assert (r.nfev == 0) == unreachable


def test_a_target_beyond_reach_is_reported_at_once(solver: IkSolver) -> None:
    r = solver.solve((2.0, 0.0, 0.3), method="gso")
    assert r.verdict == "unreachable" and not r.reached
    assert r.distance == pytest.approx(2.0) and r.reach == pytest.approx(0.52)
    assert r.nfev == 0 and r.attempts == 0  # the optimiser never ran
    np.testing.assert_allclose(r.closest, [0.52, 0.0, 0.3], atol=1e-6)  # the arm stretched towards it
    assert r.residual == pytest.approx(1.48, abs=1e-6)


def test_a_target_the_limits_forbid_is_reported_with_the_closest_point(solver: IkSolver) -> None:
    # Straight behind the yaw axis, below the shoulder: turning round needs theta_1 = pi, outside
    # [-3.02, 2.89] (eq. 21), and leaning back over the top cannot get that low. The closest reachable
    # point is the target's projection on the arm's vertical plane at the nearer yaw limit, -3.02 rad:
    # r sin(pi - 3.02) away, r = 0.2 m its distance from the yaw axis.
    target = np.array([-0.2, 0.0, 0.1])
    r = solver.solve(target, method="dls")
    assert r.verdict == "limits" and not r.reached
    assert r.distance < r.reach
    expected = 0.2 * math.sin(math.pi - 3.02)
    assert r.closest_distance == pytest.approx(expected, abs=1e-6)
    assert r.q[0] == pytest.approx(-3.02)
    assert "not reachable within the joint limits" in r.message and "closest reachable point" in r.message


def test_fixed_joints_are_checked(solver: IkSolver) -> None:
    robot = solver.robot
    with pytest.raises(UnknownNameError, match="joint1, joint2"):
        IkSolver(robot, fixed={"elbow": 0.0})
    with pytest.raises(SpecError, match="outside its limits"):
        IkSolver(robot, fixed={"joint2": 3.0})
    free = IkSolver(robot, fixed={})
    assert free.n_free == 5
    held = IkSolver(robot, fixed={"joint5": 1.57, "joint3": -1.0})
    r = held.solve(TABLE5["A"], method="dls")
    assert r.q[2] == -1.0 and r.q[4] == 1.57 and r.reached


def test_method_names_and_options_are_checked(solver: IkSolver) -> None:
    assert parse_methods("ga,pso, gso") == ["ga", "pso", "gso"]
    assert parse_methods("cmaes,gso") == ["cmaes", "gso"]
    with pytest.raises(UnknownNameError, match="known: auto, cmaes, dls, ga, gso, pso"):
        parse_methods("gso,bfgs")
    with pytest.raises(SpecError, match="not an option of gso"):
        solver.solve(TABLE5["A"], options={"restarts": 5})


def test_iterations_is_the_budget_of_every_method(solver: IkSolver) -> None:
    # gso: half GA, half PSO; the same run as giving the halves
    split = solver.solve(TABLE5["G"], seed=3, attempts=1, options={"iterations": 21})
    halves = solver.solve(TABLE5["G"], seed=3, attempts=1, options={"ga_iterations": 10, "pso_iterations": 11})
    np.testing.assert_array_equal(split.q, halves.q)
    assert split.nfev == halves.nfev
    # an explicit half wins over the split
    ga_only = solver.solve(TABLE5["G"], seed=3, attempts=1, options={"iterations": 21, "pso_iterations": 0})
    assert ga_only.iterations == 10
    # dls: damped least-squares steps over all restarts together
    for budget in (0, 5, 70):
        r = solver.solve(TABLE5["A"], method="dls", attempts=1, tol=0.0, options={"iterations": budget})
        assert r.iterations <= budget
    assert solver.solve(TABLE5["A"], method="dls", attempts=1, tol=0.0, options={"iterations": 70}).iterations > 60
    for method in ("ga", "pso"):
        assert solver.solve(TABLE5["A"], method=method, attempts=1, tol=0.0, options={"iterations": 7}).iterations == 7


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"restarts": -1}, "IK option restarts of dls: expected an integer >= 0, got -1"),
        ({"restarts": 1.5}, "IK option restarts of dls: expected an integer >= 0"),
        ({"steps": 0}, "IK option steps of dls: expected an integer >= 1"),
        ({"damping": 0.0}, "IK option damping of dls: expected a finite number > 0"),
        ({"damping": math.nan}, "IK option damping of dls: expected a finite number > 0"),
        ({"iterations": -3}, "IK option iterations of dls: expected an integer >= 0"),
    ],
)
def test_dls_options_are_checked(solver: IkSolver, options: dict, message: str) -> None:
    with pytest.raises(SpecError, match=re.escape(message)):
        solver.solve(TABLE5["A"], method="dls", options=options)


# ---- the command line ---------------------------------------------------------------------------


def test_cli_solves_a_target_and_exits_0() -> None:
    result = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "--method", "dls", "--refine"])
    assert result.exit_code == 0, result.output
    out = result.output
    assert "joint1" in out and "joint5" in out and "fixed" in out and "residual" in out and "reached" in out


def test_cli_json_is_machine_readable() -> None:
    result = runner.invoke(app, ["ik", "--target", "0.19", "-0.1", "0.5", "--seed", "3", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["reached"] and data["method"] == "gso" and data["residual_m"] < 1e-9
    assert set(data["q"]) == {"joint1", "joint2", "joint3", "joint4", "joint5"} and data["q"]["joint5"] == 1.57
    assert data["time_s"] > 0


def test_cli_unreachable_target_exits_1_with_distance_and_reach() -> None:
    result = runner.invoke(app, ["ik", "--target", "2", "0", "0.3"])
    assert result.exit_code == 1, result.output
    out = " ".join(result.output.split())
    assert "unreachable" in out and "is 2 m from the reach centre (0, 0, 0.3)" in out
    assert "reach of 0.52 m" in out
    assert "joint1" in out  # the best attempt is printed anyway


def test_cli_limits_forbidden_target_exits_1() -> None:
    result = runner.invoke(app, ["ik", "--target", "-0.2", "0", "0.1", "--method", "dls", "--json"])
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert data["verdict"] == "limits" and data["closest_point"] is not None
    assert data["closest_distance_m"] == pytest.approx(0.2 * math.sin(math.pi - 3.02), abs=1e-6)


def test_cli_fix_option() -> None:
    result = runner.invoke(app, ["ik", "--target", "0.11", "0.25", "0.14", "-m", "dls", "--fix", "joint3=-1", "--json"])
    assert result.exit_code == 0, result.output
    q = json.loads(result.output)["q"]
    assert q["joint3"] == -1.0 and q["joint5"] == 1.57  # merged onto the default
    result = runner.invoke(app, ["ik", "--target", "0.11", "0.25", "0.14", "-m", "dls", "--fix", "none", "--json"])
    assert json.loads(result.output)["fixed"] == {}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--target", "0.1", "0.1", "0.1", "--method", "nope"],
            "unknown IK method 'nope'; known: auto, cmaes, dls, ga, gso, pso",
        ),
        (["--target", "0.1", "0.1", "0.1", "--fix", "joint9=1"], "unknown joint 'joint9'"),
        (["--target", "0.1", "0.1", "0.1", "--fix", "joint5"], "expected joint=value"),
        (["--target", "0.1", "0.1", "0.1", "-O", "bogus=1"], "not an option of gso"),
        (["--target", "0.1", "0.1", "0.1", "-m", "dls", "-O", "restarts=-1"], "option restarts of dls"),
        (["--target", "0.1", "0.1", "0.1", "-m", "dls", "-O", "damping=-1"], "option damping of dls"),
        (["--targets", str(TABLE5_TARGETS), "-m", "ga,dls", "-O", "restarts=-1"], "option restarts of dls"),
        ([], "exactly one of --target"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(args: list[str], message: str) -> None:
    result = runner.invoke(app, ["ik", *args])
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split())
    assert len(result.output.strip().splitlines()) == 1, result.output
    assert "Traceback" not in result.output


def test_cli_iterations_option_works_for_the_default_method() -> None:
    # the example of the -O help text, with the default method (gso)
    result = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "-O", "iterations=100"])
    assert result.exit_code in (0, 1), result.output
    assert "residual" in result.output
    # and with every method at once (statistics)
    args = ["ik", "--target", "0.15", "0.10", "0.30", "--runs", "1", "-m", "ga,pso,gso,dls", "-O", "iterations=20"]
    result = runner.invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    assert [row["method"] for row in json.loads(result.output)] == ["ga", "pso", "gso", "dls"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("targets: {A: [0.1, 0.2]}\n", "targets.A: expected [x, y, z]"),
        ("targets: {A: [0.1, x, 0.2]}\n", "targets.A"),
        ("points: {A: [0.1, 0.2, 0.3]}\n", "`targets:` key"),
        ("targets: {A: [0.1, 0.2, 0.3]\n", "not valid YAML"),
        ("targets: {A: [0.1, 0.2, 0.3]}\nframe: base\n", "world frame"),
    ],
)
def test_cli_malformed_targets_file_exits_2(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "targets.yaml"
    path.write_text(text)
    result = runner.invoke(app, ["ik", "--targets", str(path), "--runs", "1"])
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split())
    assert len(result.output.strip().splitlines()) == 1


def test_cli_statistics_over_runs(tmp_path: Path) -> None:
    targets = tmp_path / "two.yaml"
    targets.write_text("targets:\n  A: [0.11, 0.25, 0.14]\n  G: [0.15, 0.10, 0.30]\n")
    out = tmp_path / "stats.csv"
    # reduced budgets (the statistics, not the accuracy, are under test here)
    args = ["ik", "--targets", str(targets), "--runs", "4", "--method", "ga,pso,gso", "--seed", "5"]
    args += ["-O", "iterations=40", "-O", "ga_iterations=30", "-O", "pso_iterations=30", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    said = " ".join(result.output.split())
    for header in ("mean res", "max res", "time", "reached", "p", "mean res: mean residual, m"):
        assert header in said
    wide = runner.invoke(app, [*args[:-2], "--wide"])
    for header in ("variance (m²)", "H"):
        assert header in wide.output
    stats = pd.read_csv(out)
    assert tuple(stats.columns) == STAT_COLUMNS
    assert len(stats) == 3 * 3  # (A, G, all) x (ga, pso, gso)
    assert (stats.loc[stats["target"] != "all", "runs"] == 4).all()
    assert (stats.loc[stats["target"] == "all", "runs"] == 8).all()
    assert stats["kruskal_h"].notna().all() and stats["kruskal_p"].between(0, 1).all()
    raw = pd.read_csv(out.with_name("stats.runs.csv"))
    assert len(raw) == 2 * 4 * 3
    # the statistics are those of the raw runs; every method ran with the same seeds
    a_ga = raw[(raw["target"] == "A") & (raw["method"] == "ga")]["residual_m"]
    row = stats[(stats["target"] == "A") & (stats["method"] == "ga")].iloc[0]
    assert row["mean_residual_m"] == pytest.approx(a_ga.mean())
    assert row["max_residual_m"] == pytest.approx(a_ga.max())
    assert row["var_residual_m2"] == pytest.approx(a_ga.var(ddof=1))
    seeds = raw.groupby("method")["seed"].apply(list)
    assert seeds["ga"] == seeds["pso"] == seeds["gso"]
    assert len(set(seeds["ga"])) == 8
    # the same command again gives the same residuals
    again = runner.invoke(app, args[:-2] + ["--out", str(tmp_path / "again.csv")])
    assert again.exit_code == 0
    pd.testing.assert_series_equal(
        pd.read_csv(tmp_path / "again.csv")["mean_residual_m"], stats["mean_residual_m"], check_exact=True
    )


def test_cli_statistics_as_json_keep_full_precision() -> None:
    result = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "--runs", "2", "--method", "dls", "--json"])
    assert result.exit_code == 0, result.output
    (row,) = json.loads(result.output)
    assert tuple(row) == STAT_COLUMNS
    assert 0 < row["mean_residual_m"] < 1e-9 and row["runs"] == 2 and row["kruskal_h"] is None


@pytest.mark.processes
def test_cli_ctrl_c_in_statistics_keeps_the_finished_solves(tmp_path: Path) -> None:
    out = tmp_path / "stats.csv"
    # many more solves (~15 ms each) than finish before the Ctrl-C
    cmd = [sys.executable, "-m", "robotctl", "ik", "--targets", str(TABLE5_TARGETS), "--runs", "200"]
    cmd += ["--method", "ga,pso,gso", "--out", str(out)]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a shell's background job inherits SIGINT ignored; Python then never raises KeyboardInterrupt
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        # stderr is a pipe: plain progress lines, the first once a solve has finished
        assert proc.stderr.readline().startswith("A run 1/200 ga: 1/5400"), proc.communicate()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=300)  # a bound on a hang: the event is its exit
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    match = re.search(r"interrupted after (\d+) of 5400 solves", stderr)
    assert match, stderr
    done = int(match.group(1))
    raw = pd.read_csv(out.with_name("stats.runs.csv"))
    assert 0 < len(raw) == done < 5400
    stats = pd.read_csv(out)
    assert tuple(stats.columns) == STAT_COLUMNS
    per_target = stats[stats["target"] != "all"]
    assert per_target["runs"].sum() == done
    assert "mean res" in stdout and "interrupted after" in stdout  # the table of what finished


def test_cli_ctrl_c_mid_target_gives_partial_statistics(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = IkSolver.solve
    calls = []

    def solve(self, *args, **kwargs):  # Ctrl-C during the 8th solve: A's 2 runs x 3 methods, then B ga
        calls.append(kwargs["method"])
        if len(calls) == 8:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(IkSolver, "solve", solve)
    targets = tmp_path / "two.yaml"
    targets.write_text("targets:\n  A: [0.11, 0.25, 0.14]\n  B: [0.15, 0.10, 0.30]\n")
    out = tmp_path / "stats.csv"
    args = ["ik", "--targets", str(targets), "--runs", "2", "-m", "ga,pso,gso", "-O", "iterations=10"]
    result = runner.invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 130, result.output
    assert "interrupted after 7 of 12 solves" in result.output
    assert len(pd.read_csv(out.with_name("stats.runs.csv"))) == 7
    stats = pd.read_csv(out).set_index(["target", "method"])
    assert stats.loc[("A", "gso"), "runs"] == 2 and stats.loc[("B", "ga"), "runs"] == 1
    assert stats.loc[("B", "pso"), "runs"] == 0 and math.isnan(stats.loc[("B", "pso"), "mean_residual_m"])
    assert math.isnan(stats.loc[("B", "ga"), "kruskal_h"])  # no test with a method without runs
    assert not math.isnan(stats.loc[("A", "ga"), "kruskal_h"]) and stats.loc[("all", "ga"), "runs"] == 3


def test_cli_ctrl_c_before_any_solve_exits_130(monkeypatch: pytest.MonkeyPatch) -> None:
    def solve(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(IkSolver, "solve", solve)
    result = runner.invoke(app, ["ik", "--target", "0.15", "0.10", "0.30", "--runs", "3"])
    assert result.exit_code == 130, result.output
    assert "interrupted after 0 of 3 solves" in result.output
