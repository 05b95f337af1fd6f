"""The README's and the docs' output blocks are what the program prints: each is run and compared.

A block of program output in ``README.md`` or ``docs/**/*.md`` is marked by an HTML comment on the
line above its opening fence::

    <!-- output: robotctl run configs/compare_setpoint.yaml -->
    ```
    ...the output...
    ```

The command runs in a fresh folder that sees the repository's ``configs/``, ``examples/`` and
``mjcf/`` (so paths read as in a checkout) and its output is compared with the block, line by line
(trailing spaces ignored). In the block, a line ``$ COMMAND`` first is the command echoed and is
skipped; a line ``...`` stands for any number of lines; ``<any>`` within a line for any text (a
time, a timestamp). ``<tmp>`` in the command is a new folder's path (an ``--out`` that does not
exist yet), and reads ``<tmp>`` in the output too. Progress lines (stderr is not a terminal here)
are not part of the output, as a terminal's transient progress bar is not. A marker
``<!-- output: COMMAND | exit N -->`` expects exit code N (default 0).
"""

from __future__ import annotations

import os
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest
from typer.testing import CliRunner

from robotctl.cli import app
from robotctl.cli.progress import LINE as PROGRESS_LINE

from .conftest import PAGES, ROOT

MARKER = re.compile(r"^<!-- output: (?P<command>.+?)(?: \| exit (?P<exit>\d+))? -->$")


@dataclass(frozen=True)
class OutputBlock:
    """A marked block: where it is, the command and what the page says it prints."""

    page: Path
    line: int  # 1-based line of the marker
    command: str
    exit_code: int
    expected: list[str]

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def output_blocks(page: Path) -> list[OutputBlock]:
    """Every marked block of ``page``; a marker not followed by a fenced block fails the test that reads it."""
    lines = page.read_text().splitlines()
    blocks = []
    for i, text in enumerate(lines):
        match = MARKER.match(text.strip())
        if not match:
            continue
        if i + 1 >= len(lines) or not lines[i + 1].startswith("```"):
            raise AssertionError(f"{page}:{i + 1}: an output marker must be followed by a fenced block")
        end = next(k for k in range(i + 2, len(lines)) if lines[k].startswith("```"))
        body = lines[i + 2 : end]
        if body and body[0].startswith("$ "):
            body = body[1:]
        blocks.append(OutputBlock(page, i + 1, match["command"], int(match["exit"] or 0), body))
    return blocks


BLOCKS = [block for page in PAGES for block in output_blocks(page)]


def line_pattern(expected: str) -> str:
    """A regex for one expected line: literal, with ``<any>`` matching any text."""
    return ".*?".join(re.escape(part) for part in expected.rstrip().split("<any>"))


def matches(expected: list[str], actual: list[str]) -> bool:
    """Whether ``actual`` lines are ``expected`` (``...`` lines match any number of lines)."""
    pattern = "".join(r"(?:[^\n]*\n)*?" if e.strip() == "..." else line_pattern(e) + r"[ \t]*\n" for e in expected)
    return re.fullmatch(pattern, "".join(a.rstrip() + "\n" for a in actual)) is not None


@pytest.fixture
def checkout_like(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh working folder in which configs/, examples/ and mjcf/ are the repository's."""
    for name in ("configs", "examples", "mjcf"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_every_page_with_output_is_read() -> None:
    assert BLOCKS, "no output block is marked: the check checks nothing"


@pytest.mark.parametrize("block", BLOCKS, ids=[b.id for b in BLOCKS])
def test_the_block_is_what_the_command_prints(block: OutputBlock, checkout_like: Path) -> None:
    out = str(checkout_like / "out")
    words = [word.replace("<tmp>", out) for word in shlex.split(block.command)]
    assert words[0] == "robotctl", f"{block.id}: only robotctl commands are run"
    result = CliRunner().invoke(app, words[1:], env={**os.environ, "COLUMNS": "200"})
    output = result.output.replace(out, "<tmp>")
    printed = [line for line in output.splitlines() if not PROGRESS_LINE.match(line)]
    assert result.exit_code == block.exit_code, f"{block.id}: exit {result.exit_code}\n{result.output}"
    assert matches(block.expected, printed), (
        f"{block.id}: `{block.command}` prints\n"
        + "\n".join(printed)
        + "\n\nbut the page shows\n"
        + "\n".join(block.expected)
    )


@pytest.mark.parametrize(
    ("expected", "actual", "same"),
    [
        (["a", "...", "z"], ["a", "b", "c", "z"], True),
        (["a", "...", "z"], ["a", "z"], True),
        (["time <any> ms"], ["time 162.34 ms"], True),
        (["a", "b"], ["a", "c"], False),
        (["a"], ["a", "b"], False),
        (["a  "], ["a"], True),
    ],
)
def test_blocks_match_as_documented(expected: list[str], actual: list[str], same: bool) -> None:
    assert matches(expected, actual) is same
