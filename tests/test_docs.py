"""The README and the documentation site: pages in the nav, specs that validate, a Quickstart that runs.

The site itself is built by ``mkdocs build --strict`` in CI (it needs the ``docs`` extra); these
tests need only the test extra: they read ``mkdocs.yml`` and the pages, and call the generators of
the reference pages (``docs/references.py``) without MkDocs.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pandas as pd
import yaml

from .conftest import ROOT

DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = sorted([README, *DOCS.rglob("*.md")])

BLOCK = re.compile(r"^```(?P<lang>[a-z]*)\n(?P<body>.*?)^```$", re.MULTILINE | re.DOTALL)
"""A fenced code block of a Markdown page, with its language."""


def references() -> ModuleType:
    """``docs/references.py``, the MkDocs hook that writes the reference pages, loaded by path."""
    spec = importlib.util.spec_from_file_location("references", DOCS / "references.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def nav_pages(entries: Any) -> list[str]:
    """Every page file the nav of ``mkdocs.yml`` lists, at any depth."""
    if isinstance(entries, str):
        return [entries]
    if isinstance(entries, list):
        return [page for entry in entries for page in nav_pages(entry)]
    return [page for value in entries.values() for page in nav_pages(value)]


def test_every_page_is_in_the_nav_and_every_nav_entry_is_a_page() -> None:
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    listed = nav_pages(config["nav"])
    on_disk = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md"))
    assert sorted(set(on_disk) - set(listed)) == [], "pages under docs/ that the nav of mkdocs.yml leaves out"
    assert sorted(set(listed) - set(on_disk)) == [], "nav entries of mkdocs.yml without a page"
    assert len(listed) == len(set(listed)), "a page listed twice in the nav"


def test_every_yaml_spec_the_docs_show_validates() -> None:
    """A YAML block whose keys are spec keys is (part of) a spec: on top of a minimal spec it must validate."""
    from robotctl.spec import Spec, spec_from_dict

    base = {
        "name": "docs",
        "robot": "reyes_3dof",
        "task": {"kind": "setpoint", "q_d": 0.5},
        "controllers": [{"kind": "pd", "gains": {"kp": 10, "kv": 1}}],
    }
    checked = 0
    for page in PAGES:
        for number, block in enumerate(BLOCK.finditer(page.read_text(encoding="utf-8"))):
            data = yaml.safe_load(block["body"]) if block["lang"] == "yaml" else None
            if isinstance(data, dict) and set(data) <= set(Spec.model_fields):
                spec_from_dict({**base, **data}, source=Path(f"{page.relative_to(ROOT)} block {number}"))
                checked += 1
    assert checked >= 5  # the README Quickstart, the guide's specs and sections: not a silent pass


def quickstart() -> tuple[str, str]:
    """The README Quickstart's spec (its first YAML block) and the file name its commands run it as."""
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Quickstart") :]
    spec = next(b["body"] for b in BLOCK.finditer(section) if b["lang"] == "yaml")
    after = section[section.index(spec) + len(spec) :]
    return spec, re.search(r"robotctl run (\S+\.yaml)", after)[1]


def test_the_readme_quickstart_spec_runs_as_its_commands_say(tmp_path: Path) -> None:
    spec, name = quickstart()
    data = yaml.safe_load(spec)
    data["task"]["duration"] = 0.2  # the README's run, shortened
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "robotctl", "run", str(path), "--out", str(out), "--quiet", "--no-rerun"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    metrics = pd.read_csv(out / "metrics.csv")
    assert list(metrics["controller"]) == [c.get("label", c["kind"]) for c in data["controllers"]]
    assert (metrics["status"] == "ok").all()


def test_the_spec_reference_has_every_key_with_a_description() -> None:
    from robotctl import Spec

    refs = references()
    text = refs.spec_reference()
    for path, model in refs.spec_sections(Spec):
        for key, field in refs.spec_fields(model):
            assert field.description, f"{model.__name__}.{key} ({path}.{key}) has no Field(description=...)"
            assert f"| `{key}` |" in text
    assert "`task` (kind: `trajectory`)" in text and "`sweep.vary.<key>`" in text


def test_the_cli_reference_has_every_command_and_option() -> None:
    import typer

    refs = references()
    text = refs.cli_reference()
    root = typer.main.get_command(refs.cli_app())
    context = root.context_class(root, info_name="robotctl")
    for name in root.list_commands(context):
        assert f"### `robotctl {name}`" in text
        for param in root.get_command(context, name).params:
            assert all(opt in text for opt in param.opts if opt.startswith("-"))
    prose = re.sub(r"```.*?```|`[^`]*`", "", text, flags=re.DOTALL)
    assert not re.search(r"<[A-Za-z]", prose), "a <placeholder> outside code would vanish as an HTML tag"
    assert "`experiments/<name>/<stamp>/`" in text  # run --out's help: its placeholders in code, kept


def test_the_api_reference_documents_the_package_api() -> None:
    import robotctl

    text = references().api_reference()
    for name in robotctl.__all__:
        obj = getattr(robotctl, name)
        obj = getattr(obj, "function", obj)  # robotctl.tune, robotctl.sweep: packages whose call is the command's
        if isinstance(obj, type) or callable(obj):
            assert f"::: {obj.__module__}.{obj.__qualname__}\n" in text
            assert f"heading: 'robotctl.{name}'" in text
