"""The ``rebound`` Typer application.

Each command lives in a module exposing ``register(app)``.  :func:`main` imports only the module of
the command it runs (all of them for ``--help``, a typo or no command), and heavy libraries are
imported inside the commands, so a quick command or ``rebound --help`` loads little beyond typer.

``rebound completion SHELL``: print the shell-completion script (typer's) for bash, zsh, fish or PowerShell.
"""

from __future__ import annotations

import importlib
import os
import shlex
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import typer

from reboundfit.cli.common import set_global_verbosity, user_errors

#: Shells typer writes completion scripts for.
SHELLS: tuple[str, ...] = ("bash", "zsh", "fish", "powershell", "pwsh")


def register(app: typer.Typer) -> None:
    """Add the two small commands this module holds, ``completion`` and ``sample-data``, to ``app``."""
    app.command(
        "completion",
        epilog='Example (bash): rebound completion bash >> ~/.bashrc   (or: eval "$(rebound completion bash)")',
    )(completion_cmd)
    app.command("sample-data")(sample_data_cmd)


@user_errors
def completion_cmd(
    shell: str = typer.Argument(..., metavar="SHELL", help=f"One of {', '.join(SHELLS)}."),
) -> None:
    """Print the shell-completion script for SHELL (add it to the shell's startup file)."""
    from typer._completion_shared import get_completion_script

    from reboundfit.diagnostics import ReboundError

    name = shell.strip().lower()
    if name not in SHELLS:
        raise ReboundError(f"unknown shell '{shell}' (use one of {', '.join(SHELLS)})")
    typer.echo(get_completion_script(prog_name="rebound", complete_var="_REBOUND_COMPLETE", shell=name))


@user_errors
def sample_data_cmd(
    folder: Path = typer.Argument(..., metavar="DIR", help="Folder to write (created if absent)."),
    force: bool = typer.Option(
        False,
        "--force",
        help="Write into a non-empty DIR. Even then no file is replaced or deleted: "
        "each sample file must be absent or already identical.",
    ),
) -> None:
    """Write the bundled sample data (synthetic, see its README.md) into DIR.

    DIR gets README.md, synthetic_paper_campaign/ (drops.csv, critical_heights.csv,
    the scene that made them and simulation.json) and scenes/ (example scenes for
    rebound simulate). An existing non-empty DIR is refused unless --force.

    \b
    Example:
      rebound sample-data demo
      rebound fit demo/synthetic_paper_campaign/*.csv --out demo/report
    """  # noqa: D301 (Click's \b is the backspace character)
    from reboundfit.sample import CAMPAIGN, copy_sample_data

    result = copy_sample_data(folder, force=force)
    kept = f" ({len(result.unchanged)} already there, identical)" if result.unchanged else ""
    typer.echo(f"wrote {len(result.written)} files to {folder}{kept}")
    campaign, report = shlex.quote(str(folder / CAMPAIGN)), shlex.quote(str(folder / "report"))
    typer.echo(f"next: rebound fit {campaign}/*.csv --out {report}")


# Typer may vendor click; reach its exception classes through typer's public ones.
_ClickException: Any = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")
_UsageError = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")

app = typer.Typer(
    name="rebound",
    help="Reduce ball-rebound experiments on rubber (Barquins & Charmet energy-balance theory). "
    "SI inside; units are named on every flag and column.",
    epilog="Example: rebound sample-data demo && rebound fit demo/synthetic_paper_campaign/*.csv -o demo/report. "
    "Run 'rebound COMMAND --help' for a command's options.",
    no_args_is_help=False,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)

#: Command name -> module of ``reboundfit.cli`` whose ``register(app)`` adds it.
COMMANDS: dict[str, str] = {
    "predict": "predict",
    "catalog": "predict",
    "fit": "fit",
    "simulate": "simulate",
    "bench": "simulate",
    "plan": "plan",
    "next": "plan",
    "watch": "plan",
    "track": "track",
    "sample-data": "app",
    "completion": "app",
}
_REGISTERED: set[str] = set()
#: The environment variable through which a shell asks for completions (``rebound completion SHELL``).
COMPLETE_VAR = "_REBOUND_COMPLETE"


def register_commands(names: Iterable[str] | None = None) -> typer.Typer:
    """Add the commands ``names`` (default: all) to :data:`app` once each, and return it.

    Callers that use :data:`app` directly (``typer.testing.CliRunner``) call this first.
    """
    wanted = COMMANDS.keys() if names is None else names
    for module in dict.fromkeys(COMMANDS[n] for n in wanted if n in COMMANDS):
        if module not in _REGISTERED:
            importlib.import_module(f"reboundfit.cli.{module}").register(app)
            _REGISTERED.add(module)
    return app


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"rebound (reboundfit) {version('reboundfit')}")
        raise typer.Exit()


@app.callback(invoke_without_command=True)
def _root(
    ctx: typer.Context,
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
    quiet: bool = typer.Option(
        False, "-q", "--quiet", help="No progress and no summary chatter (errors and warnings still shown)."
    ),
    verbose: bool = typer.Option(False, "-v", "--verbose", help="More detail on stderr (e.g. stage timings)."),
) -> None:
    """Reduce ball-rebound experiments on rubber."""
    set_global_verbosity(quiet, verbose)
    if ctx.invoked_subcommand is None:  # a bare `rebound`: the usage and the command list, not an error
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


def command_of(argv: list[str]) -> str | None:
    """Return the command a command line names: its first argument that is not an option (``None``: none)."""
    for arg in argv:
        if arg == "--":
            return None
        if not arg.startswith("-"):
            return arg
    return None


def main(argv: list[str] | None = None) -> None:
    """Console entry point: one-line messages and exit 2 for usage errors; 128 + N after signal N."""
    from reboundfit.cli.common import (
        check_standard_streams,
        install_signal_handlers,
        os_error_message,
        restore_signal_handlers,
        restore_standard_streams,
        say_error,
    )
    from reboundfit.cli.console import safe_terminal_streams

    args = sys.argv[1:] if argv is None else list(argv)
    if os.environ.get(COMPLETE_VAR):  # the shell asks for completions: typer's classes answer
        from typer._completion_classes import completion_init

        completion_init()
    name = command_of(args)
    before = args[: args.index(name)] if name in COMMANDS else []
    register_commands([name] if name in COMMANDS and not {"--help", "-h"} & set(before) else None)
    safe_terminal_streams()
    check_standard_streams()  # a short or failed write to stdout/stderr is an error, not a cut output
    previous = install_signal_handlers()
    code = 2
    try:
        code = _run(args)
    finally:
        restore_signal_handlers(previous)  # main() called in-process (tests) leaves the caller's handlers
        try:
            restore_standard_streams()  # the last flush of stdout is checked too
        except OSError as exc:
            say_error(os_error_message(exc))
            code = code or 2
    sys.exit(code)


def _run(args: list[str]) -> int:
    from reboundfit.cli.common import Interrupted, say_error, stop_children

    try:
        rv = app(args=args, prog_name="rebound", standalone_mode=False)
    except Interrupted as exc:
        # The temporary folders went with the unwinding; stragglers among the children go now.
        stop_children()
        import signal

        say_error(f"stopped by {signal.Signals(exc.signum).name}")
        return 128 + exc.signum
    except typer.Exit as exc:
        return exc.exit_code
    except OSError as exc:  # a write outside the commands' own handling (--help into a full file)
        from reboundfit.cli.common import os_error_message, say_error

        say_error(os_error_message(exc))
        return 2
    except typer.Abort:
        say_error("aborted")
        return 1
    except _ClickException as exc:
        message = " ".join(exc.format_message().split())
        if isinstance(exc, _UsageError):
            ctx = getattr(exc, "ctx", None)
            path = ctx.command_path if ctx is not None and ctx.command_path else "rebound"
            message += f" (try `{path} --help`)"
        say_error(message)
        return exc.exit_code
    return rv if isinstance(rv, int) else 0
