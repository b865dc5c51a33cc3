"""Safe output folders, and the JSON-safe values written into them.

Output folders are built in a temporary folder, then moved into place without ever replacing by surprise.
Values bound for JSON become Python scalars, and NaN or infinity become ``null`` (:func:`json_safe`).

The rules (README, "Your data is safe"):

* Every folder rebound writes carries a manifest, :data:`MANIFEST_NAME`: what wrote it, when, and the
  files it holds.  ``force`` replaces a folder only if it has that manifest and holds nothing else.
* An output folder that is or contains an input file, the current folder, the home folder or ``/`` is
  refused, ``force`` or not; so is a non-empty folder without a manifest.
* The final move itself refuses to replace (``renameat2(RENAME_NOREPLACE)`` on Linux; elsewhere an
  atomic ``mkdir`` claims the name first): of two runs to one folder exactly one writes.  With ``force``
  the old folder is renamed away to a trash name, the new one renamed in, then only the files the old
  manifest lists are deleted.
* The manifest is not trusted blindly (issue 20): it records, at write time, the SHA-256 of every file
  (its token), and ``force`` deletes only a listed entry that has rebound's name pattern (no hidden
  names but the manifest, a data or figure extension, :data:`OUTPUT_SUFFIXES`), is a regular file
  reached through real folders (every step opened with ``O_NOFOLLOW`` relative to the folder above,
  so a symbolic link inside ``--out`` is never followed) and still has its recorded hash.  A folder
  with any other entry, or a write-protected one (whose files could not be deleted after the move),
  is refused before anything moves.
* The temporary folder is ``.<name>.rebound-tmp-<pid>-<random>`` beside the output, with a marker file;
  a run to the same output removes the ones whose process is dead.
* Folders and files follow the umask (``os.mkdir``, not ``tempfile.mkdtemp``'s 0700).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import datetime as _dt
import errno
import json
import math
import os
import secrets
import shutil
import signal
import stat
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from reboundfit.diagnostics import Diagnostic, ReboundError

#: File name of the manifest in every output folder.
MANIFEST_NAME = ".rebound-manifest.json"
#: Marker file of a temporary folder (holds the owning pid).
TMP_MARKER = ".rebound-tmp"
#: Tool name in the manifest (a manifest with another name is not ours).
MANIFEST_TOOL = "reboundfit"
#: Extensions of the files rebound writes into an output folder (reports, tables, scenes, figures).
OUTPUT_SUFFIXES: frozenset[str] = frozenset(
    {".md", ".json", ".csv", ".toml", ".txt", ".html", ".tex", ".ipynb", ".png", ".svg", ".svgz", ".pdf", ".eps", ".ps"}
    | {".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".pgf", ".raw", ".rgba"}
)
_HASH_CHUNK = 1 << 20
_TMP_TAG = "rebound-tmp"
_TRASH_TAG = "rebound-trash"
_SIGNALS_BLOCKED = tuple(getattr(signal, s) for s in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, s))


class OutputRefused(ReboundError):
    """The output folder cannot be written (it is protected, foreign, or another run got there first)."""


# ----------------------------------------------------------------------------------------------
# Checks
# ----------------------------------------------------------------------------------------------


def read_manifest(folder: Path) -> dict | None:
    """Return the manifest of ``folder`` if it has a valid one written by rebound, else ``None``."""
    try:
        data = json.loads((folder / MANIFEST_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("tool") != MANIFEST_TOOL or not isinstance(data.get("files"), list):
        return None
    if not all(isinstance(f, str) for f in data["files"]):
        return None
    return data


def _listed(folder: Path) -> list[str]:
    """Everything under ``folder`` as relative POSIX paths, folders with a trailing ``/`` (links not followed)."""
    out = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        for name in dirs:
            link = os.path.islink(os.path.join(root, name))
            out.append((rel / name).as_posix() + ("" if link else "/"))
        out.extend((rel / name).as_posix() for name in files)
    return sorted(out)


def unknown_files(folder: Path, manifest: dict) -> list[str]:
    """Files in ``folder`` that its manifest does not list (rebound did not write them)."""
    known = set(manifest["files"]) | {MANIFEST_NAME}
    return [f for f in _listed(folder) if f not in known]


def rebound_name(rel: str) -> bool:
    """Whether ``rel`` (a manifest entry) has the pattern of a file rebound writes.

    Relative, no ``..``, no empty or hidden component (the nested manifests of a batch excepted), no
    control character, and an extension of :data:`OUTPUT_SUFFIXES` (or the manifest's own name).
    """
    if not rel or rel.startswith("/") or rel.endswith("/") or "\\" in rel:
        return False
    parts = rel.split("/")
    for part in parts:
        if part in ("", ".", "..") or any(ord(ch) < 32 or ord(ch) == 127 for ch in part):
            return False
        if part.startswith(".") and part != MANIFEST_NAME:
            return False
    last = parts[-1]
    return last == MANIFEST_NAME or Path(last).suffix.lower() in OUTPUT_SUFFIXES


_OPEN_DIR = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_NOFOLLOW", 0)
_OPEN_FILE = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0)


def _open_parent(root_fd: int, parts: list[str]) -> int | None:
    """Return a descriptor of the folder holding ``parts[-1]``, every step a real folder (no link followed), or None."""
    fd = os.dup(root_fd)
    for part in parts[:-1]:
        try:
            nxt = os.open(part, _OPEN_DIR, dir_fd=fd)
        except OSError:
            os.close(fd)
            return None
        os.close(fd)
        fd = nxt
    return fd


def _sha256_at(dir_fd: int, name: str) -> str | None:
    """SHA-256 of the regular file ``name`` in ``dir_fd`` (not following a link), or None."""
    import hashlib

    try:
        st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
        if not stat.S_ISREG(st.st_mode):
            return None
        fd = os.open(name, _OPEN_FILE, dir_fd=dir_fd)
    except OSError:
        return None
    h = hashlib.sha256()
    try:
        with os.fdopen(fd, "rb") as f:
            while chunk := f.read(_HASH_CHUNK):
                h.update(chunk)
    except OSError:
        return None
    return h.hexdigest()


def _file_hashes(folder: Path, files: Iterable[str]) -> dict[str, str]:
    """Return the SHA-256 of each regular file among ``files`` (relative to ``folder``), at write time."""
    out: dict[str, str] = {}
    root = os.open(folder, _OPEN_DIR)
    try:
        for rel in files:
            if rel.endswith("/"):
                continue
            parts = rel.split("/")
            fd = _open_parent(root, parts)
            if fd is None:
                continue
            try:
                digest = _sha256_at(fd, parts[-1])
            finally:
                os.close(fd)
            if digest is not None:
                out[rel] = digest
    finally:
        os.close(root)
    return out


def unverified_files(folder: Path, manifest: dict) -> list[str]:
    """Entries of ``folder``'s manifest that ``force`` must not delete: not rebound's, linked, or changed.

    An entry that is gone is fine; one that exists must have rebound's name pattern
    (:func:`rebound_name`), be a regular file reached through real folders, and still have the
    SHA-256 the manifest recorded when rebound wrote it.  A listed folder must be a real folder.
    """
    hashes = manifest.get("sha256")
    hashes = hashes if isinstance(hashes, dict) else {}
    bad: list[str] = []
    try:
        root = os.open(folder, _OPEN_DIR)
    except OSError:
        return [f for f in manifest["files"]]
    try:
        for rel in manifest["files"]:
            parts = rel.rstrip("/").split("/")
            fd = _open_parent(root, parts) if rel.rstrip("/") else None
            if fd is None:
                if rel.rstrip("/") and not _gone(folder, parts):
                    bad.append(rel)  # reached through a link, or not reachable: not ours to touch
                continue
            try:
                try:
                    st = os.stat(parts[-1], dir_fd=fd, follow_symlinks=False)
                except FileNotFoundError:
                    continue
                except OSError:
                    bad.append(rel)
                    continue
                if rel.endswith("/"):
                    if not stat.S_ISDIR(st.st_mode) or not rebound_name(rel.rstrip("/") + "/x.md"):
                        bad.append(rel)
                    continue
                ours = rebound_name(rel) and stat.S_ISREG(st.st_mode)
                if not ours or hashes.get(rel) != _sha256_at(fd, parts[-1]):
                    bad.append(rel)
            finally:
                os.close(fd)
    finally:
        os.close(root)
    return bad


def _gone(folder: Path, parts: list[str]) -> bool:
    """Whether the path ``parts`` under ``folder`` does not exist at all (no step of it is a link)."""
    here = folder
    for part in parts:
        here = here / part
        if here.is_symlink():
            return False
        if not os.path.lexists(here):
            return True
    return False


def write_protected(folder: Path) -> list[str]:
    """Folders under ``folder`` (itself included) whose entries this process could not delete."""
    out = []
    for root, dirs, _files in os.walk(folder):
        if not os.access(root, os.W_OK | os.X_OK):
            out.append(Path(root).relative_to(folder).as_posix() + "/")
        dirs[:] = [d for d in dirs if not os.path.islink(os.path.join(root, d))]
    return out


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def _protected(out: Path) -> list[tuple[Path, str]]:
    places: list[tuple[Path, str]] = [
        (Path(out.anchor), "the root folder"),
        (Path.cwd().resolve(), "the current folder"),
    ]
    try:
        places.append((Path.home().resolve(), "your home folder"))
    except (RuntimeError, KeyError, OSError):
        pass
    return places


def check_output_dir(path: str | Path, force: bool, *, inputs: Iterable[str | Path] = ()) -> Path:
    """Refuse an output folder rebound must not write or replace; return it as a Path.

    Parameters
    ----------
    path
        The output folder.
    force
        Replace a folder that rebound wrote (it has a manifest and nothing else).
    inputs
        Input files of the run: an output folder that is or contains one is refused.

    Raises
    ------
    OutputRefused
        With the reason and the fix.
    """
    out = Path(path)
    if os.path.islink(out):
        raise OutputRefused(f"{out}: is a symbolic link; give the folder it points to, or a new folder, as --out")
    real = out.resolve()
    for place, what in _protected(real):
        if _inside(place, real):
            raise OutputRefused(
                f"{out}: is or contains {what}; rebound writes a whole folder there and --force would replace "
                "it, so give a new folder, e.g. --out rebound-report"
            )
    for inp in inputs:
        p = Path(inp)
        try:
            candidates = {p.resolve(), p.absolute().parent.resolve() / p.name}
        except (OSError, RuntimeError):  # a link loop cannot be inside anything we write
            candidates = {p.absolute()}
        for candidate in candidates:
            if _inside(candidate, real):
                raise OutputRefused(
                    f"{out}: is or contains the input file {inp}; give an --out folder apart from the inputs"
                )
    try:
        st = os.stat(out)
    except FileNotFoundError:
        return out
    if not stat.S_ISDIR(st.st_mode):
        raise OutputRefused(f"{out}: exists and is not a folder; give a new folder as --out")
    if not any(out.iterdir()):
        return out
    manifest = read_manifest(out)
    if manifest is None:
        raise OutputRefused(
            f"{out}: folder is not empty and rebound did not write it (no {MANIFEST_NAME}); "
            "--force never replaces such a folder: give a new --out or empty it yourself"
        )
    if not force:
        raise OutputRefused(f"{out}: holds an earlier rebound output (use --force to replace it, or a new --out)")
    if not isinstance(manifest.get("sha256"), dict):
        raise OutputRefused(
            f"{out}: was written by an older rebound, whose manifest records no file hashes, so --force cannot "
            "tell its files from others; delete the folder yourself or give a new --out"
        )
    extra = unknown_files(out, manifest)
    extra += [f for f in unverified_files(out, manifest) if f not in extra]
    if extra:
        shown = ", ".join(extra[:5]) + (" ..." if len(extra) > 5 else "")
        raise OutputRefused(
            f"{out}: holds files rebound did not write ({shown}); --force replaces only rebound's own "
            "files (regular files it wrote, unchanged since, reached without a symbolic link): move them "
            "out, or give a new --out"
        )
    locked = write_protected(out)
    if locked:
        raise OutputRefused(
            f"{out}: is write-protected ({', '.join(locked[:3])}), so --force could not delete the old report; "
            f"make it writable (chmod -R u+w {out}) or give a new --out"
        )
    return out


# ----------------------------------------------------------------------------------------------
# Moves that refuse to replace
# ----------------------------------------------------------------------------------------------


def _renameat2():
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn


_RENAMEAT2 = _renameat2()
_AT_FDCWD = -100
_RENAME_NOREPLACE = 1


def rename_noreplace(src: Path, dst: Path) -> None:
    """Rename the folder ``src`` to ``dst``, failing with ``FileExistsError`` if ``dst`` exists.

    Linux: one ``renameat2(RENAME_NOREPLACE)`` call.  Elsewhere (or on a file system without it) an
    atomic ``mkdir(dst)`` claims the name, then the rename replaces that empty folder of ours.
    """
    if _RENAMEAT2 is not None:
        rc = _RENAMEAT2(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), _RENAME_NOREPLACE)
        if rc == 0:
            return
        err = ctypes.get_errno()
        if err not in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
            raise OSError(err, os.strerror(err), str(dst))
    os.mkdir(dst)  # FileExistsError if another got there first: the claim is atomic
    try:
        os.replace(src, dst)  # replaces only the empty folder we just made
    except BaseException:
        _rmdir_quiet(dst)
        raise


def _rmdir_quiet(path: Path) -> None:
    try:
        os.rmdir(path)
    except OSError:
        pass


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (one we may not signal counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def owner_pid(name: str, tag: str) -> int | None:
    """Return the pid in a name ``….<tag>-<pid>-<random>``, or ``None``."""
    tail = name.rpartition(f".{tag}-")[2]
    pid = tail.partition("-")[0]
    return int(pid) if pid.isdigit() else None


def remove_stale(out: Path) -> list[Path]:
    """Remove temporary and trash folders of ``out`` left by runs whose process is dead (SIGKILL, power cut).

    Only folders with rebound's name pattern *and* its marker (temporary) or manifest (trash) are removed;
    a trash folder (an earlier report) is put back as ``out`` if ``out`` is missing.
    """
    removed = []
    parent = out.parent
    for tag, markers in ((_TMP_TAG, (TMP_MARKER, MANIFEST_NAME)), (_TRASH_TAG, (MANIFEST_NAME,))):
        for p in parent.glob(f".{out.name}.{tag}-*"):
            pid = owner_pid(p.name, tag)
            if pid is None or pid == os.getpid() or pid_alive(pid):
                continue
            if p.is_symlink() or not p.is_dir() or not any((p / m).is_file() for m in markers):
                continue
            if tag == _TRASH_TAG and not os.path.lexists(out):
                try:  # killed between moving the old report away and the new one in: put the old one back
                    rename_noreplace(p, out)
                    continue
                except OSError:
                    pass
            if tag == _TRASH_TAG:
                manifest = read_manifest(p)
                if manifest is not None:
                    _delete_listed(p, manifest)  # only rebound's own files, no link followed
                if os.path.lexists(p):
                    continue
            else:
                shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def _delete_listed(folder: Path, manifest: dict) -> None:
    """Delete the files a manifest lists that pass :func:`unverified_files`' checks, then the folders left empty.

    Every step is taken relative to an open descriptor of the folder above with ``O_NOFOLLOW``, so a
    symbolic link inside ``folder`` is never followed; anything else stays.
    """
    bad = set(unverified_files(folder, manifest))
    names = [r for r in manifest["files"] if r not in bad and not r.endswith("/")]
    try:
        root = os.open(folder, _OPEN_DIR)
    except OSError:
        return
    try:
        for rel in [*names, MANIFEST_NAME]:
            parts = rel.split("/")
            if rel != MANIFEST_NAME and not rebound_name(rel):
                continue
            fd = _open_parent(root, parts)
            if fd is None:
                continue
            try:
                st = os.stat(parts[-1], dir_fd=fd, follow_symlinks=False)
                if stat.S_ISREG(st.st_mode):
                    os.unlink(parts[-1], dir_fd=fd)
            except OSError:
                pass
            finally:
                os.close(fd)
        listed_dirs = [r for r in manifest["files"] if r.endswith("/") and r not in bad]
        for rel in sorted(listed_dirs, key=lambda r: -r.count("/")):
            parts = rel.rstrip("/").split("/")
            if not rebound_name(rel.rstrip("/") + "/x.md"):
                continue
            fd = _open_parent(root, parts)
            if fd is None:
                continue
            try:
                os.rmdir(parts[-1], dir_fd=fd)
            except OSError:
                pass
            finally:
                os.close(fd)
    finally:
        os.close(root)
    _rmdir_quiet(folder)


def _write_manifest(folder: Path, command: str) -> None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("reboundfit")
    except PackageNotFoundError:
        ver = "unknown"
    files = [f for f in _listed(folder) if f not in (TMP_MARKER, MANIFEST_NAME)]
    data = {
        "tool": MANIFEST_TOOL,
        "version": ver,
        "command": command,
        "written_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "files": files,
        "sha256": _file_hashes(folder, files),
        "note": "rebound --force replaces this folder only while it holds exactly these files, unchanged",
    }
    (folder / MANIFEST_NAME).write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


@contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT/SIGTERM/SIGHUP during the few renames of a commit, so a folder is never half-moved."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS_BLOCKED)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextmanager
def sigint_held() -> Iterator[None]:
    """Block SIGINT in this thread while an executor starts its threads and worker processes (they inherit it).

    So Ctrl-C reaches the main thread alone (which decides, and stops the workers), and a worker still
    importing prints no KeyboardInterrupt; a Ctrl-C in between is delivered when the mask is restored.
    """
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _commit(tmp: Path, out: Path, force: bool, shown: str, tries: int = 5) -> None:
    """Move ``tmp`` to ``out``: never replacing without ``force``, never mixing two runs."""
    for _ in range(tries):
        try:
            os.rmdir(out)  # an empty folder (made by the user) is ours to take; a non-empty one stays
        except OSError:
            pass
        try:
            rename_noreplace(tmp, out)
            return
        except FileExistsError:
            pass
        except OSError as exc:
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
        if not force:
            raise OutputRefused(
                f"{shown}: appeared while this run was working (another run?); it was left as it is "
                "(use --force to replace it, or a new --out)"
            )
        manifest = read_manifest(out)
        if manifest is None:
            raise OutputRefused(f"{shown}: was replaced during the run by a folder rebound did not write; left alone")
        trash = out.with_name(f".{out.name}.{_TRASH_TAG}-{os.getpid()}-{secrets.token_hex(4)}")
        try:
            rename_noreplace(out, trash)
        except FileNotFoundError:
            continue  # another forced run moved it away first: try again
        extra = unknown_files(trash, manifest)
        extra += [f for f in unverified_files(trash, manifest) if f not in extra]
        extra += write_protected(trash)
        if extra:
            try:
                rename_noreplace(trash, out)
            except OSError:
                pass
            raise OutputRefused(f"{shown}: files rebound did not write appeared during the run: {', '.join(extra[:5])}")
        try:
            rename_noreplace(tmp, out)
        except FileExistsError:
            _delete_listed(trash, manifest)
            continue  # another forced run got in between: last one wins, so go again
        _delete_listed(trash, manifest)
        return
    raise OutputRefused(f"{shown}: other runs kept replacing it; nothing of this run was written")


@contextmanager
def atomic_output_dir(
    path: str | Path, force: bool = False, *, inputs: Iterable[str | Path] = (), command: str = "rebound"
) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; on success it becomes ``path`` with a manifest.

    Parameters
    ----------
    path
        Final output folder.
    force
        Replace an earlier rebound output there (one with a manifest and no other files).
    inputs
        Input files of the run (an output folder that is or contains one is refused).
    command
        What wrote the folder, for the manifest (e.g. ``"fit"``).

    Raises
    ------
    OutputRefused
        If ``path`` is protected, foreign, or (without ``force``) taken, before or at the final move.
    """
    inputs = list(inputs)
    out = check_output_dir(path, force, inputs=inputs)
    out = out.parent.resolve() / out.name
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(out)
    tmp = out.with_name(f".{out.name}.{_TMP_TAG}-{os.getpid()}-{secrets.token_hex(4)}")
    os.mkdir(tmp)  # mode 0777 & ~umask, unlike mkdtemp's 0700
    try:
        (tmp / TMP_MARKER).write_text(f"{os.getpid()}\n", encoding="utf-8")
        yield tmp
        _write_manifest(tmp, command)
        (tmp / TMP_MARKER).unlink()
        with _signals_held():
            _commit(tmp, out, force, str(path))
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if exc.filename is None:  # a write's ENOSPC/EDQUOT/EFBIG names no file: name the output folder
            raise OSError(exc.errno, f"{exc.strerror or exc}; nothing was written", str(path)) from exc
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def finite_or_none(x: Any) -> float | None:
    """``float(x)`` if it is a finite number, else ``None`` (also for booleans and non-numbers)."""
    if x is None or isinstance(x, bool | np.bool_):
        return None
    try:
        y = float(x)
    except (TypeError, ValueError):
        return None
    return y if math.isfinite(y) else None


def json_safe(obj: Any) -> Any:
    """Recursively turn numpy scalars and arrays into Python values and non-finite floats into ``None``."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return finite_or_none(obj)
    if isinstance(obj, Diagnostic):
        return obj.to_dict()
    return obj
