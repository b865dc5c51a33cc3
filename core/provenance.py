"""The installed version of reboundfit (read from the package metadata, only when asked).

Provenance of a report: when, by which command and versions, from which inputs (hashed).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import platform
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

#: Distributions whose versions a report records (read from the installed metadata, nothing imported).
PACKAGES = ("reboundfit", "numpy", "scipy", "lmfit", "matplotlib", "pandas", "typer")


def versions() -> dict[str, str | None]:
    """``{"python": ..., package: version or None}``."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def sha256_of(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def provenance(inputs: Sequence[tuple[str, int]], command: Sequence[str] | None = None) -> dict[str, Any]:
    """``{"created_utc", "command", "versions", "inputs": [{"path", "sha256", "rows"}]}``.

    ``inputs`` are ``(name, data rows read)``; a name that is not a file (a DataFrame) gets ``sha256`` null.
    """
    rows = []
    for name, n in inputs:
        p = Path(name)
        digest = sha256_of(p) if not name.startswith("<") and p.is_file() else None
        rows.append({"path": str(name), "sha256": digest, "rows": int(n)})
    return {
        "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": list(sys.argv if command is None else command),
        "versions": versions(),
        "inputs": rows,
    }


def version() -> str:
    """Return the version string, ``0+unknown`` when running from a source tree that is not installed."""
    # importlib.metadata costs ~30 ms: imported here, when the version is asked for.
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as _version

    try:
        return _version("reboundfit")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0+unknown"
