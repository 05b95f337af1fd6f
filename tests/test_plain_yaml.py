"""YAML that is not plain data is one line wherever robotctl reads YAML: specs, --vary values, target files; a
flat document (a model's defaults file) is read without PyYAML, as PyYAML reads it."""

from __future__ import annotations

import random
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.plain_yaml import MAX_NODES, YamlError, dump, parse, read_flat

from .conftest import CONFIGS
from .refusals import assert_refused

runner = CliRunner()

NOT_PLAIN = {
    "&a [*a]": "[0]: an alias refers to its own anchor (a value that contains itself)",
    "{values: &x [1, *x]}": "values[1]: an alias refers to its own anchor",
    "[2024-01-01]": "line 1, column 2: a date or time (2024-01-01) is not plain data; quote it to have text",
    "[2001-12-14t21:59:43.10-05:00]": "a date or time (2001-12-14t21:59:43.10-05:00) is not plain data",
    "!!binary aGVsbG8=": "binary data (!!binary aGVsbG8=) is not plain data",
    "!!set {a, b}": "a set (!!set {a, b}) is not plain data",
    "!!omap [a: 1]": "an ordered map (!!omap [a: 1]) is not plain data",
    "!!pairs [a: 1]": "a list of pairs (!!pairs [a: 1]) is not plain data",
    "[1, 2": "not valid YAML at line 1, column 6",
}


@pytest.mark.parametrize("value", sorted(NOT_PLAIN))
def test_a_vary_value_that_is_not_plain_data_is_one_line_and_leaves_no_folder(tmp_path: Path, value: str) -> None:
    out = tmp_path / "sweep"
    result = runner.invoke(
        app, ["sweep", str(CONFIGS / "pd.yaml"), "-V", f"robot.payload.mass={value}", "-o", str(out)]
    )
    assert_refused(result, says=NOT_PLAIN[value], absent=[out])
    assert result.stderr.startswith("error: --vary robot.payload.mass: ")


def spec_text(**top: str) -> str:
    base = yaml.safe_load((CONFIGS / "pd.yaml").read_text())
    base["task"]["duration"] = 0.05
    return yaml.safe_dump(base, sort_keys=False) + "".join(f"{k}: {v}\n" for k, v in top.items())


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"start": "2024-01-01"}, "column 8: a date or time (2024-01-01) is not plain data; quote it to have text"),
        ({"metrics": "&m {extra: [*m]}"}, "metrics.extra[0]: an alias refers to its own anchor"),
        ({"seed": "!!binary aGVsbG8="}, "binary data (!!binary aGVsbG8=) is not plain data"),
    ],
)
def test_a_spec_that_is_not_plain_data_is_one_line_for_run_check_tune_and_sweep(
    tmp_path: Path, extra: dict[str, str], message: str
) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text(spec_text(**extra))
    for command in ("run", "check", "tune", "sweep"):
        out = tmp_path / command
        args = [command, str(path)] + (["-o", str(out)] if command != "check" else [])
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (command, result.output)
        assert result.stderr.startswith(f"error: {path}: ") and result.stderr.count("\n") == 1, (command, result.stderr)
        assert message in result.stderr
        assert not out.exists()


def test_aliases_that_do_not_recurse_stay_allowed(tmp_path: Path) -> None:
    data = parse("gains: &g {kp: 1, kv: 2}\nother: *g\nlist: &l [1, 2]\nboth: [*l, *l]\n", where="x")
    assert data["other"] == {"kp": 1, "kv": 2} and data["both"] == [[1, 2], [1, 2]]


def test_aliases_that_expand_to_too_many_values_are_refused_without_expanding_them() -> None:
    lines = ["a0: &a0 [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]  # 10^9 values
    with pytest.raises(YamlError, match=f"more than {MAX_NODES:,} values once its aliases are expanded"):
        parse("\n".join(lines), where="laughs.yaml")


def test_a_targets_file_that_is_not_plain_data_is_one_line(tmp_path: Path) -> None:
    targets = tmp_path / "targets.yaml"
    targets.write_text("targets: &t {A: [0.1, 0.2, 0.3], B: *t}\n")
    result = runner.invoke(app, ["ik", "--targets", str(targets)])
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1 and "targets.B: an alias refers to its own anchor" in result.stderr


def test_yaml_nested_deeper_than_python_reads_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text("name: deep\nrobot: " + "[" * 20000 + "]" * 20000 + "\n")
    result = runner.invoke(app, ["run", str(path)])
    assert result.exit_code == 2 and result.stderr == f"error: {path}: nested too deeply to read\n"


TEXTS = [
    "",
    " ",
    "yes",
    "null",
    "1e3",
    "a: b",
    "#c",
    "'q' and \"dq\"",
    "C:\\path",
    " leading and trailing ",
    "word " * 60,
    "x" * 300,
    "accents: é ü ∑ 日本",
    "é" * 120,
    "€ " * 60,
    "line\nbreak",
    "tab\there",
    "\x07bell",
]


@pytest.mark.parametrize("text", TEXTS)
def test_dump_writes_what_the_python_emitter_writes(text):
    """The spec digest is a hash of this text: it must not depend on which of PyYAML's emitters wrote it."""
    data = {
        "name": text,
        "values": [text, 1.5, 2.5e-10, float("inf"), None, True, 3],
        "nested": {"k": {text or "k": text}},
    }
    data["a key of 101 characters " + "k" * 77] = text
    assert dump(data) == yaml.safe_dump(data, sort_keys=False)


def test_every_shipped_spec_dumps_as_before():
    """Each shipped config's resolved spec as the Python emitter writes it (what spec.yaml and spec_sha256 hold)."""
    from robotctl.spec import load_spec

    specs = [path for path in sorted(CONFIGS.glob("*.yaml")) if "controllers" in parse(path.read_text(), where="")]
    assert len(specs) > 10
    for path in specs:
        data = load_spec(path).model_dump(mode="json")
        assert dump(data) == yaml.safe_dump(data, sort_keys=False), path.name


FLAT_OR_NOT = [
    'a: 1', 'a: -0', 'a: -0.0', 'a: 0.10', 'a: 12345678901234567', 'a: {}', 'a: { }', 'a: {b: 1.57, c: -2}',
    'a: "x # y"   # z', 'a: 1 # c', '# only\n\na: "t"\n  # indented comment\nb: 2\n', 'a: 1\n\n',
    'yes: 1', 'on: 1', 'a: {on: 1}', 'a: {Null: 1}', 'a: 012', 'a: 1e3', 'a: 1.5e+3', 'a: 1_0', 'a: .5', 'a: 1.',
    'a: +1', 'a: 99999999999999999999', 'a: {b: 1, b: 2}', 'a: 1\na: 2', 'a: "x\\"y"', "a: 'x'", 'a: x', ' a: 1',
    'a: 1#c', 'a: {b: 1,}', 'a: {b:1}', 'a: "\u00e9"', 'a: 1\r\nb: 2', 'a: 1\u2028b: 2', 'a: 1\x85b: 2', 'a: [1]',
    '---\na: 1', 'a: 1\n...', 'a :1', '\ufeffa: 1', 'a: "\t"', 'a:\t1', '', '# nothing', 'a: 1\n  b: 2',
]  # fmt: skip
"""Documents a flat read must read as PyYAML does, or leave to PyYAML."""


@pytest.mark.parametrize("text", FLAT_OR_NOT)
def test_a_flat_document_is_read_as_pyyaml_reads_it_or_left_to_pyyaml(text: str) -> None:
    flat = read_flat(text)
    if flat is not None:
        assert repr(flat) == repr(yaml.safe_load(text))  # the types too: 1 against 1.0, -0.0 against 0
    assert _outcome(lambda t: parse(t, where="x"), text) == _outcome(yaml.safe_load, text)


def _outcome(read: Callable[[str], object], text: str) -> str:
    """What ``read`` makes of ``text``: its repr, or ``refused`` when it raises (bad YAML)."""
    try:
        return repr(read(text))
    except (YamlError, yaml.YAMLError):
        return "refused"


def random_number(rng: random.Random) -> str:
    """A plain decimal of up to 18 digits, signed or not, with a fraction of up to 20 digits or none."""
    whole = rng.choice(["-", ""]) + str(rng.randint(0, 10 ** rng.randint(0, 17)))
    return whole + rng.choice(["", "." + str(rng.randint(0, 10 ** rng.randint(0, 19))).zfill(rng.randint(1, 20))])


def test_the_defaults_files_and_random_flat_documents_are_read_without_pyyaml() -> None:
    files = sorted((CONFIGS.parent / "mjcf").glob("*/robotctl.yaml"))
    assert len(files) >= 5
    texts = [f.read_text() for f in files]
    rng = random.Random(0)
    for _ in range(300):
        keys = rng.sample(["description", "ik_held_joints", "a", "b_2", "_c", "joint5"], 3)
        lines = [f'{keys[0]}: "{rng.choice(["", "the arm (Table 1)", "a: b, {c} [d] # e"])}"  # note']
        lines += [f"{keys[1]}: {{{', '.join(f'j{i}: {random_number(rng)}' for i in range(rng.randint(0, 4)))}}}"]
        lines += [f"{keys[2]}: {random_number(rng)}", "# a comment", ""]
        texts.append("\n".join(lines))
    for text in texts:
        flat = read_flat(text)
        assert flat is not None and repr(flat) == repr(yaml.safe_load(text)), text
