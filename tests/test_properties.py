"""Properties over generated input (hypothesis): whatever a spec holds, `robotctl run` runs it or refuses it in the
documented way; whatever a sweep plans, cutting it short and resuming gives the same rows.

The examples are few (``max_examples``) and short (4 control ticks), so that the suite stays fast; run with
``--hypothesis-seed`` or more examples (``HYPOTHESIS_PROFILE=deep``) to search further.
"""

from __future__ import annotations

import copy
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.errors import MAX_LISTED_PROBLEMS
from robotctl.spec import spec_from_dict
from robotctl.sweep import plan_sweep, store, sweep

settings.register_profile("suite", max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("deep", max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "suite"))

runner = CliRunner()

BASE: dict[str, Any] = {
    "name": "generated",
    "robot": {"model": "reyes_3dof"},
    "sim": {"physics_dt": 0.0005, "control_dt": 0.0025},
    "task": {"kind": "setpoint", "q0": 0.0, "q_d": 0.2, "duration": 0.01},
    "controllers": [{"kind": "pd", "gains": {"kp": [40.0, 50.0, 5.0], "kv": [20.0, 30.0, 3.0]}}],
    "outputs": {"timeseries": False, "rerun": False, "figures": False, "report": False},
}
"""A spec that runs in 4 ticks; the generated ones edit it."""

PATHS = [
    ("name",), ("seed",), ("description",), ("robot",), ("robot", "model"), ("robot", "damping"),
    ("robot", "payload"), ("robot", "payload", "mass"), ("robot", "scale", "mass"), ("robot", "torque_limits"),
    ("robot", "end_effector"), ("robot", "actuators"), ("robot", "gravity_model"), ("sim",), ("sim", "physics_dt"),
    ("sim", "control_dt"), ("sim", "delay_ticks"), ("sensors", "encoder_counts"), ("sensors", "noise_std"),
    ("sensors", "noise_seed"), ("task",), ("task", "kind"), ("task", "q0"), ("task", "q_d"), ("task", "q_d_offset"),
    ("task", "duration"), ("task", "count"), ("task", "hold"), ("controllers",), ("controllers", 0),
    ("controllers", 0, "kind"), ("controllers", 0, "gains"), ("controllers", 0, "gains", "kp"),
    ("controllers", 0, "label"), ("controllers", 0, "gravity_compensation"), ("metrics", "error_times"),
    ("metrics", "settling_band_deg"), ("outputs",), ("unknown",), ("robot", "unknown"),
]  # fmt: skip
"""Where an edit lands: every section and a field or two of each, and keys no spec has."""

SCALARS = st.one_of(
    st.none(), st.booleans(), st.sampled_from([0, 1, -1, 3, 10**30, 0.0, 0.0025, 2.5, -1e-300, 1e308, 1e-9]),
    st.sampled_from(["", "pi/4", "1e309", "pi/0", "2*1e308", "abc", "reyes_3dof", "amiri_5dof", "home", "../x",
                     "setpoint", "random_setpoints", "ik_waypoints", "trajectory", "pd", "asinh", "nosuch.py:X"]),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(),
)  # fmt: skip
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=6),
                                                        st.dictionaries(st.sampled_from(["a", "kp", "kv", "mass",
                                                                                         "model", "kind"]), inner,
                                                                        max_size=3)), max_leaves=8)  # fmt: skip
EDITS = st.lists(st.tuples(st.sampled_from(PATHS), st.one_of(st.just("<delete>"), VALUES)), min_size=1, max_size=3)


def edited(edits: list[tuple[tuple, Any]]) -> dict[str, Any]:
    data = copy.deepcopy(BASE)
    for path, value in edits:
        node: Any = data
        for key in path[:-1]:
            if isinstance(node, dict):
                node = node.setdefault(key, {}) if not isinstance(node.get(key), dict | list) else node[key]
            elif isinstance(node, list) and isinstance(key, int) and key < len(node):
                node = node[key]
            else:
                break
        else:
            last = path[-1]
            if isinstance(node, dict):
                if value == "<delete>":
                    node.pop(last, None)
                else:
                    node[last] = value
            elif isinstance(node, list) and isinstance(last, int) and last < len(node) and value != "<delete>":
                node[last] = value
    return data


PROBLEMS = re.compile(r"^error: \S+: (\d+) problems$")


@given(EDITS)
def test_any_spec_runs_or_is_refused_in_one_line_per_problem(edits: list[tuple[tuple, Any]]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "spec.yaml", Path(tmp) / "run"
        path.write_text(yaml.safe_dump(edited(edits), sort_keys=False))
        result = runner.invoke(app, ["run", str(path), "-o", str(out), "-q"])
        assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
        assert "Traceback" not in result.output
        assert result.exit_code in (0, 1, 2), result.output
        if result.exit_code == 2:
            lines = result.stderr.splitlines()
            assert lines[0].startswith("error: "), result.stderr
            many = PROBLEMS.match(lines[0])
            if many is None:
                assert len(lines) == 1, result.stderr
            else:
                count = int(many.group(1))
                listed = min(count, MAX_LISTED_PROBLEMS) + (count > MAX_LISTED_PROBLEMS)
                assert len(lines) == 1 + listed and all(line.startswith("  ") for line in lines[1:]), result.stderr
            assert not out.exists()
        else:
            assert (out / "metrics.csv").is_file()


SWEEP_DATA = copy.deepcopy(BASE) | {"seed": 3}
VARIES = {
    "robot.payload.mass": st.one_of(
        st.lists(st.sampled_from([0.0, 0.05, 0.1, 0.2]), min_size=1, max_size=3).map(lambda v: {"values": v}),
        st.tuples(st.floats(0, 0.1), st.floats(0.1, 0.3)).map(lambda p: {"uniform": list(p)}),
    ),
    "sensors.noise_std": st.one_of(
        st.just({"values": [0.0, 1e-4]}), st.just({"normal": [1e-4, 1e-5]}), st.just({"linspace": [0, 1e-4, 3]})
    ),
    "controllers.pd.gains.kp": st.just({"values": [0.5, 2.0], "scale": True}),
    "seed": st.just({"values": [1, 2]}),
}


@st.composite
def sweeps(draw: st.DrawFn) -> dict[str, Any]:
    keys = draw(st.lists(st.sampled_from(sorted(VARIES)), min_size=1, max_size=3, unique=True))
    vary = {k: draw(VARIES[k]) for k in keys}
    random = any("uniform" in v or "normal" in v for v in vary.values())
    count = draw(st.integers(1, 3)) if random else 1
    return {"vary": vary, "count": count, "batch": draw(st.integers(1, 4)), "record": False}


@settings(max_examples=10)
@given(sweeps(), st.randoms(use_true_random=False))
def test_any_plan_resumes_to_the_same_rows(section: dict[str, Any], rnd: Any) -> None:
    spec = spec_from_dict(SWEEP_DATA | {"sweep": section})
    plan = plan_sweep(spec)
    assert plan_sweep(spec).values == plan.values and plan_sweep(spec).fingerprint() == plan.fingerprint()
    with tempfile.TemporaryDirectory() as tmp:
        whole = sweep(plan, out=Path(tmp) / "whole", outputs=False, workers=1).rows
        cut = Path(tmp) / "cut"
        shutil.copytree(Path(tmp) / "whole", cut)
        lost = [u for u in sorted(store.done_units(cut)) if rnd.random() < 0.5]  # as if these had not finished
        for unit in lost:
            store.part_path(cut, unit).unlink()
        resumed = sweep(plan, resume=cut, outputs=False, workers=1)
        assert resumed.facts["units_run_now"] == len(lost)
        pd.testing.assert_frame_equal(resumed.rows, whole)
