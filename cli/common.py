"""Helpers shared by the commands: one-line errors, JSON and warnings output, atomic single files, verbosity.

Safe terminals live in :mod:`reboundfit.cli.console`, signals in :mod:`reboundfit.cli.common`, progress in
:mod:`reboundfit.cli.console`.

SIGINT, SIGTERM and SIGHUP end a run cleanly: temporary folders unwound, children stopped, 128 + N.
"""

from __future__ import annotations

import errno
import functools
import io
import os
import signal
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

import typer

# ----------------------------------------------------------------------------------------------
# Signals: SIGINT, SIGTERM and SIGHUP end the run cleanly
# ----------------------------------------------------------------------------------------------


class Interrupted(BaseException):  # like KeyboardInterrupt: not an error of the input
    """Raised in the main process by a stopping signal; unwinding removes the temporary folders."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: Signals that stop a run.
STOP_SIGNALS: tuple[int, ...] = tuple(getattr(signal, s) for s in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, s))
_OWNER: dict[str, int | None] = {"pid": None, "stopping": None}


def descendants(pid: int | None = None) -> list[int]:
    """Every living descendant of ``pid`` (default: this process), children first (Linux ``/proc``)."""
    root = os.getpid() if pid is None else pid
    parents: dict[int, list[int]] = {}
    try:
        entries = os.listdir("/proc")
    except OSError:
        return []
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as f:
                fields = f.read().rpartition(b")")[2].split()
        except OSError:
            continue
        if len(fields) > 1 and fields[1].isdigit():
            parents.setdefault(int(fields[1]), []).append(int(entry))
    out: list[int] = []
    todo = [root]
    while todo:
        kids = parents.get(todo.pop(0), [])
        out.extend(kids)
        todo.extend(kids)
    return out


def stop_children(grace: float = 1.0) -> None:
    """SIGTERM every descendant process, reap them, and SIGKILL those still there after ``grace`` seconds.

    The workers of a multiprocessing pool (``--jobs``) are stopped through their ``Process`` objects, so
    that the pool learns they are gone (reaped behind its back it would wait for them forever); its
    resource tracker is spared: it ends by itself with this process, after releasing the pool's semaphores.
    """
    import sys

    mp = sys.modules.get("multiprocessing")
    managed = mp.active_children() if mp is not None else []
    tracker = getattr(
        getattr(sys.modules.get("multiprocessing.resource_tracker"), "_resource_tracker", None), "_pid", None
    )
    for proc in managed:
        proc.terminate()
    spared = {tracker, *(proc.pid for proc in managed)}
    kids = [p for p in descendants() if p not in spared]
    for sig in (signal.SIGTERM, getattr(signal, "SIGKILL", signal.SIGTERM)):
        for pid in kids:
            try:
                os.kill(pid, sig)
            except OSError:
                pass
        deadline = time.monotonic() + grace
        while kids and time.monotonic() < deadline:
            kids = [p for p in kids if _still_there(p)]
            if kids:
                time.sleep(0.01)
        if not kids:
            break
    for proc in managed:
        proc.join(grace)
        if proc.is_alive():
            proc.kill()
            proc.join()


def _still_there(pid: int) -> bool:
    try:
        done, _status = os.waitpid(pid, os.WNOHANG)
        if done:
            return False
    except ChildProcessError:
        pass  # not our child (a grandchild): ask the kernel whether it lives
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rpartition(b")")[2].split()[0] != b"Z"
    except OSError:
        return False


def _on_signal(signum: int, _frame: Any) -> None:
    if os.getpid() != _OWNER["pid"]:
        os._exit(128 + signum)  # a forked worker: stop now, the main process cleans up
    if _OWNER["stopping"] is not None:
        return  # already unwinding: a second signal must not interrupt the cleanup
    _OWNER["stopping"] = signum
    stop_children(grace=0.5)
    raise Interrupted(signum)


def install_signal_handlers() -> dict[int, Any]:
    """Make SIGINT/SIGTERM/SIGHUP raise :class:`Interrupted` in this (the main) process.

    A signal the caller set to be ignored (``nohup``, a background job's SIGINT) stays ignored.
    Returns the previous handlers, for :func:`restore_signal_handlers`.
    """
    _OWNER["pid"], _OWNER["stopping"] = os.getpid(), None
    previous: dict[int, Any] = {}
    for sig in STOP_SIGNALS:
        try:
            old = signal.getsignal(sig)
            if old is signal.SIG_IGN:
                continue
            signal.signal(sig, _on_signal)
            previous[sig] = old
        except (ValueError, OSError):  # not the main thread: leave the defaults
            pass
    return previous


def restore_signal_handlers(previous: dict[int, Any]) -> None:
    """Put back the handlers :func:`install_signal_handlers` replaced."""
    for sig, handler in previous.items():
        try:
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        except (ValueError, OSError, TypeError):
            pass


# ----------------------------------------------------------------------------------------------
# Checked standard streams: a short or failed write is an error, never a silent truncation
# ----------------------------------------------------------------------------------------------


class OutputFailed(OSError):
    """A write to stdout or stderr did not go through whole (full disk, quota, file-size limit, closed pipe)."""


def stream_target(fd: int, name: str) -> str:
    """``stdout`` with what it is connected to (``stdout (/tmp/out.json)``), for messages."""
    try:
        where = os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        return name
    return f"{name} ({where})"


class CheckedRaw(io.RawIOBase):
    """A raw file descriptor whose :meth:`write` writes every byte or raises :class:`OutputFailed`.

    Python's buffered streams return a short count when the system writes fewer bytes (a file-size
    limit, a full file system) and ``typer.echo`` ignores it; this layer loops over ``os.write`` and
    turns a failure or a zero-byte write into an error that names the target.
    """

    def __init__(self, fd: int, name: str) -> None:
        super().__init__()
        self._fd, self._name = fd, name
        self.failed = False  # after one reported failure the rest is dropped: one error, once

    def writable(self) -> bool:
        """Return True: the stream is for writing."""
        return True

    def fileno(self) -> int:
        """Return the wrapped file descriptor."""
        return self._fd

    def isatty(self) -> bool:
        """Return whether the descriptor is a terminal."""
        return os.isatty(self._fd)

    def close(self) -> None:
        """Close the wrapper, not the descriptor (it belongs to the process)."""
        super().close()

    def write(self, b: Any) -> int:
        """Write all of ``b``; report a failed or short write once, naming the stream."""
        view = memoryview(b).cast("B")
        if self.failed:
            return len(view)
        done = 0
        while done < len(view):
            try:
                n = os.write(self._fd, view[done:])
            except InterruptedError:
                continue
            except OSError as exc:
                self.failed = True
                target = stream_target(self._fd, self._name)
                raise OutputFailed(exc.errno, f"{exc.strerror}; the output is incomplete", target) from None
            if n <= 0:
                self.failed = True
                target = stream_target(self._fd, self._name)
                raise OutputFailed(errno.ENOSPC, "nothing written; the output is incomplete", target)
            done += n
        return done


_ORIGINAL_STREAMS: list[tuple[str, Any]] = []


def check_standard_streams() -> None:
    """Replace ``sys.stdout``/``sys.stderr`` (the process's own, not a test's capture) by checked writers.

    Encoding, error handler and line buffering are kept; :func:`restore_standard_streams` flushes
    (raising :class:`OutputFailed` if that fails) and puts the originals back.
    """
    import sys

    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is None or stream is not getattr(sys, f"__{name}__"):
            continue  # captured (pytest, CliRunner) or absent: leave it
        try:
            fd = stream.fileno()
            stream.flush()
        except (OSError, ValueError, AttributeError):
            continue
        wrapped = io.TextIOWrapper(
            io.BufferedWriter(CheckedRaw(fd, name), buffer_size=1 << 16),
            encoding=stream.encoding,
            errors=stream.errors,
            line_buffering=name == "stderr" or bool(getattr(stream, "line_buffering", False)),
        )
        _ORIGINAL_STREAMS.append((name, stream))
        setattr(sys, name, wrapped)


def restore_standard_streams() -> None:
    """Flush the checked streams and put the originals back; a failed flush of stdout raises :class:`OutputFailed`."""
    import sys

    failure: OSError | None = None
    while _ORIGINAL_STREAMS:
        name, original = _ORIGINAL_STREAMS.pop()
        wrapped = getattr(sys, name)
        try:
            wrapped.flush()
        except OSError as exc:
            failure = failure or exc
        setattr(sys, name, original)
        try:
            wrapped.detach()  # leave the descriptor open for the interpreter's own streams
        except (OSError, ValueError):
            pass
    if failure is not None:
        raise failure


def say_error(message: str) -> None:
    """``error: message`` on stderr, on one line; a stderr that cannot be written is let go (the exit code speaks)."""
    try:
        typer.echo(f"error: {' '.join(str(message).split())}", err=True)
    except OSError:
        pass


def os_error_message(exc: OSError) -> str:
    """``target: reason`` of an OSError (the file it names, if any)."""
    where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
    return f"{where}{exc.strerror or exc}"


F = TypeVar("F", bound=Callable[..., Any])

#: Exit code for bad input (as click uses for usage errors).
EXIT_BAD_INPUT = 2


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``error: message`` on one line to stderr and return the Exit to raise."""
    say_error(message)
    return typer.Exit(code)


def user_errors(func: F) -> F:
    """Turn library errors (ReboundError, OSError) into a one-line message and exit 2."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from reboundfit.diagnostics import ReboundError

        try:
            return func(*args, **kwargs)
        except ReboundError as exc:
            raise fail(str(exc)) from None
        except OSError as exc:
            raise fail(os_error_message(exc)) from None

    return wrapper  # type: ignore[return-value]


def print_json(obj: Any) -> None:
    """Print ``obj`` as JSON on stdout (no NaN: non-finite floats become null)."""
    import json

    from reboundfit.outputs import json_safe

    typer.echo(json.dumps(json_safe(obj), indent=2, ensure_ascii=False))


def print_warnings(warnings: Iterable[Any], codes: Iterable[str] | None = None) -> None:
    """Print ``warning: ...`` lines on stderr, one per warning (``str(w)``), only the given codes if any."""
    wanted = None if codes is None else set(codes)
    for w in warnings:
        if wanted is None or getattr(w, "code", None) in wanted:
            typer.echo(f"warning: {' '.join(str(w).split())}", err=True)


def refuse_overwrite(path: Path, force: bool) -> None:
    """Refuse to replace an existing file unless ``force``, and anything that is not a regular file."""
    from reboundfit.diagnostics import ReboundError

    if os.path.lexists(path):
        if path.is_dir() or (path.exists() and not path.is_file()):
            raise ReboundError(f"{path}: exists and is not a regular file; give a new file name")
        if not force:
            raise ReboundError(f"{path}: file exists (use --force to replace it)")


def check_plot_format(path: Path) -> None:
    """Refuse a ``--plot`` file whose extension matplotlib cannot write (imports matplotlib's canvas base)."""
    from reboundfit.diagnostics import ReboundError

    suffix = path.suffix.lower().lstrip(".")
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    if suffix not in formats:
        shown = ", ".join(f".{f}" for f in sorted(formats))
        what = f"extension '.{suffix}'" if suffix else "no extension"
        raise ReboundError(f"--plot {path}: {what} is not a figure format matplotlib writes (use one of {shown})")


def write_atomic(path: Path, writer: Callable[[Path], Any], *, force: bool = False) -> None:
    """Call ``writer(tmp)`` on a temporary file beside ``path``, then move it into place.

    Without ``force`` the move refuses to replace a file that appeared meanwhile (a hard link is
    atomic and fails if the name exists); the file's mode follows the umask.
    """
    import secrets

    from reboundfit.diagnostics import ReboundError
    from reboundfit.outputs import owner_pid, pid_alive

    path.parent.mkdir(parents=True, exist_ok=True)
    for stale in path.parent.glob(f".{path.stem}.rebound-tmp-*{path.suffix}"):  # left by a SIGKILL
        pid = owner_pid(stale.stem if not path.suffix else stale.name[: -len(path.suffix)], "rebound-tmp")
        if pid is not None and pid != os.getpid() and not pid_alive(pid) and stale.is_file():
            stale.unlink(missing_ok=True)
    tmp = path.with_name(f".{path.stem}.rebound-tmp-{os.getpid()}-{secrets.token_hex(4)}{path.suffix}")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies
        os.close(fd)
        writer(tmp)
        if force:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)
            except FileExistsError:
                raise ReboundError(f"{path}: file appeared during the run; left as it is (use --force)") from None
    finally:
        tmp.unlink(missing_ok=True)


# ----------------------------------------------------------------------------------------------
# Verbosity and progress
# ----------------------------------------------------------------------------------------------

#: ``-q/--quiet`` and ``-v/--verbose`` of a command (the same flags also work before the command).
QUIET_OPTION = typer.Option(
    False, "-q", "--quiet", help="No progress and no summary chatter (errors and warnings still shown)."
)
VERBOSE_OPTION = typer.Option(False, "-v", "--verbose", help="More detail on stderr (e.g. stage timings).")

#: ``--style`` of the commands that draw (fit, predict, simulate, plan, bench, track): only the CLI applies a style.
STYLE_OPTION = typer.Option(
    "house",
    "--style",
    help="Figure style: house (default), paper (journal: 85/175 mm wide, 8 pt, colour-blind-safe palette, "
    "fonts embedded in PDF, SVG text as paths), none (matplotlib's own rcParams) or a .mplstyle file.",
)

_GLOBAL_VERBOSITY = {"quiet": False, "verbose": False}


def set_global_verbosity(quiet: bool, verbose: bool) -> None:
    """Record ``rebound -q``/``-v`` given before the command (the root callback runs on every call)."""
    _GLOBAL_VERBOSITY["quiet"], _GLOBAL_VERBOSITY["verbose"] = bool(quiet), bool(verbose)


def verbosity(quiet: bool = False, verbose: bool = False) -> int:
    """-1 (quiet), 0 or 1 (verbose) from a command's flags and the global ones; both is a usage error."""
    from reboundfit.diagnostics import ReboundError

    q = quiet or _GLOBAL_VERBOSITY["quiet"]
    v = verbose or _GLOBAL_VERBOSITY["verbose"]
    if q and v:
        raise ReboundError("give -q/--quiet or -v/--verbose, not both")
    return -1 if q else (1 if v else 0)
