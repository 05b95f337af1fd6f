"""The docs' tables of numbers are what the program gives: each marked table is run and compared.

The markers, the generators and ``python -m tests.docs_tables --update`` are in :mod:`tests.docs_tables`.
Tables of one run are checked together (the run is made once); the runs that take more than a few
seconds are ``slow`` (CI runs them in a step of their own: ``pytest -m slow tests/test_docs_tables.py``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from . import docs_tables
from .docs_tables import GENERATORS, MarkerError, all_marked_tables, difference, marked_tables, rewrite, sources


def test_every_marker_names_a_generator_and_every_generator_has_a_page() -> None:
    marked = all_marked_tables()
    unknown = sorted({f"{t.id}: {t.name}" for t in marked if t.name not in GENERATORS})
    assert not unknown, f"tables marked with no generator: {unknown}; known: {', '.join(GENERATORS)}"
    unused = sorted(set(GENERATORS) - {t.name for t in marked})
    assert not unused, f"generators no page shows (mark a table `<!-- table: NAME -->` or remove them): {unused}"


@pytest.mark.parametrize(
    "source",
    [pytest.param(s, marks=[pytest.mark.slow] if gs[0].slow else [], id=s) for s, gs in sources().items()],
)
def test_the_marked_tables_are_what_the_program_gives(source: str) -> None:
    generators = sources()[source]
    assert len({g.slow for g in generators}) == 1, f"{source}: its tables are not all slow or all fast"
    marked = all_marked_tables()
    wrong = []
    for g in generators:
        expected = g.make()
        wrong += [difference(t, expected) for t in marked if t.name == g.name and t.lines != expected]
    assert not wrong, (
        "the pages disagree with the program; if the change is on purpose: "
        f"python -m tests.docs_tables --update {' '.join(g.name for g in generators)}\n\n" + "\n\n".join(wrong)
    )


PAGE = """# A page

Text, then a table the program makes:

<!-- table: {name} -->
| old | header |
|---|---|
| 1 | 2 |
| 3 | 4 |

Text after it.
"""


def test_a_table_is_the_run_of_bar_lines_below_its_marker(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(PAGE.format(name="x"))
    (table,) = marked_tables(page)
    assert (table.name, table.line) == ("x", 5)
    assert table.lines == ["| old | header |", "|---|---|", "| 1 | 2 |", "| 3 | 4 |"]


def test_a_marker_not_directly_above_a_table_is_refused(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(PAGE.format(name="x").replace("-->\n|", "-->\n\n|", 1))
    with pytest.raises(MarkerError, match=r"page.md:5: a table marker must sit directly above"):
        marked_tables(page)


def test_rewrite_replaces_only_the_named_tables_and_keeps_the_text(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(PAGE.format(name="x") + "\n" + PAGE.format(name="y"))
    new = docs_tables.markdown_table(["a", "b | c"], [["1", "2"]])
    assert rewrite(page, {"x": new}) == ["x"]
    text = page.read_text()
    assert text.count("| old | header |") == 1  # y's table is left alone
    assert "<!-- table: x -->\n| a | b \\| c |\n|---|---|\n| 1 | 2 |\n\nText after it." in text
    assert rewrite(page, {"x": new}) == []  # the same lines: nothing to write
    assert page.read_text() == text


def test_update_refuses_an_unknown_table_name_naming_the_known_ones(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(PAGE.format(name="compare_setpoint"))
    with pytest.raises(KeyError, match="unknown table nosuch; known: compare_setpoint, "):
        docs_tables.update(["nosuch"], pages=[page])
    assert page.read_text() == PAGE.format(name="compare_setpoint")


@pytest.mark.parametrize(
    ("value", "text"),
    [(19.7301, "19.73"), (0.0007834, "0.0007834"), (4.488e-6, "4.488e-6"), (8.29e-38, "8.29e-38"), (2297, "2297")],
)
def test_numbers_have_four_significant_figures(value: float, text: str) -> None:
    assert docs_tables.num(value) == text
