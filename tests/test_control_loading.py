"""Controllers named by file, module or entry point (robotctl.control.loading), through specs and the CLI."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from robotctl.build import build
from robotctl.cli import app
from robotctl.control.loading import absolute_kind, controller_class
from robotctl.errors import SpecError, UnknownNameError
from robotctl.spec import load_spec

from .conftest import CONFIGS

LAW = '''
import numpy as np
from robotctl.control import Controller

class Spring(Controller):
    """tau = k q~ - c qdot (no gravity)."""

    gain_names = ("k", "c")
    gravity_compensation_default = False
    description = "tau = k q~ - c qdot"

    def torque(self, ctx):
        return self.gains["k"] * ctx.error - self.gains["c"] * ctx.qdot_est

class NotALaw:
    pass
'''


def _spec(folder: Path, kind: str, gains: dict | None = None) -> Path:
    data = yaml.safe_load((CONFIGS / "pd.yaml").read_text())
    data["task"]["duration"] = 0.1
    data["controllers"] = [{"kind": kind, "label": "mine", "gains": gains or {"k": [30, 40, 4], "c": 2}}]
    data["outputs"] = {"rerun": False, "figures": False, "report": False, "timeseries": False}
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _law_file(folder: Path, text: str = LAW, name: str = "laws.py") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def test_a_file_beside_the_spec_is_found_from_any_folder(tmp_path: Path, monkeypatch) -> None:
    _law_file(tmp_path / "study")
    spec = _spec(tmp_path / "study", "laws.py:Spring")
    monkeypatch.chdir(tmp_path)  # not the spec's folder
    exp = build(load_spec(spec))
    controller = exp.controllers["mine"]
    assert type(controller).__name__ == "Spring" and controller.gains["k"].tolist() == [30, 40, 4]
    traj = exp.engine().run(controller, exp.schedule).trajectory(0)
    np.testing.assert_allclose(traj.tau_cmd, controller.gains["k"] * traj.error_meas - 2 * traj.qdot_est, rtol=1e-12)
    assert pickle.loads(pickle.dumps(controller)).gains["c"].tolist() == [2, 2, 2]  # tuning's workers can take it
    # the resolved spec names the file absolutely: it runs from anywhere (spec.yaml, tuned.yaml)
    assert exp.resolved_spec().controllers[0].kind == f"{(tmp_path / 'study' / 'laws.py').resolve()}:Spring"


def test_a_module_path_names_a_class_of_an_importable_module(tmp_path: Path, monkeypatch) -> None:
    _law_file(tmp_path / "mylaws", name="__init__.py", text="")
    _law_file(tmp_path / "mylaws", name="springs.py")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert controller_class("mylaws.springs:Spring").gain_names == ("k", "c")
    assert absolute_kind("mylaws.springs:Spring", tmp_path) == "mylaws.springs:Spring"


def test_an_installed_package_offers_controllers_by_entry_point(tmp_path: Path, monkeypatch) -> None:
    _law_file(tmp_path, name="ep_springs.py")
    info = tmp_path / "ep_springs-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ep-springs\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[robotctl.controllers]\nspring = ep_springs:Spring\nbroken = ep_nope:X\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert controller_class("spring").description == "tau = k q~ - c qdot"
    with pytest.raises(SpecError, match=r"entry point 'broken' \(ep_nope:X\): cannot import it: ModuleNotFoundError"):
        controller_class("broken")
    with pytest.raises(
        UnknownNameError, match="known: asinh, atanh, broken, computed_torque, osc, pd, pd_plus, pid, spring"
    ):
        controller_class("nope")
    listed = CliRunner().invoke(app, ["list", "-q"]).output
    assert "controller\tspring" in listed and "controller\tbroken" in listed
    details = CliRunner().invoke(app, ["list", "--json"]).output
    assert "entry point ep_springs:Spring: gains k, c: tau = k q~ - c qdot" in details
    assert "entry point ep_nope:X: unusable" in details


BAD = {
    "missing file": ("nope.py:Spring", None, "controllers[0].kind: nope.py: no such file"),
    "import fails": (
        "boom.py:Spring",
        "x = 1 / 0\n",
        "controllers[0].kind: boom.py: cannot import it: ZeroDivisionError",
    ),
    "no such class": ("laws.py:Sprung", LAW, "controllers[0].kind: laws.py has no 'Sprung'; its controller classes: "),
    "not a controller": ("laws.py:NotALaw", LAW, "expected a subclass of robotctl.control.Controller"),
    "no module": ("nomodule.laws:Spring", None, "controllers[0].kind: nomodule.laws: cannot import it: ModuleNotFound"),
    "no class part": ("laws.py:", LAW, "expected <file.py or module>:<class>"),
}


@pytest.mark.parametrize("case", BAD)
def test_a_controller_that_cannot_be_had_is_one_line_naming_the_file_and_why(tmp_path: Path, case: str) -> None:
    kind, text, expected = BAD[case]
    if text is not None:
        _law_file(tmp_path, text, name=kind.split(":")[0])
    spec = _spec(tmp_path, kind)
    result = CliRunner().invoke(app, ["run", str(spec), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    message = result.output.replace("\n", "")
    assert expected in message and "Traceback" not in result.output
    assert str(spec) in message


def test_a_user_laws_gains_are_checked_like_a_built_ins(tmp_path: Path) -> None:
    _law_file(tmp_path)
    missing = _spec(tmp_path / "a", "../laws.py:Spring", gains={"k": [1, 2, 3]})
    with pytest.raises(SpecError, match=r"controllers\[0\].gains: Spring needs gains k, c; missing c"):
        build(load_spec(missing))
    none = _spec(tmp_path / "c", "../laws.py:Spring", gains={"x": 1})
    with pytest.raises(SpecError, match=r"controllers\[0\].gains: Spring needs gains k, c; missing k, c"):
        build(load_spec(none))
    short = _spec(tmp_path / "b", "../laws.py:Spring", gains={"k": [1, 2], "c": 1})
    with pytest.raises(SpecError, match=r"controllers\[0\].gains.k: expected 3 values"):
        build(load_spec(short))


def test_a_law_asking_for_an_unknown_context_field_is_refused(tmp_path: Path) -> None:
    _law_file(
        tmp_path, LAW.replace('description = "', 'needs = frozenset({"jacobian", "coriolis"})\n    description = "')
    )
    with pytest.raises(SpecError, match="needs coriolis, jacobian: unknown; a controller may need mass_matrix, bias"):
        build(load_spec(_spec(tmp_path, "laws.py:Spring")))


def test_check_linearises_a_user_law_through_its_own_code(tmp_path: Path) -> None:
    """The law declares nothing about its gains: check differences its torque (stiffness k, damping c)."""
    from robotctl.analysis.check import check

    _law_file(tmp_path)
    report = check(_spec(tmp_path, "laws.py:Spring"))
    assert report.predictions["mine"].outcome in ("can_settle", "will_not_settle", "unstable")
    goal = next(p for p in report.predictions["mine"].poses if p.pose.goal)
    np.testing.assert_allclose(np.diag(goal.law.stiffness), [30, 40, 4], rtol=1e-7)
    np.testing.assert_allclose(np.diag(goal.law.damping), [2, 2, 2], rtol=1e-7)
    names = {c.name for c in report.conditions}
    assert {"loop_radius", "positive_gains", "derivative_sampling", "proportional_sampling"} <= names


def test_a_law_without_a_torque_is_refused_in_one_line(tmp_path: Path) -> None:
    _law_file(tmp_path, LAW.replace("    def torque(self, ctx):", "    def force(self, ctx):"))
    with pytest.raises(SpecError, match=r"controllers\[0\].kind: laws.py:Spring: Spring does not implement torque"):
        build(load_spec(_spec(tmp_path, "laws.py:Spring")))


def test_an_experiment_with_a_file_law_travels_by_the_files_path(tmp_path: Path) -> None:
    _law_file(tmp_path)
    exp = build(load_spec(_spec(tmp_path, "laws.py:Spring")))
    copy = pickle.loads(pickle.dumps(exp))
    mine, theirs = exp.controllers["mine"], copy.controllers["mine"]
    assert type(theirs) is type(mine) and theirs.gravity_option is False
    np.testing.assert_array_equal(theirs.gains["k"], mine.gains["k"])
    a = exp.engine().run(mine, exp.schedule).trajectory(0)
    b = copy.engine().run(theirs, copy.schedule).trajectory(0)
    np.testing.assert_array_equal(a.tau_cmd, b.tau_cmd)


GRAVITY_AT_THE_GOAL = """
from robotctl.control import Controller


class GoalGravityPD(Controller):
    gain_names = ("k", "c")
    gravity_compensation_default = None
    needs = frozenset({"gravity_ref"})

    def torque(self, ctx):
        return self.gains["k"] * ctx.error - self.gains["c"] * ctx.qdot_est + ctx.gravity_ref
"""


def test_check_linearises_a_law_that_reads_the_reference_on_the_fields_it_runs_on(tmp_path: Path) -> None:
    _law_file(tmp_path, GRAVITY_AT_THE_GOAL)
    spec = _spec(tmp_path, "laws.py:GoalGravityPD")
    from robotctl.analysis.check import check

    report = check(spec)  # the probe fills ctx.gravity_ref as the engine does (it was None there before)
    goal = next(p for p in report.predictions["mine"].poses if p.pose.goal)
    np.testing.assert_allclose(np.diag(goal.law.stiffness), [30, 40, 4], rtol=1e-7)  # g(q_d) does not move with q
    np.testing.assert_allclose(np.diag(goal.law.damping), [2, 2, 2], rtol=1e-7)
    assert report.predictions["mine"].outcome in ("can_settle", "will_not_settle", "unstable")


def test_two_files_of_the_same_name_in_two_folders_are_two_modules(tmp_path: Path) -> None:
    """laws.py beside one spec and laws.py beside another: each spec gets its own file's law, also when pickled."""
    _law_file(tmp_path / "a")
    _law_file(tmp_path / "b", LAW.replace('"""tau = k q~ - c qdot (no gravity)."""', 'scale = 2.0').replace(
        'return self.gains["k"] * ctx.error', 'return self.scale * self.gains["k"] * ctx.error'))  # fmt: skip
    first = controller_class(absolute_kind("laws.py:Spring", tmp_path / "a"))
    second = controller_class(absolute_kind("laws.py:Spring", tmp_path / "b"))
    assert first is not second and first.__module__ != second.__module__
    assert not hasattr(first, "scale") and second.scale == 2.0
    assert pickle.loads(pickle.dumps(first)) is first and pickle.loads(pickle.dumps(second)) is second
