"""``rebound track``: a video track of a bouncing ball into a bounce-sequence file."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import typer

from reboundfit.cli.common import (
    QUIET_OPTION,
    STYLE_OPTION,
    VERBOSE_OPTION,
    print_json,
    print_warnings,
    refuse_overwrite,
    user_errors,
    verbosity,
    write_atomic,
)


def register(app: typer.Typer) -> None:
    """Add ``track`` to ``app``."""
    app.command(
        "track",
        epilog="\b\nExamples:\n  rebound track track.csv --fps 240 --indenter ball3 --surface clean --out seq.csv\n"
        "  rebound track track.csv --fps 240 --mm-per-px 0.2 --indenter ball3 --surface talc --out seq.csv "
        "--png track.png",
    )(track_cmd)


def _indenter(name: str | None, diameter_mm: float | None, mass_g: float | None):
    """Resolve the indenter: a Table I name, or a diameter and mass (with an optional name)."""
    from reboundfit import catalog
    from reboundfit.diagnostics import ReboundError

    sizes = (diameter_mm, mass_g)
    if name is None and sizes == (None, None):
        raise ReboundError("give --indenter NAME (Table I), or --diameter-mm D --mass-g M")
    if None in sizes and sizes != (None, None):
        raise ReboundError("a custom indenter needs both --diameter-mm and --mass-g")
    entry = catalog.lookup(name) if name is not None else None
    if diameter_mm is None:
        if entry is None:
            raise ReboundError(
                f"--indenter '{name}' is not in Table I (see rebound catalog): give --diameter-mm and --mass-g"
            )
        return entry
    if entry is not None:
        raise ReboundError(f"--indenter '{name}' is a Table I name: leave --diameter-mm and --mass-g out")
    found = catalog.resolve_indenter(diameter_mm=diameter_mm, mass_g=mass_g)
    return found if name is None else catalog.Indenter(name.strip(), found.diameter, found.mass)


@user_errors
def track_cmd(
    track_file: Path = typer.Argument(..., metavar="TRACK.csv", help="Columns t_s (or frame) and y_px (or y_mm)."),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Bounce-sequence CSV to write (refused if it exists, unless --force)."
    ),
    fps: float | None = typer.Option(
        None, "--fps", help="Frame rate [frames/s]: needed with a frame column; with t_s it must agree."
    ),
    mm_per_px: float | None = typer.Option(
        None, "--mm-per-px", help="Image scale [mm/px] (default: from gravity, the flights' curvature)."
    ),
    indenter: str | None = typer.Option(
        None, "--indenter", help="Table I name (ball1-6, projectile1-4), or a name for --diameter-mm/--mass-g."
    ),
    diameter_mm: float | None = typer.Option(
        None, "--diameter-mm", help="Custom indenter: diameter of curvature [mm]."
    ),
    mass_g: float | None = typer.Option(None, "--mass-g", help="Custom indenter: mass [g]."),
    surface: str = typer.Option(..., "--surface", help="clean or talc."),
    release: int = typer.Option(1, "--release", help="Release number written on every row."),
    y_down: bool | None = typer.Option(
        None,
        "--y-down/--y-up",
        help="Image y grows down/up (default: both are fitted and the one that fits is kept, and said so).",
    ),
    guard: int = typer.Option(
        1, "--guard-frames", help="Frames left out on each side of an impact's lowest frame (contact, blur)."
    ),
    png: Path | None = typer.Option(None, "--png", help="Write the track with its fitted flights to this PNG file."),
    svg: Path | None = typer.Option(None, "--svg", help="Write the track with its fitted flights to this SVG file."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as one JSON object (SI units)."),
    force: bool = typer.Option(False, "--force", help="Replace existing --out, --png or --svg files."),
    style: str = STYLE_OPTION,
    quiet: bool = QUIET_OPTION,
    verbose: bool = VERBOSE_OPTION,
) -> None:
    """Reduce a video track (several bounces of one release) to a bounce-sequence file of apex heights.

    Each flight is fitted as a parabola (all of them at once, one curvature, meeting at the impacts on
    the rest level); the apexes are heights above the rest level (the ball's centre at contact), i.e.
    drop heights of the ball's bottom, with their standard errors. Without --mm-per-px the scale comes
    from gravity.
    """
    from reboundfit.campaign.track import analyze_track, read_track, sequence_text
    from reboundfit.diagnostics import ReboundError

    level = verbosity(quiet, verbose)
    for name, value in (("--fps", fps), ("--mm-per-px", mm_per_px)):
        if value is not None and not value > 0:
            raise ReboundError(f"{name} must be > 0, got {value:g}")
    figures = [(p, ext) for p, ext in ((png, ".png"), (svg, ".svg")) if p is not None]
    for path, ext in figures:
        if path.suffix.lower() != ext:
            raise ReboundError(f"--{ext[1:]} {path}: the file name must end in {ext}")
    for path in [out, *(p for p, _ in figures)]:
        if path.exists() and track_file.exists() and path.samefile(track_file):
            raise ReboundError(f"{path}: is the track file itself; give another output name")
        refuse_overwrite(path, force)
    if figures:
        from reboundfit.report.figures.context import resolve_style

        resolve_style(style)
    ind = _indenter(indenter, diameter_mm, mass_g)
    surface = surface.strip().lower()
    if surface not in ("clean", "talc"):
        raise ReboundError(f"--surface must be clean or talc, got '{surface}'")
    track = read_track(str(track_file), fps=fps)
    result = analyze_track(track, scale=None if mm_per_px is None else mm_per_px * 1e-3, y_down=y_down, guard=guard)
    text = sequence_text(result, ind, surface, release)
    write_atomic(out, lambda tmp: tmp.write_text(text, encoding="utf-8"), force=force)
    for path, _ in figures:
        from reboundfit.report.figures.context import save_figure, use_style
        from reboundfit.report.figures.simulation import track_figure

        with use_style(style):
            fig = track_figure(result, f"{track_file.name}: {ind.name} on {surface}, release {release}")
            write_atomic(path, partial(save_figure, fig), force=force)
    print_warnings(result.log)
    if json_out:
        print_json({**result.to_dict(), "out": str(out), "figures": [str(p) for p, _ in figures]})
        return
    if level >= 0:
        typer.echo(format_summary(result, out))


def format_summary(result, out: Path) -> str:
    """Format the printed summary: scale, orientation, impacts, apexes, rest."""
    import textwrap

    r = result
    if r.scale_source == "gravity":
        scale = f"scale {r.scale * 1e3:.5g} ± {r.scale_sd * 1e3:.2g} mm/px from gravity (the flights' curvature is g)"
    else:
        given = "given" if r.scale_source == "given" else "the file's mm"
        check = f"gravity check g = {r.gravity:.4g} ± {r.gravity_sd:.2g} m/s² (9.80665 expected)"
        scale = f"scale {r.scale * 1e3:.5g} mm/{r.track.unit} ({given}); {check}"
    lines = [
        f"track      {r.track.source}: {len(r.track.time)} frames, noise {r.noise:.3g} {r.track.unit}",
        f"           {r.notes[0]}",
        f"           {scale}",
        *textwrap.wrap(r.systematic_note(), 100, initial_indent=" " * 11, subsequent_indent=" " * 11),
        f"impacts    {len(r.impact_times)} at t = {', '.join(f'{x:.4g}' for x in r.impact_times)} s "
        f"({r.guard} frame(s) left out each side of each impact's lowest frame)",
        f"{'bounce':>6} {'apex [mm]':>12} {'± [mm]':>9} {'t [s]':>8}",
    ]
    for k, (h, sd, t) in enumerate(zip(r.apex_height, r.apex_height_sd, r.apex_time, strict=True)):
        lines.append(f"{k:>6} {h * 1e3:12.5g} {sd * 1e3:9.2g} {t:8.4g}")
    if r.stuck:
        lines.append(
            f"{len(r.apex_height):>6} {'0':>12}   stuck: the track rests at the floor level, no flight higher than "
            f"{r.detection_limit * 1e3:.2g} mm (the detection limit)"
        )
    lines += [f"note       {n}" for n in r.notes[1:]]
    lines.append(f"wrote {out}")
    return "\n".join(lines)
