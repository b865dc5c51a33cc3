"""Helpers shared by the commands: one-line errors, atomic single files, progress."""

from __future__ import annotations

import functools
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import typer

F = TypeVar("F", bound=Callable[..., Any])

#: Exit code for bad input (as click uses for usage errors).
EXIT_BAD_INPUT = 2


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``error: message`` on one line to stderr and return the Exit to raise."""
    typer.echo(f"error: {' '.join(str(message).split())}", err=True)
    return typer.Exit(code)


def user_errors(func: F) -> F:
    """Turn library errors (ReboundError, OSError) into a one-line message and exit 2."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from reboundfit.errors import ReboundError

        try:
            return func(*args, **kwargs)
        except ReboundError as exc:
            raise fail(str(exc)) from None
        except OSError as exc:
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            raise fail(f"{where}{exc.strerror or exc}") from None

    return wrapper  # type: ignore[return-value]


def print_json(obj: Any) -> None:
    """Print ``obj`` as JSON on stdout (no NaN: non-finite floats become null)."""
    from reboundfit.jsonsafe import json_safe

    typer.echo(json.dumps(json_safe(obj), indent=2, ensure_ascii=False))


def refuse_overwrite(path: Path, force: bool) -> None:
    """Refuse to replace an existing file unless ``force``."""
    from reboundfit.errors import ReboundError

    if path.exists() and not force:
        raise ReboundError(f"{path}: file exists (use --force to replace it)")


def write_atomic(path: Path, writer: Callable[[Path], Any]) -> None:
    """Call ``writer(tmp)`` on a temporary file beside ``path``, then move it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.tmp-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def progress(items: Iterable[Any], length: int, label: str, enabled: bool = True) -> Iterator[Any]:
    """Iterate ``items`` with a progress bar on stderr (only when stderr is a terminal)."""
    if not enabled or not sys.stderr.isatty():
        yield from items
        return
    with typer.progressbar(items, length=length, label=label, file=sys.stderr) as bar:
        yield from bar
