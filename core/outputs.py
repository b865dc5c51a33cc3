"""Safe output folders: build in a temporary folder, then move into place.

A run that fails half-way leaves nothing behind, and an existing folder of
results is never replaced without ``force``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from reboundfit.errors import ReboundError


def check_output_dir(path: str | Path, force: bool) -> Path:
    """Refuse an existing non-empty ``path`` unless ``force``; return it as a Path."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ReboundError(f"{out}: exists and is not a folder")
    if out.exists() and any(out.iterdir()) and not force:
        raise ReboundError(f"{out}: folder exists and is not empty (use --force to replace it)")
    return out


@contextmanager
def atomic_output_dir(path: str | Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; on success it replaces ``path``.

    Parameters
    ----------
    path
        Final output folder.
    force
        Replace an existing non-empty folder.

    Raises
    ------
    ReboundError
        If ``path`` exists, is not empty and ``force`` is false.
    """
    out = check_output_dir(path, force).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        out.rename(old)
    tmp.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
