"""A sweep, planned before anything runs: its parameters, every sample's values and spec, the batches.

:func:`plan_sweep` checks the spec's ``sweep:`` section completely (every path, every value, every
sample's spec) and returns a :class:`SweepPlan`:

- the samples: every combination of the grid parameters (``values``, ``linspace``; the first key
  slowest), each with ``count`` draws of the random ones (``uniform``, ``normal``). The draws come
  from the seed's sweep stream (:func:`robotctl.seeds.generator`), one parameter after the other in the
  order of the spec, ``(samples, width)`` at a time: a sample's values never depend on batching,
  workers or what ran before;
- each sample's spec: the spec with the sample's values written in (a ``scale: true`` value
  multiplies the spec's own), validated as any spec is;
- the units of work: samples that can share one batch of the engine (same robot and timing, same
  controllers, same task length; they may differ in model parameters, sensors, set-points, seeds
  and gains) in runs of ``sweep.batch``, numbered in sample order. A unit is what a worker runs
  and what is written to disk as one file, so resuming skips whole units.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robotctl.analysis.design import designed_spec
from robotctl.build import Arm, Experiment, build, from_dict, load, load_robot, payload_site, section_seeds
from robotctl.errors import ModelError, RobotctlError, SpecError, SpecProblems, first_line
from robotctl.resume import ResumeError, check_fingerprint
from robotctl.seeds import SWEEP, generator
from robotctl.spec import Spec, spec_from_dict
from robotctl.sweep import paths
from robotctl.sweep.parameters import Parameter

MAX_SAMPLES = 100_000
"""Samples a sweep may have (grid points times ``sweep.count``; a ``linspace`` at most as many values):
checked before anything is drawn or allocated."""

Progress = Callable[[str, int, int], None]
"""``progress(what, done, total)`` while a sweep is planned: ``what`` is ``"samples"``, then ``"models"``."""

MAX_BATCH_VALUES = 300_000_000
"""Numbers the engine logs for one unit at most (2.4 GB of float64): :data:`LOGGED` per tick, rollout and joint."""

LOGGED = 3
"""Per-joint arrays the engine logs per tick and rollout: true positions and velocities, commanded torques."""

PROGRESS_EVERY = 100
"""Samples between two calls of a planning :data:`Progress`."""


class NoSweepError(SpecError):
    """The spec (``where``) has no ``sweep:`` section: nothing says what varies."""

    def __init__(self, where: str) -> None:
        self.where = where
        super().__init__(f"{where}: no sweep: section")


class VaryError(SpecError):
    """Entry ``key`` of the spec's (``where``) ``sweep.vary`` cannot be planned: ``problem`` says why."""

    def __init__(self, where: str, key: str, problem: str) -> None:
        self.where, self.key, self.problem = where, key, problem
        super().__init__(f"{where}: sweep.vary.{key}: {problem}")


class SweepFolderError(ResumeError):
    """``folder`` cannot be continued as this sweep: ``reason`` says why (not a sweep folder, another sweep, a
    damaged or foreign file in it; ``damaged``: the folder is this sweep's, a file of it is damaged)."""


PER_ROLLOUT = (
    ("robot", "damping"),
    ("robot", "frictionloss"),
    ("robot", "payload"),
    ("robot", "scale"),
    ("sensors", "encoder_counts"),
    ("sensors", "noise_std"),
    ("sensors", "noise_seed"),
    ("seed",),
    ("task", "q0"),
    ("task", "q_d"),
    ("task", "low"),
    ("task", "high"),
    ("task", "seed"),
    ("task", "ik"),
)
"""Fields in which the samples of one batch may differ (each rollout gets its own); gains too."""

PLANT = PER_ROLLOUT[:4]
"""The simulated arm's fields: per rollout, unless gravity compensation uses the simulated model."""

NOT_RUN = (("description",), ("outputs",), ("sweep",), ("tune",))
"""Fields that do not change a rollout."""


@dataclass(frozen=True)
class Unit:
    """Samples run together: one batch of the engine, one file of results."""

    index: int
    samples: tuple[int, ...]


@dataclass
class SweepPlan:
    """Everything a sweep will run, checked (see the module docstring)."""

    spec: Spec
    parameters: list[Parameter]
    values: list[dict[str, Any]]  # per sample: parameter key -> the value written into its spec
    units: list[Unit]
    seed: int  # of the random draws and of the summary's intervals: sweep.seed, else the spec's
    base: dict[str, Any] = field(repr=False)

    @property
    def size(self) -> int:
        """Number of samples."""
        return len(self.values)

    def sample_data(self, i: int) -> dict[str, Any]:
        """Sample ``i``'s spec as a mapping."""
        data = json.loads(json.dumps(self.base))
        for p in self.parameters:
            for loc in p.locations:
                paths.put(data, loc, written(p, self.values[i][p.key], loc, self.base, self.spec.where))
        return data

    def sample_spec(self, i: int) -> Spec:
        """Sample ``i``'s spec, validated (made anew at each call: a plan never holds every sample's spec)."""
        return spec_from_dict(self.sample_data(i), source=self.spec.source)

    def fingerprint(self) -> str:
        """SHA-256 of what the sweep runs (the spec and every sample's values): a resumed sweep must match it."""
        text = json.dumps({"spec": self.base, "values": self.values, "units": [u.samples for u in self.units]})
        return hashlib.sha256(text.encode()).hexdigest()


def plan_sweep(spec: Spec, *, progress: Progress | None = None) -> SweepPlan:
    """Check the spec's ``sweep:`` section and plan every sample; :class:`SpecError` naming the field.

    A spec without a sweep is a :class:`NoSweepError`; an entry of ``sweep.vary`` that names no field
    or cannot scale the spec's value a :class:`VaryError` (its ``key`` says which); more than
    :data:`MAX_SAMPLES` samples a :class:`SweepSizeError`, before any is drawn. Every sample's spec is
    validated, then resolved against its robot as its unit will run it (:func:`check_models`: the
    robot, its payload site, per-joint vectors, set-points within the joint limits, the model
    variants compiled), so that nothing the sweep runs can be refused after its folder is made.
    ``progress`` is told how far planning is.
    """
    where = spec.where
    if spec.sweep is None:
        raise NoSweepError(where)
    spec = designed_spec(spec)[0]  # gains: auto designed once, on the nominal arm: every sample runs them
    sweep = spec.sweep
    base = spec.portable()
    for loc in NOT_RUN[2:]:
        base.pop(loc[0], None)
    parameters = []
    for key, vary in sweep.vary.items():
        try:
            parameters.append(Parameter(key, vary, locations=tuple(paths.locations(key, base))))
        except paths.PathError as exc:
            raise VaryError(where, key, exc.problem) from None
    randoms = [p for p in parameters if p.vary.random]
    if sweep.count > 1 and not randoms:
        raise SpecError(
            f"{where}: sweep.count: {sweep.count} draws of nothing random; add a uniform or normal entry to vary"
        )
    check_size(parameters, sweep.count, where)
    grid = [_grid_values(p, where) for p in parameters if not p.vary.random]
    combos = list(itertools.product(*grid)) if grid else [()]
    size = len(combos) * sweep.count
    seed = section_seeds(spec).sweep
    rng = generator(seed, SWEEP)
    draws = {p.key: _draws(p, rng, size) for p in randoms}
    values: list[dict[str, Any]] = []
    grid_keys = [p.key for p in parameters if not p.vary.random]
    for c, combo in enumerate(combos):
        for r in range(sweep.count):
            i = c * sweep.count + r
            row = dict(zip(grid_keys, combo, strict=True))
            row.update({k: v[i] for k, v in draws.items()})
            values.append({p.key: row[p.key] for p in parameters})
    plan = SweepPlan(spec=spec, parameters=parameters, values=values, units=[], seed=seed, base=base)
    plan.units = _units(plan, where, progress)
    check_models(plan, progress)
    return plan


class SweepSizeError(SpecError):
    """The sweep of ``where`` would have ``size`` samples (or a ``linspace`` of ``key`` that many values), more
    than :data:`MAX_SAMPLES`."""

    def __init__(self, where: str, size: int, how: str, key: str | None = None) -> None:
        self.where, self.size, self.key = where, size, key
        field = f"sweep.vary.{key}: linspace" if key is not None else "sweep"
        super().__init__(f"{where}: {field}: {size:,} {how}; a sweep has at most {MAX_SAMPLES:,} samples")


def check_size(parameters: list[Parameter], count: int, where: str) -> None:
    """:class:`SweepSizeError` when a linspace, or the grid times ``count`` draws, exceeds :data:`MAX_SAMPLES`."""
    sizes = []
    for p in parameters:
        if p.vary.linspace is not None and p.vary.linspace[2] > MAX_SAMPLES:
            raise SweepSizeError(where, p.vary.linspace[2], "values", key=p.key)
        if p.grid:
            sizes.append(p.vary.linspace[2] if p.vary.linspace is not None else len(p.vary.values or ()))
    size = math.prod(sizes) * count  # Python integers: no overflow
    if size > MAX_SAMPLES:
        grid = " x ".join(f"{n:,}" for n in sizes) or "1"
        raise SweepSizeError(where, size, f"samples ({grid} grid points x {count:,} draws each)")


def _grid_values(p: Parameter, where: str) -> list[Any]:
    if p.vary.linspace is not None:
        first, last, n = p.vary.linspace
        return [float(x) for x in np.linspace(first, last, n)]
    assert p.vary.values is not None
    return list(p.vary.values)


def _draws(p: Parameter, rng: np.random.Generator, size: int) -> list[Any]:
    """``size`` draws of a random parameter: a float each, or a list when it is drawn per joint."""
    if p.vary.uniform is not None:
        low, high = (np.asarray(v, dtype=float) for v in p.vary.uniform)
        width = max(low.size, high.size)
        x = rng.uniform(np.broadcast_to(low, width), np.broadcast_to(high, width), size=(size, width))
    else:
        assert p.vary.normal is not None
        mean, std = (np.asarray(v, dtype=float) for v in p.vary.normal)
        width = max(mean.size, std.size)
        x = rng.normal(np.broadcast_to(mean, width), np.broadcast_to(std, width), size=(size, width))
    return [float(row[0]) if width == 1 else [float(v) for v in row] for row in x]


def written(p: Parameter, value: Any, loc: paths.Location, base: dict[str, Any], where: str) -> Any:
    """What a sample's spec gets at ``loc``: ``value``, or with ``scale`` the spec's own value there times it.

    ``controllers.*.gains.kp`` with ``scale: true`` multiplies each controller's own gains by the factor.
    """
    if not p.vary.scale:
        return value
    own = paths.get(base, loc)
    if own is None:
        raise VaryError(
            where,
            p.key,
            "scale: the spec gives no value to scale; set one "
            "(robot.scale.* scales the model's own masses and friction)",
        )
    try:
        product = np.asarray(own, dtype=float) * np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise VaryError(where, p.key, f"scale: {value!r} does not multiply {own!r}") from None
    return float(product) if product.ndim == 0 else [float(v) for v in product]


def group_key(data: dict[str, Any]) -> str:
    """What the samples of one batch share: the sample's spec without the fields a rollout may have of its own."""
    shared = json.loads(json.dumps(data))
    own = PER_ROLLOUT if (shared.get("robot") or {}).get("gravity_model") != "actual" else PER_ROLLOUT[len(PLANT) :]
    for loc in own + NOT_RUN:
        node = paths.get(shared, loc[:-1]) if len(loc) > 1 else shared
        if isinstance(node, dict):
            node.pop(loc[-1], None)
    for controller in shared.get("controllers") or []:
        controller.pop("gains", None)
    shared["exact_sensors"] = (data.get("sensors") or {}).get("encoder_counts") == "exact"  # counts or none
    return json.dumps(shared, sort_keys=True)


def sample_error(plan: SweepPlan, i: int, exc: RobotctlError) -> SpecError:
    """Sample ``i``'s problem ``exc`` (a spec's, without its file, every one of them; or the model's) as one line
    naming the sample and its values."""
    keys = ", ".join(f"{k} = {v!r}" for k, v in plan.values[i].items())
    if isinstance(exc, SpecProblems):
        problem = "; ".join(exc.problems)
    elif isinstance(exc, ModelError):
        problem = first_line(exc)
    else:
        problem = str(exc).split(": ", 1)[-1].splitlines()[0]
    return SpecError(f"{plan.spec.where}: sweep: sample {i} ({keys}): {problem}")


def _units(plan: SweepPlan, where: str, progress: Progress | None = None) -> list[Unit]:
    """Every sample validated (its values then as validated); batches of one group, ``sweep.batch`` samples at most."""
    groups: dict[str, list[int]] = {}
    for i in range(plan.size):
        if progress is not None and i % PROGRESS_EVERY == 0:
            progress("samples", i, plan.size)
        try:
            data = plan.sample_spec(i).model_dump(mode="json")
        except SpecError as exc:
            raise sample_error(plan, i, exc) from None
        plan.values[i] = {p.key: _validated(data, p, plan.values[i][p.key]) for p in plan.parameters}
        groups.setdefault(group_key(data), []).append(i)
    size = plan.spec.sweep.batch if plan.spec.sweep is not None else 1
    chunks = [tuple(members[s : s + size]) for members in groups.values() for s in range(0, len(members), size)]
    return [Unit(index, samples) for index, samples in enumerate(sorted(chunks))]


def _validated(data: dict[str, Any], p: Parameter, value: Any) -> Any:
    """A sample's value as its validated spec ``data`` holds it (``1e-3`` read as text by YAML 1.1 -> 0.001)."""
    if p.vary.scale:
        return value  # the factor (the spec holds each location's own value times it)
    validated = paths.get(data, p.locations[0])
    if isinstance(validated, list) and len(validated) == 1 and not isinstance(value, list):
        return validated[0]  # one number for every joint, as it was given
    return value if validated is None else validated


def group_spec(plan: SweepPlan, unit: Unit) -> Spec:
    """The unit's shared spec: its first sample's, with every per-rollout field as the sweep's spec has it."""
    data = plan.sample_data(unit.samples[0])
    own = PER_ROLLOUT if (data["robot"].get("gravity_model") != "actual") else PER_ROLLOUT[len(PLANT) :]
    for loc in own:
        ours = paths.get(data, loc[:-1]) if len(loc) > 1 else data
        theirs = paths.get(plan.base, loc[:-1]) if len(loc) > 1 else plan.base
        if isinstance(ours, dict):
            if isinstance(theirs, dict) and loc[-1] in theirs:
                ours[loc[-1]] = theirs[loc[-1]]
            else:
                ours.pop(loc[-1], None)
    for controller, original in zip(data["controllers"], plan.base["controllers"], strict=True):
        controller["gains"] = original["gains"]
    return spec_from_dict(data, source=plan.spec.source)


def unit_experiments(plan: SweepPlan, unit: Unit) -> list[Experiment]:
    """Every sample of ``unit`` resolved (:func:`robotctl.build.build`) on the unit's one :class:`~robotctl.build.Arm`.

    A sample the arm refuses (a payload site it lacks, a set-point outside the joint limits, a model
    variant MuJoCo cannot compile) is a :class:`SpecError` naming the sample and its values.
    """
    shared = group_spec(plan, unit)
    robot = load_robot(shared)
    specs, sites = [], {}
    for i in unit.samples:
        spec = plan.sample_spec(i)
        try:
            sites[i] = payload_site(spec, robot)
        except SpecError as exc:
            raise sample_error(plan, i, exc) from None
        specs.append(spec)
    named = set(sites.values()) - {None}
    if len(named) > 1:
        raise SpecError(f"{shared.where}: sweep: robot.payload.site: one site for every sample, found {sorted(named)}")
    arm = Arm(shared, robot, payload_site=next(iter(named), None))
    experiments = []
    for i, spec in zip(unit.samples, specs, strict=True):
        try:
            experiments.append(build(spec, arm=arm))
        except (SpecError, ModelError) as exc:
            raise sample_error(plan, i, exc) from None
    return experiments


def check_models(plan: SweepPlan, progress: Progress | None = None) -> None:
    """Resolve every sample against its unit's arm (:func:`unit_experiments`), the checks of a run before it runs;
    a sample refused is a :class:`SpecError` naming it, a unit whose logs would exceed :data:`MAX_BATCH_VALUES`
    one naming ``sweep.batch``."""
    done = 0
    for unit in plan.units:
        if progress is not None:
            progress("models", done, plan.size)
        first = unit_experiments(plan, unit)[0]
        ticks, joints = first.schedule.n_ticks(first.control_dt) + 1, first.robot.n_joints
        values = LOGGED * len(unit.samples) * ticks * joints
        if values > MAX_BATCH_VALUES:
            raise SpecError(
                f"{plan.spec.where}: sweep.batch: {len(unit.samples)} samples of {ticks:,} ticks x {joints} joints "
                f"log {values:,} numbers at once; at most {MAX_BATCH_VALUES:,}: lower sweep.batch"
            )
        done += len(unit.samples)


def check_resumable(plan: SweepPlan, folder: object, recorded: str) -> None:
    """:class:`SweepFolderError` unless ``recorded`` (the sweep ``folder``'s fingerprint) is this plan's."""
    changed = "the folder holds another sweep (the spec or its samples changed since)"
    check_fingerprint(folder, {"fingerprint": recorded}, plan.fingerprint(), changed=changed, error=SweepFolderError)


def with_sweep_settings(
    spec: Spec | str | Path,
    *,
    vary: Mapping[str, Any] | None = None,
    count: int | None = None,
    seed: int | None = None,
) -> Spec:
    """``spec`` (a Spec, a YAML path or a built-in experiment's name) with sweep settings written in, as
    ``robotctl sweep --vary KEY=VALUES --count N --seed S`` does: ``vary`` (field path -> a list of values, or a
    mapping such as ``{"linspace": [0, 0.5, 21]}``) replaces the spec's ``sweep.vary``; ``count`` and ``seed``
    replace its own; the rest of its ``sweep:`` section stays. Nothing given: the spec as it is."""
    from robotctl.resources import spec_path
    from robotctl.spec import read_yaml

    if not vary and count is None and seed is None:
        return load(spec)
    if isinstance(spec, Spec):
        data, source = spec.portable(), spec.source
    else:
        source = spec_path(spec)
        data = read_yaml(source)
        if not isinstance(data, dict):
            return from_dict(data, source=source)  # its own error: not a mapping
    settings = dict(data.get("sweep") or {})
    if vary:
        settings["vary"] = {k: {"values": list(v)} if isinstance(v, list | tuple) else dict(v) for k, v in vary.items()}
    if count is not None:
        settings["count"] = count
    if seed is not None:
        settings["seed"] = seed
    data["sweep"] = settings
    return from_dict(data, source=source)
