"""Reading input files so that every input ends cleanly: regular files only, bounded size, UTF-8.

One helper, :func:`read_input_text`, reads the campaign CSVs, the parameter JSON and the scene TOML.
A FIFO would block ``open`` forever and ``/dev/zero`` would fill the memory, so the path is checked
with ``os.stat`` first, opened with ``O_NONBLOCK`` (a FIFO swapped in between cannot hang it) and read
at most ``limit + 1`` bytes.  Every refusal is an :class:`~reboundfit.diagnostics.InputError` naming the path.
"""

from __future__ import annotations

import errno
import os
import stat
import sys
from pathlib import Path

from reboundfit.diagnostics import InputError

#: Size limits [bytes] by kind of input: far above any real campaign, far below the memory.
CSV_LIMIT: int = 256 * 1024 * 1024
JSON_LIMIT: int = 32 * 1024 * 1024
SCENE_LIMIT: int = 4 * 1024 * 1024

#: Memory a campaign takes per byte of its CSV, and the process's own start [bytes]: measured with
#: ``benchmarks/big_campaign.py`` (1,000,000 drops, a 30 MB CSV: ``rebound fit --no-plots`` peaks at
#: 655 MiB, ~150 MiB of it the imports), rounded up.
CSV_MEMORY_FACTOR: int = 20
BASE_MEMORY: int = 256 * 1024 * 1024

#: The path that means standard input, and the name messages give it.
STDIN_PATH: str = "-"
STDIN_NAME: str = "<stdin>"

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str | None:
    for test, name in _KINDS:
        if test(mode):
            return name
    return None if stat.S_ISREG(mode) else "not a regular file"


def _size(n: int) -> str:
    for unit, f in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= f:
            return f"{n / f:.3g} {unit}"
    return f"{n} bytes"


def available_memory() -> int | None:
    """Bytes this process may still allocate: the smaller of ``MemAvailable`` and the address-space limit.

    ``None`` when neither is known (not Linux, no limit).
    """
    found: list[int] = []
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    try:
        import resource

        for lim in (resource.RLIMIT_AS, getattr(resource, "RLIMIT_DATA", resource.RLIMIT_AS)):
            soft = resource.getrlimit(lim)[0]
            if soft != resource.RLIM_INFINITY and soft > 0:
                used = 0
                try:
                    with open("/proc/self/statm", encoding="ascii") as f:
                        used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
                except (OSError, ValueError, IndexError):
                    pass
                found.append(max(0, soft - used))
    except (ImportError, OSError, ValueError):
        pass
    return min(found) if found else None


def check_memory(size: int, *, what: str, shown: str, factor: int) -> None:
    """Refuse a file whose reading would need more memory than there is, before reading it.

    ``factor`` is the memory taken per byte of the file (:data:`CSV_MEMORY_FACTOR` for a campaign).

    Raises
    ------
    InputError
        Naming the file, its size, the memory it needs and the memory available, and what to do.
    """
    need = factor * size + BASE_MEMORY
    free = available_memory()
    if free is not None and need > free:
        raise InputError(
            f"is {_size(size)}; reading it as a {what} needs about {_size(need)} of memory ({factor} bytes a byte), "
            f"and {_size(free)} is available: split the file, or run where there is more memory (or a higher "
            "ulimit -v)",
            file=shown,
        )


def read_input_bytes(path: str | Path, *, what: str, limit: int, memory_factor: int | None = None) -> bytes:
    """Return the bytes of the regular file ``path``, refusing anything else quickly.

    Parameters
    ----------
    path
        The file, as the user gave it (shown in messages).
    what
        What the file should be, for messages (``"CSV file"``, ``"scene file"``).
    limit
        Largest accepted size [bytes].
    memory_factor
        Memory the file takes once parsed, per byte: a file that would not fit in the memory available
        (:func:`check_memory`) is refused before it is read.  ``None``: not checked.

    Raises
    ------
    InputError
        Missing, a folder, FIFO, device or socket, a symbolic-link loop, unreadable, over ``limit``, or
        too big for the memory.
    """
    if str(path) == STDIN_PATH:
        return _read_stdin(what=what, limit=limit)
    shown = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError("no such file", file=shown) from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError("symbolic link loop", file=shown) from None
        raise InputError(f"cannot read ({exc.strerror or exc.__class__.__name__})", file=shown) from None
    kind = _kind(st.st_mode)
    if kind is not None:
        raise InputError(f"is {kind}, not a {what}", file=shown)
    if st.st_size > limit:
        raise InputError(f"is {_size(st.st_size)}, over the {_size(limit)} limit for a {what}", file=shown)
    if memory_factor is not None:
        check_memory(st.st_size, what=what, shown=shown, factor=memory_factor)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror or exc.__class__.__name__})", file=shown) from None
    try:
        kind = _kind(os.fstat(fd).st_mode)  # swapped for a FIFO between stat and open?
        if kind is not None:
            raise InputError(f"is {kind}, not a {what}", file=shown)
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise InputError(f"is over the {_size(limit)} limit for a {what}", file=shown)
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror or exc.__class__.__name__})", file=shown) from None
    finally:
        os.close(fd)
    return b"".join(chunks)


def _read_stdin(*, what: str, limit: int) -> bytes:
    """At most ``limit`` bytes of standard input (``-`` as a path), refusing more."""
    stream = getattr(sys.stdin, "buffer", None)
    if stream is None:
        raise InputError("cannot read standard input", file=STDIN_NAME)
    chunks: list[bytes] = []
    total = 0
    try:
        while True:
            chunk = stream.read(min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise InputError(f"is over the {_size(limit)} limit for a {what}", file=STDIN_NAME)
    except OSError as exc:
        raise InputError(f"cannot read ({exc.strerror or exc.__class__.__name__})", file=STDIN_NAME) from None
    return b"".join(chunks)


def read_input_text(path: str | Path, *, what: str, limit: int, memory_factor: int | None = None) -> str:
    """:func:`read_input_bytes` decoded as UTF-8 (a byte-order mark is dropped).

    Raises
    ------
    InputError
        As :func:`read_input_bytes`, or if the bytes are not UTF-8 (the offset is named).
    """
    raw = read_input_bytes(path, what=what, limit=limit, memory_factor=memory_factor)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"is not UTF-8 text (undecodable byte at offset {exc.start}); binary data, or save it as UTF-8",
            file=STDIN_NAME if str(path) == STDIN_PATH else str(path),
        ) from None
