"""What every refusal must look like: one ``error:`` line (or the documented list), its exit code, no traceback,
nothing left behind."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path


def assert_refused(result, *, code: int = 2, says: str = "", absent: Iterable[Path] = (), lines: int = 1) -> None:  # noqa: ANN001 - click's Result
    """``result`` (a CliRunner invocation) exited ``code`` with ``lines`` lines on stderr, the first ``error: ...``
    holding ``says``, no traceback, and none of the paths ``absent`` exists."""
    assert result.exit_code == code, (result.exit_code, result.output)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.output
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == lines, result.stderr
    assert says in result.stderr, result.stderr
    for path in absent:
        assert not Path(path).exists(), f"{path} was left behind"
