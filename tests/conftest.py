"""Fixtures shared by the test files."""

from __future__ import annotations

import io
import sys
from collections.abc import Callable, Sequence

import pytest


@pytest.fixture
def run_rebound(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> Callable[..., tuple[int, str, str]]:
    """Run ``rebound ARGS`` in-process through the console entry point; return (exit code, stdout, stderr).

    ``stdin`` (bytes) replaces standard input for the run.
    """
    from reboundfit.cli.app import main

    def run(args: Sequence[object], stdin: bytes | None = None) -> tuple[int, str, str]:
        monkeypatch.setattr(sys, "argv", ["rebound", *map(str, args)])
        if stdin is not None:
            monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin), encoding="utf-8"))
        with pytest.raises(SystemExit) as exc:
            main()
        out = capsys.readouterr()
        return exc.value.code, out.out, out.err  # type: ignore[return-value]

    return run
