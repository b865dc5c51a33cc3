"""The bundled sample data: where they are, and copying them into a user's folder.

The repository's top-level ``sample_data/`` folder is installed as the package
``reboundfit.sample_data`` (package data, see pyproject.toml), so
:func:`importlib.resources.files` finds the same files in a wheel, in an
editable install and in a source checkout.

:func:`copy_sample_data` never replaces or deletes anything it did not write:
a file that is already there is left alone when it is byte-for-byte the
bundled one and is an error when it differs, even with ``force``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass
from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path, PurePosixPath

from reboundfit.diagnostics import ReboundError

#: Import name of the data package (the repository's ``sample_data/`` folder).
PACKAGE = "reboundfit.sample_data"

#: Kinds of file that are sample data (the package-data globs of pyproject.toml).
DATA_SUFFIXES: frozenset[str] = frozenset({".csv", ".json", ".md", ".toml"})

#: The campaign that ``rebound fit`` reduces in the README's Quick start.
CAMPAIGN = "synthetic_paper_campaign"


@dataclass(frozen=True)
class CopyResult:
    """What :func:`copy_sample_data` did.

    Attributes
    ----------
    folder
        The destination folder.
    written
        Relative paths (POSIX) of the files written.
    unchanged
        Relative paths of the files that were already there, identical.
    """

    folder: Path
    written: tuple[str, ...]
    unchanged: tuple[str, ...]


def bundled_files() -> dict[str, Traversable]:
    """Return the sample-data files, keyed by their POSIX path relative to the data folder.

    Returns
    -------
    dict
        ``{"README.md": ..., "scenes/hertz_elastic.toml": ..., "synthetic_paper_campaign/drops.csv": ...}``
        in sorted order; only files whose suffix is in :data:`DATA_SUFFIXES`
        (the package's ``__init__.py`` is not sample data).

    Raises
    ------
    ReboundError
        If the installation carries no sample data (a broken install).
    """
    found: dict[str, Traversable] = {}

    def walk(node: Traversable, prefix: PurePosixPath) -> None:
        for child in node.iterdir():
            rel = prefix / child.name
            if child.is_dir():
                if child.name != "__pycache__":
                    walk(child, rel)
            elif PurePosixPath(child.name).suffix in DATA_SUFFIXES:
                found[str(rel)] = child

    walk(files(PACKAGE), PurePosixPath())
    if not found:
        raise ReboundError(f"{PACKAGE}: this installation carries no sample data (reinstall reboundfit)")
    return dict(sorted(found.items()))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def copy_sample_data(dest: str | Path, force: bool = False) -> CopyResult:
    """Write the bundled sample data into ``dest``.

    Parameters
    ----------
    dest
        Destination folder. It may be absent (it is created) or empty. A
        non-empty folder needs ``force``, and even then no existing file is
        replaced: each file to write must be absent or already identical.
    force
        Allow a non-empty ``dest``; the sample files are added beside what is
        there.

    Returns
    -------
    CopyResult
        The files written and those already present and identical.

    Raises
    ------
    ReboundError
        If ``dest`` is a file, is non-empty without ``force``, or holds a file
        (or folder) where a sample file would go whose content differs.

    Notes
    -----
    The files are first written into a temporary folder (beside ``dest`` when
    it does not exist, inside it otherwise), then moved into place: the whole
    folder by one rename, or file by file with hard links that fail rather
    than replace. Folders and files get the modes of the user's umask.
    """
    out = Path(dest)
    if out.exists() and not out.is_dir():
        raise ReboundError(f"{out}: exists and is not a folder")
    existed = out.is_dir()
    if existed and not force and any(out.iterdir()):
        raise ReboundError(
            f"{out}: folder exists and is not empty (use --force to add the sample files beside its content; "
            "no existing file is replaced)"
        )
    bundled = bundled_files()
    todo: dict[str, bytes] = {}
    unchanged: list[str] = []
    for rel, resource in bundled.items():
        data = resource.read_bytes()
        target = out / rel
        if target.is_file() and target.read_bytes() == data:
            unchanged.append(rel)
        elif target.exists() or target.is_symlink():
            raise ReboundError(f"{target}: exists and differs from the bundled sample file (nothing was written)")
        else:
            todo[rel] = data
    if todo:
        if existed:
            _add_files(out, todo)
        else:
            _create_folder(out, todo)
    return CopyResult(out, tuple(todo), tuple(unchanged))


def _stage(parent: Path, name: str, todo: dict[str, bytes]) -> Path:
    """Write ``todo`` into a new temporary folder in ``parent``; return the folder."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.tmp-", dir=parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; the final folder follows the umask
        for rel, data in todo.items():
            path = tmp / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp


def _create_folder(out: Path, todo: dict[str, bytes]) -> None:
    out = out.absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = _stage(out.parent, out.name, todo)
    try:
        os.rename(tmp, out)  # fails if another process filled ``out`` meanwhile
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ReboundError(f"{out}: appeared while the sample data were being written (nothing was written)") from None


def _add_files(out: Path, todo: dict[str, bytes]) -> None:
    tmp = _stage(out, "sample-data", todo)
    try:
        for rel in todo:
            target = out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            try:
                _place(tmp / rel, target)
            except FileExistsError:
                if not (target.is_file() and target.read_bytes() == todo[rel]):
                    raise ReboundError(f"{target}: appeared while the sample data were being written") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _place(staged: Path, target: Path) -> None:
    """Move ``staged`` to ``target`` without ever replacing it (FileExistsError if it exists)."""
    try:
        os.link(staged, target)
    except FileExistsError:
        raise
    except OSError:  # no hard links on this file system: exclusive create, then copy
        with open(target, "xb") as fh:
            fh.write(staged.read_bytes())
