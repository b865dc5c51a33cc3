"""Video tracks of a bouncing ball: flights, impacts, apexes and the length scale from gravity.

A track is the ball's vertical image coordinate frame by frame (``t_s`` or ``frame``, and ``y_px`` or
``y_mm``), as Tracker or a spreadsheet exports it, for one release: the fall, several bounces, and
perhaps the ball at rest on the rubber at the end.

The model fitted to the whole track at once (nonlinear least squares, one noise level for all frames):
every flight is a parabola of one common curvature ``q`` (``h = F + q (t − a)(t − b)`` in the track's
units, height up), consecutive flights meet at the impact times ``τ_k`` on one level ``F``, and the ball
at rest sits at ``F`` too.  ``F`` is the rest level: the ball's centre at contact, so the apex of a
flight above ``F`` is the height of the ball's bottom above the rubber at the apex, i.e. the drop height
of the next impact.  The frames within ``guard`` frames of an impact are left out (contact and motion
blur).  Apex heights: ``H = −q (b − a)²/4`` in the track's units; with the scale from gravity
(``s = −g/(2q)``) this is ``H = g T²/8`` with ``T = b − a`` the flight time, which needs no scale.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np

from reboundfit.catalog import Indenter
from reboundfit.diagnostics import DiagnosticLog, InputError, ReboundError
from reboundfit.inputs import CSV_LIMIT, read_input_text
from reboundfit.units import STANDARD_GRAVITY

#: Time columns (seconds, or frame numbers that need ``fps``) and height columns (pixels or millimetres).
TIME_COLUMNS = ("t_s", "frame")
Y_COLUMNS = {"y_px": None, "y_mm": 1e-3}
#: Frames left out on each side of an impact's lowest frame (that frame is left out too): contact and blur.
GUARD_FRAMES = 1
#: Frames a flight needs (after the guards) to be fitted.
MIN_FLIGHT_FRAMES = 4
#: Frames of a rest at the end of the track (the ball lying on the rubber) before it counts as rest.
REST_MIN_FRAMES = 5
#: A rest frame lies within this many noise σ of the rest level.
REST_SIGMAS = 4.0
#: An impact is a local minimum that the track rises above by at least this many noise σ on both sides.
PROMINENCE_SIGMAS = 10.0
#: The gravity check warns when the measured g differs from standard gravity by more than this and 3σ.
GRAVITY_TOLERANCE = 0.05
#: The flights' curvatures disagree (``track_flights_inconsistent``) below this p-value.
CURVATURE_P = 1e-3
#: How far the local g may lie from standard gravity (9.78 at the equator to 9.83 m/s² at the poles).
LOCAL_GRAVITY_REL = 0.003
#: ``--fps`` and a ``t_s`` column must agree this well (relative, on the median frame interval).
FPS_TOLERANCE = 0.01


@dataclass(frozen=True)
class Track:
    """A read track: times [s] and the vertical coordinate as read (``unit`` px or mm).

    Attributes
    ----------
    time
        Frame times [s], increasing.
    y
        Vertical image coordinate, in ``unit`` (sign as the file has it).
    unit
        ``"px"`` or ``"mm"``.
    rows
        1-based data rows of the file (for messages).
    source
        The file as the user named it.
    """

    time: np.ndarray
    y: np.ndarray
    unit: str
    rows: np.ndarray
    source: str


def _number(text: str, path: str, row: int, column: str, decimal_comma: bool) -> float:
    """Read one finite number from a cell, else raise an :class:`InputError` naming the cell."""
    s = text.strip()
    if decimal_comma:
        s = s.replace(",", ".")
    try:
        x = float(s)
    except ValueError:
        what = "empty cell" if not s else f"not a number: {text.strip()!r}"
        raise InputError(what, file=path, row=row, column=column) from None
    if not math.isfinite(x):
        raise InputError(f"not a finite number: {text.strip()!r}", file=path, row=row, column=column)
    return x


def _header(line: str, path: str) -> tuple[str, str, str, int, int]:
    """Find the delimiter, the time and height columns and their indices in the header line."""
    counts = {d: line.count(d) for d in (",", ";", "\t")}
    delimiter = max(counts, key=lambda d: counts[d]) if any(counts.values()) else ","
    names = [c.strip().lower() for c in next(csv.reader([line], delimiter=delimiter))]
    times = [c for c in TIME_COLUMNS if c in names]
    ys = [c for c in Y_COLUMNS if c in names]
    if not times or not ys:
        missing = "a time column (t_s or frame)" if not times else "a height column (y_px or y_mm)"
        raise InputError(f"the header has no {missing}; it has {', '.join(names)}", file=path)
    if len(ys) > 1:
        raise InputError("give one height column, y_px or y_mm, not both", file=path)
    tcol = times[0]  # t_s before frame
    return delimiter, tcol, ys[0], names.index(tcol), names.index(ys[0])


def read_track(path: str, *, fps: float | None = None, shown: str | None = None) -> Track:
    """Read a track CSV (``t_s`` or ``frame``, and ``y_px`` or ``y_mm``; other columns are ignored).

    Parameters
    ----------
    path
        The file.
    fps
        Frame rate [1/s]: required with a ``frame`` column; with ``t_s`` it must agree with the times.
    shown
        The file's name in messages (default ``path``).

    Raises
    ------
    InputError
        Naming file, row and column: a missing column, a cell that is not a finite number, times that
        do not increase, ``fps`` missing or disagreeing, too few frames.
    """
    shown = str(path) if shown is None else shown
    text = read_input_text(path, what="track CSV file", limit=CSV_LIMIT)
    lines = [(i, ln) for i, ln in enumerate(text.lstrip("\ufeff").splitlines()) if ln.strip() and ln[:1] != "#"]
    if not lines:
        raise InputError("file is empty", file=shown)
    delimiter, tcol, ycol, ti, yi = _header(lines[0][1], shown)
    times, ys, rows = [], [], []
    for row, (_, line) in enumerate(lines[1:], start=1):
        cells = next(csv.reader([line], delimiter=delimiter))
        if len(cells) <= max(ti, yi):
            raise InputError(f"{len(cells)} fields, the header has more", file=shown, row=row)
        times.append(_number(cells[ti], shown, row, tcol, delimiter == ";"))
        ys.append(_number(cells[yi], shown, row, ycol, delimiter == ";"))
        rows.append(row)
    t = np.asarray(times, dtype=float)
    if tcol == "frame":
        if fps is None:
            raise InputError("a frame column needs the frame rate: give --fps", file=shown, column="frame")
        t = t / fps
    step = np.diff(t)
    if np.any(step <= 0):
        k = int(np.argmax(step <= 0)) + 1
        raise InputError(
            f"time does not increase ({times[k - 1]:g} then {times[k]:g})", file=shown, row=k + 1, column=tcol
        )
    if len(t) < 2 * MIN_FLIGHT_FRAMES + 2 * GUARD_FRAMES + 1:
        raise InputError(f"{len(t)} frames are too few for a flight and an impact", file=shown)
    if tcol == "t_s" and fps is not None:
        measured = 1.0 / float(np.median(step))
        if abs(measured * (1.0 / fps) - 1.0) > FPS_TOLERANCE:
            raise InputError(
                f"--fps {fps:g} disagrees with the times, whose median frame interval is {1 / measured:.6g} s "
                f"({measured:.6g} frames/s); leave --fps out with a t_s column",
                file=shown,
                column="t_s",
            )
    return Track(t, np.asarray(ys, dtype=float), ycol[2:], np.asarray(rows), shown)


@dataclass
class TrackResult:
    """What a track gives: the fitted flights, impacts, apexes [m] and the scale.

    Attributes
    ----------
    track
        The track read.
    y_down
        Whether image y grows downward; ``orientation`` says how that was decided.
    scale, scale_sd
        Metres per track unit and its standard error (``None`` when given: its error is not known).
    scale_source
        ``"given"`` (``--mm-per-px``), ``"y_mm"`` (the file's unit) or ``"gravity"`` (``s = −g/(2q)``).
    gravity, gravity_sd
        The g the flights measure with a given scale [m s^-2] (``None`` with the scale from gravity).
    params, cov, names
        The fitted parameters (``F``, ``q``, the impact times ``tau``, the free roots of the first and a
        truncated last flight), their covariance and names, in track units and seconds.
    flights
        Per flight ``(i_a, i_b)``: the indices in ``params`` of its two roots (start, end time [s]).
    frames
        Per flight, the indices of the frames fitted; ``rest`` those of the rest; ``excluded`` the rest.
    apex_height, apex_height_sd, apex_time
        Per flight (bounce 0 = release), the apex above the rest level [m], its standard error [m], and
        the apex time [s].
    stuck
        True when the track ends at rest after its last flight (the next bounce is written as 0).
    noise
        The fit's residual standard deviation [track units].
    detection_limit
        The smallest bounce the track could show [m] (rise above :data:`PROMINENCE_SIGMAS` σ and enough frames).
    log
        Warnings (``track_scale_suspect``, ``track_note``).
    notes
        What the reader should know (orientation, guards, truncations), in words.
    """

    track: Track
    y_down: bool
    orientation: str
    scale: float
    scale_sd: float | None
    scale_source: str
    gravity: float | None
    gravity_sd: float | None
    params: np.ndarray
    cov: np.ndarray
    names: list[str]
    flights: list[tuple[int, int]]
    frames: list[np.ndarray]
    rest: np.ndarray
    excluded: np.ndarray
    apex_height: np.ndarray
    apex_height_sd: np.ndarray
    apex_time: np.ndarray
    stuck: bool
    noise: float
    detection_limit: float
    guard: int
    log: DiagnosticLog = field(default_factory=DiagnosticLog)
    notes: list[str] = field(default_factory=list)
    flight_gravity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    flight_gravity_sd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    curvature_p: float = 1.0

    @property
    def rest_level(self) -> float:
        """Return the rest level ``F`` [track units, height up]."""
        return float(self.params[0])

    @property
    def impact_times(self) -> np.ndarray:
        """Return the impact times [s]."""
        return np.array([self.params[i] for i, n in enumerate(self.names) if n.startswith("tau")])

    def height(self) -> np.ndarray:
        """Return every frame's height above the rest level [m] (height up)."""
        return (self.track.y * (-1.0 if self.y_down else 1.0) - self.rest_level) * self.scale

    def flight_curve(self, k: int, t: np.ndarray) -> np.ndarray:
        """Evaluate flight ``k``'s fitted parabola at times ``t`` [s], as height above the rest level [m]."""
        a, b = self.params[self.flights[k][0]], self.params[self.flights[k][1]]
        return self.params[1] * (t - a) * (t - b) * self.scale

    def systematic_note(self) -> str:
        """Say in words what the apex heights share beyond their standard errors."""
        if self.scale_source == "gravity":
            return (
                "heights are g·T²/8 from the flight times T, so the scale's uncertainty does not enter them; "
                f"they share g: the local g differs from 9.80665 m/s² by up to {LOCAL_GRAVITY_REL:.1%}"
            )
        return (
            "heights are image lengths: an error of the scale scales them all alike and is not in their ±; "
            "the gravity check bounds it (null: the given scale's error is not known)"
        )

    def to_dict(self) -> dict:
        """Return the summary as JSON-ready data (SI units; ``None`` for what the track does not determine)."""
        tau = self.impact_times
        sd = np.sqrt(np.diag(self.cov))
        k_tau = [i for i, n in enumerate(self.names) if n.startswith("tau")]
        return {
            "file": self.track.source,
            "frames": len(self.track.time),
            "y_down": self.y_down,
            "orientation": self.orientation,
            "scale_m_per_unit": self.scale,
            "scale_sd_m_per_unit": self.scale_sd,
            "unit": self.track.unit,
            "scale_source": self.scale_source,
            "gravity_m_s2": self.gravity,
            "gravity_sd_m_s2": self.gravity_sd,
            "rest_level_y": -self.rest_level if self.y_down else self.rest_level,
            "noise": self.noise,
            "guard_frames": self.guard,
            "impact_times_s": tau.tolist(),
            "impact_times_sd_s": [float(sd[i]) for i in k_tau],
            "apex_heights_m": self.apex_height.tolist(),
            "apex_heights_sd_m": self.apex_height_sd.tolist(),
            "apex_times_s": self.apex_time.tolist(),
            "apex_systematic_rel": LOCAL_GRAVITY_REL if self.scale_source == "gravity" else None,
            "apex_systematic_note": self.systematic_note(),
            "flight_gravity_m_s2": [x if np.isfinite(x) else None for x in self.flight_gravity.tolist()],
            "flight_gravity_sd_m_s2": [x if np.isfinite(x) else None for x in self.flight_gravity_sd.tolist()],
            "flights_agree_p": self.curvature_p,
            "stuck": self.stuck,
            "detection_limit_m": self.detection_limit,
            "notes": list(self.notes),
            "warnings": self.log.to_list(),
        }


def _noise(h: np.ndarray) -> float:
    """Estimate the frames' noise σ [track units] robustly from their second differences (flights are smooth)."""
    d2 = np.diff(h, 2)
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return max(1.4826 * mad / math.sqrt(6.0), 1e-9 * float(np.ptp(h)) + 1e-300)


def _rest_start(h: np.ndarray, sigma: float) -> int | None:
    """Find the first frame of the rest at the track's end (the ball lying on the rubber), or ``None``."""
    level = float(np.median(h[-REST_MIN_FRAMES:]))
    near = np.abs(h - level) <= REST_SIGMAS * sigma
    if not near[-1]:
        return None
    far = np.flatnonzero(~near)
    r = int(far[-1]) + 1 if far.size else 0
    prominence = PROMINENCE_SIGMAS * sigma
    if len(h) - r < REST_MIN_FRAMES or r == 0 or level - float(np.min(h)) > prominence:
        return None  # too short, all of the track, or not at the bottom (a track ending near an apex)
    return r


def segment(t: np.ndarray, h: np.ndarray, sigma: float, guard: int) -> tuple[list[int], int | None, list[str], int]:
    """Find the impact frames, the rest's first frame, notes on what was cut, and the end of the frames to fit.

    The impact frames are each impact's lowest frame, with the rest's first frame last if the ball comes to
    rest; the end of the frames to fit is exclusive.

    Raises
    ------
    ReboundError
        When no impact is found or the first flight is too short.
    """
    from scipy.signal import find_peaks

    rest = _rest_start(h, sigma)
    end = len(h) if rest is None else rest
    peaks, _ = find_peaks(-h[:end], prominence=PROMINENCE_SIGMAS * sigma)
    impacts = [int(p) for p in peaks] + ([rest] if rest is not None else [])
    if not impacts:
        raise ReboundError(
            "no impact found: the track has no local minimum that the ball rises from by "
            f"{PROMINENCE_SIGMAS:g} noise σ on both sides, and it does not end at rest"
        )
    notes: list[str] = []
    first = impacts[0] - guard
    if first < MIN_FLIGHT_FRAMES:
        raise ReboundError(
            f"too few frames before the first impact ({max(first, 0)}; a flight needs {MIN_FLIGHT_FRAMES} "
            f"besides the {guard} left out beside each impact)"
        )
    for j in range(1, len(impacts)):
        frames = impacts[j] - impacts[j - 1] - 2 * guard - 1
        if frames < MIN_FLIGHT_FRAMES:
            notes.append(
                f"the flight after the impact at t = {t[impacts[j - 1]]:.4g} s has {max(frames, 0)} frames "
                f"(fewer than {MIN_FLIGHT_FRAMES}): the sequence ends at bounce {j - 1}, with no 0 after it"
            )
            return impacts[:j], None, notes, impacts[j - 1] + guard + 1
    return impacts, rest, notes, len(h)


@dataclass
class _Layout:
    """Which frames belong to which flight, and which parameters are each flight's roots."""

    names: list[str]
    flights: list[tuple[int, int]]
    frames: list[np.ndarray]
    rest: np.ndarray
    excluded: np.ndarray


def layout(n: int, impacts: list[int], rest: int | None, h: np.ndarray, guard: int, notes: list[str]) -> _Layout:
    """Lay out the flights between the impacts (guards left out), the rest, and a last flight the end cuts.

    Parameters are ``F, q, tau1..tauK, u0`` and ``u_end`` when the track ends in flight past an apex.
    """
    k = len(impacts)
    names = ["F", "q", *(f"tau{j + 1}" for j in range(k)), "u0"]
    flights = [(len(names) - 1, 2)]
    frames = [np.arange(0, impacts[0] - guard)]
    for j in range(1, k):
        flights.append((1 + j, 2 + j))
        frames.append(np.arange(impacts[j - 1] + guard + 1, impacts[j] - guard))
    after = np.arange(impacts[-1] + guard + 1, n)
    rest_frames = after if rest is not None else np.arange(0)
    if rest is None and len(after) >= MIN_FLIGHT_FRAMES and int(np.argmax(h[after])) < len(after) - 2:
        names.append("u_end")
        flights.append((1 + k, len(names) - 1))
        frames.append(after)
    elif rest is None and len(after):
        notes.append(
            f"the track ends {len(after)} frames after its last impact, before the ball's apex: that bounce "
            "is not written"
        )
    if len(flights) == 1 and not len(rest_frames):
        raise ReboundError(
            "the rest level is not determined: the track must go on past the first impact "
            f"(a flight of {MIN_FLIGHT_FRAMES} frames after it, or the ball at rest)"
        )
    used = np.concatenate([*frames, rest_frames])
    excluded = np.setdiff1d(np.arange(n), used)
    return _Layout(names, flights, frames, rest_frames, excluded)


def _initial(t: np.ndarray, h: np.ndarray, lay: _Layout) -> np.ndarray:
    """Start from each flight's own parabola, the median curvature, and the level the flights meet at."""
    fits = [np.polyfit(t[f], h[f], 2) for f in lay.frames]
    q = float(np.median([p[0] for p in fits]))
    if not q < 0:
        raise ReboundError("the flights curve the wrong way for y's direction (see --y-down/--y-up)")
    level = float(np.median(h[lay.rest])) if len(lay.rest) else float(np.min(h))
    roots = []
    for f in lay.frames:
        c1, c0 = np.polyfit(t[f], h[f] - q * t[f] ** 2, 1)  # the flight with the common curvature
        vertex = -c1 / (2 * q)
        disc = max(c1 * c1 - 4 * q * (c0 - level), 0.0)
        half = math.sqrt(disc) / (2 * abs(q))
        roots.append((vertex - half, vertex + half))
    theta = np.zeros(len(lay.names))
    theta[0], theta[1] = level, q
    for i, (a, b) in enumerate(lay.flights):
        theta[a] = roots[i][0] if a != 1 + i else theta[a]
        theta[b] = roots[i][1]
    for i, (a, _) in enumerate(lay.flights):  # an impact between two flights: the mean of both estimates
        if i > 0 and a == 1 + i:
            theta[a] = 0.5 * (roots[i - 1][1] + roots[i][0])
    return theta


def fit_track(t: np.ndarray, h: np.ndarray, lay: _Layout) -> tuple[np.ndarray, np.ndarray, float]:
    """Fit the flights, impacts and rest together: parameters, covariance, residual σ [track units].

    Least squares (Levenberg-Marquardt, analytic Jacobian) with one noise level; the covariance is
    ``σ² (JᵀJ)⁻¹`` with ``σ²`` the residual sum of squares over the degrees of freedom.
    """
    from scipy.optimize import least_squares

    rows = [(f, a, b) for f, (a, b) in zip(lay.frames, lay.flights, strict=True)]
    n_obs = sum(len(f) for f in lay.frames) + len(lay.rest)
    p = len(lay.names)
    if n_obs - p < 2:
        raise ReboundError(f"{n_obs} frames fitted are too few for {p} parameters")

    def residual(theta: np.ndarray) -> np.ndarray:
        parts = [theta[0] + theta[1] * (t[f] - theta[a]) * (t[f] - theta[b]) - h[f] for f, a, b in rows]
        return np.concatenate([*parts, theta[0] - h[lay.rest]])

    def jacobian(theta: np.ndarray) -> np.ndarray:
        jac = np.zeros((n_obs, p))
        start = 0
        for f, a, b in rows:
            sl = slice(start, start + len(f))
            da, db = t[f] - theta[a], t[f] - theta[b]
            jac[sl, 0] = 1.0
            jac[sl, 1] = da * db
            jac[sl, a] = -theta[1] * db
            jac[sl, b] = -theta[1] * da
            start += len(f)
        jac[start:, 0] = 1.0
        return jac

    theta0 = _initial(t, h, lay)
    sol = least_squares(residual, theta0, jac=jacobian, method="lm", x_scale="jac")
    theta = sol.x
    roots = [theta[a] for a, _ in lay.flights] + [theta[lay.flights[-1][1]]]
    if not (sol.success and theta[1] < 0 and np.all(np.diff(roots) > 0)):
        raise ReboundError(
            "the flights could not be fitted as parabolas meeting at the impacts "
            "(is y's direction right? see --y-down/--y-up; a frame the tracker lost? delete its row)"
        )
    jac = jacobian(theta)
    if np.linalg.matrix_rank(jac) < p:
        raise ReboundError("the frames do not determine every flight and impact (too few frames about an impact)")
    sigma2 = float(np.sum(sol.fun**2)) / (n_obs - p)
    cov = sigma2 * np.linalg.pinv(jac.T @ jac)
    return theta, cov, math.sqrt(sigma2)


def flight_curvatures(t: np.ndarray, h: np.ndarray, lay: _Layout, noise: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Fit each flight's own curvature ``q_k`` [units/s²] and standard error, and the p-value of their agreement.

    The noise σ is pooled. The agreement is the χ² of the ``q_k`` about their weighted mean, with K − 1
    degrees of freedom (1 for one flight).

    A free parabola per flight; flights of fewer than 6 frames are left out (NaN).
    """
    from scipy.special import chdtrc

    q, sd = np.full(len(lay.frames), np.nan), np.full(len(lay.frames), np.nan)
    for k, f in enumerate(lay.frames):
        if len(f) >= 6:
            x = t[f] - t[f].mean()
            design = np.column_stack([x * x, x, np.ones_like(x)])
            q[k] = np.linalg.lstsq(design, h[f], rcond=None)[0][0]
            sd[k] = noise * math.sqrt(float(np.linalg.inv(design.T @ design)[0, 0]))
    ok = np.isfinite(q)
    if ok.sum() < 2:
        return q, sd, 1.0
    w = 1.0 / sd[ok] ** 2
    mean = float(np.sum(w * q[ok]) / np.sum(w))
    stat = float(np.sum(w * (q[ok] - mean) ** 2))
    return q, sd, float(chdtrc(int(ok.sum()) - 1, stat))


def _apexes(theta: np.ndarray, cov: np.ndarray, lay: _Layout, scale: float | None) -> tuple[np.ndarray, ...]:
    """Compute the apex heights above the rest level [m], their standard errors [m] (delta method), times [s].

    With a scale [m per unit], ``H = −s q T²/4``; with the scale from gravity (``scale`` None),
    ``H = g T²/8``: the flight time ``T`` alone.
    """
    heights, sds, times = [], [], []
    for a, b in lay.flights:
        span = theta[b] - theta[a]
        grad = np.zeros(len(theta))
        if scale is None:
            heights.append(STANDARD_GRAVITY * span**2 / 8.0)
            grad[b], grad[a] = STANDARD_GRAVITY * span / 4.0, -STANDARD_GRAVITY * span / 4.0
        else:
            heights.append(-scale * theta[1] * span**2 / 4.0)
            grad[1] = -scale * span**2 / 4.0
            grad[b], grad[a] = -scale * theta[1] * span / 2.0, scale * theta[1] * span / 2.0
        sds.append(math.sqrt(max(float(grad @ cov @ grad), 0.0)))
        times.append(0.5 * (theta[a] + theta[b]))
    return np.array(heights), np.array(sds), np.array(times)


@dataclass
class _Fitted:
    """One direction of y fitted: the layout, parameters, covariance, residual σ, and what was noticed."""

    lay: _Layout
    theta: np.ndarray
    cov: np.ndarray
    noise: float
    sigma: float
    rest: bool
    notes: list[str]
    held: int


def _held(h: np.ndarray, sigma: float) -> int:
    """Count the leading frames of a ball still held (within :data:`REST_SIGMAS` σ of the first frame), or 0."""
    near = np.abs(h - h[0]) <= REST_SIGMAS * sigma
    run = int(np.argmin(near)) if not near.all() else len(h)
    return run if run >= REST_MIN_FRAMES else 0


def _fit_direction(t: np.ndarray, h: np.ndarray, guard: int) -> _Fitted:
    """Segment and fit the heights ``h`` (up positive): a ball held at the start is left out first."""
    sigma = _noise(h)
    held = _held(h, sigma)
    if held > len(h) - 2 * MIN_FLIGHT_FRAMES:
        raise ReboundError(
            f"the track hardly moves: all but {len(h) - held} frames lie within {REST_SIGMAS:g} σ of the first"
        )
    impacts, rest, cut, end = segment(t[held:], h[held:], sigma, guard)
    lay = layout(end, impacts, rest, h[held:], guard, cut)
    lay.frames = [f + held for f in lay.frames]
    lay.rest = lay.rest + held
    lay.excluded = np.setdiff1d(np.arange(len(t)), np.concatenate([*lay.frames, lay.rest]))
    theta, cov, noise = fit_track(t, h, lay)
    return _Fitted(lay, theta, cov, noise, sigma, rest is not None, cut, held)


def fit_oriented(track: Track, y_down: bool | None, guard: int) -> tuple[_Fitted, bool, str]:
    """Fit the track with y's direction given, or with both and keep the one that fits (said how).

    With the wrong direction the apexes look like impacts and the parabolas cannot meet at them: that
    fit fails or leaves residuals several times the right one's.

    Raises
    ------
    ReboundError
        When neither direction fits, or both fit within a factor 2 of each other's residual σ.
    """
    if y_down is not None:
        return (
            _fit_direction(track.time, -track.y if y_down else track.y, guard),
            y_down,
            ("given (--y-down)" if y_down else "given (--y-up)"),
        )
    fits: dict[bool, _Fitted] = {}
    errors: dict[bool, str] = {}
    for down in (True, False):
        try:
            fits[down] = _fit_direction(track.time, -track.y if down else track.y, guard)
        except ReboundError as exc:
            errors[down] = str(exc)
    if not fits:
        raise ReboundError(f"{track.source}: {errors[True]}")
    if len(fits) == 1:
        down = next(iter(fits))
        return fits[down], down, "decided by the fit (the other direction does not fit)"
    down = fits[True].noise < fits[False].noise
    ratio = fits[not down].noise / fits[down].noise
    if ratio < 2.0:
        raise ReboundError(
            f"{track.source}: both directions of y fit about as well (residual σ {fits[True].noise:.3g} with y down, "
            f"{fits[False].noise:.3g} with y up); give --y-down or --y-up"
        )
    how = f"decided by the fit (residual σ {fits[down].noise:.3g} {track.unit}, {ratio:.0f}× less than the other way)"
    return fits[down], down, how


def analyze_track(
    track: Track, *, scale: float | None = None, y_down: bool | None = None, guard: int = GUARD_FRAMES
) -> TrackResult:
    """Find the flights, impacts, apexes and rest of a track, and the scale from gravity if not given.

    Parameters
    ----------
    track
        From :func:`read_track`.
    scale
        Metres per pixel for a ``y_px`` track (``None``: from gravity, ``s = −g/(2q)``); must be ``None``
        for ``y_mm`` (the scale is the unit's).
    y_down
        Whether image y grows downward (``None``: decided from the flights' curvature, and said so).
    guard
        Frames left out on each side of an impact's lowest frame.

    Returns
    -------
    TrackResult
        Apex heights above the rest level [m] (= drop heights of the ball's bottom), bounce 0 first.
    """
    if track.unit == "mm":
        if scale is not None:
            raise ReboundError(f"{track.source}: --mm-per-px applies to a y_px track; this one is in y_mm")
        scale, source = 1e-3, "y_mm"
    else:
        source = "gravity" if scale is None else "given"
    if guard < 0:
        raise ReboundError(f"--guard-frames must be ≥ 0, got {guard}")
    fitted, y_down, how = fit_oriented(track, y_down, guard)
    t, lay, theta, cov, noise, sigma = track.time, fitted.lay, fitted.theta, fitted.cov, fitted.noise, fitted.sigma
    notes = fitted.notes
    heights, sds, times = _apexes(theta, cov, lay, None if source == "gravity" else scale)
    log = DiagnosticLog()
    q, q_sd = float(theta[1]), math.sqrt(max(float(cov[1, 1]), 0.0))
    q_k, q_k_sd, p_value = flight_curvatures(t, -track.y if y_down else track.y, lay, noise)
    if p_value < CURVATURE_P:
        ratio = np.nanmax(q_k / q), np.nanmin(q_k / q)
        log.add(
            "track_flights_inconsistent",
            f"{track.source}: the flights' own curvatures differ more than their errors allow (χ² p = "
            f"{p_value:.2g}; from {ratio[1]:.3f} to {ratio[0]:.3f} times the common one): air drag, perspective "
            "(a camera close to or not square to the fall), a rolling shutter or uneven frame times",
        )
    gravity = gravity_sd = scale_sd = None
    if source == "gravity":
        scale = -STANDARD_GRAVITY / (2.0 * q)
        scale_sd = scale * q_sd / abs(q)
    else:
        assert scale is not None
        gravity, gravity_sd = -2.0 * q * scale, 2.0 * q_sd * scale
        off = gravity / STANDARD_GRAVITY - 1.0
        if abs(off) > GRAVITY_TOLERANCE and abs(gravity - STANDARD_GRAVITY) > 3.0 * gravity_sd:
            what = "--mm-per-px" if source == "given" else "the y_mm column's scale"
            log.add(
                "track_scale_suspect",
                f"{track.source}: the flights' curvature gives g = {gravity:.4g} ± {gravity_sd:.2g} m/s², "
                f"{off:+.1%} from 9.80665: {what} or the frame rate is off; the apex heights are lengths in the "
                "image and share that error (leave --mm-per-px out to take the scale from gravity)",
            )
    a, b = lay.flights[0]
    vertex_sd = 0.5 * math.sqrt(max(float(cov[a, a] + cov[b, b] + 2 * cov[a, b]), 0.0))
    if times[0] < t[0] - (t[1] - t[0]) - 2.0 * vertex_sd:  # more than a frame and 2σ before the track
        notes.append("the release apex lies before the track's first frame: bounce 0 is extrapolated")
    for note in notes:
        log.add("track_note", f"{track.source}: {note}")
    if fitted.held:  # a held ball is no caveat: its frames are left out, said in the summary
        notes.insert(0, f"the first {fitted.held} frames stay within {REST_SIGMAS:g} noise σ of the first "
                     "(the ball held, or barely moving yet): left out of the fit")  # fmt: skip
    dt = float(np.median(np.diff(t)))
    t_min = (MIN_FLIGHT_FRAMES + 2 * guard + 1) * dt
    limit = max(STANDARD_GRAVITY * t_min**2 / 8.0, PROMINENCE_SIGMAS * sigma * scale)
    return TrackResult(
        track, y_down, how, float(scale), scale_sd, source, gravity, gravity_sd, theta, cov, lay.names,
        lay.flights, lay.frames, lay.rest, lay.excluded, heights, sds, times, fitted.rest, noise, limit,
        guard, log, [f"y grows {'downward' if y_down else 'upward'}: {how}", *notes],
        -2.0 * q_k * scale, 2.0 * q_k_sd * scale, p_value,
    )  # fmt: skip


#: Header of a bounce-sequence file (apex heights in mm; ``apex_height_sd_mm`` their standard errors).
SEQUENCE_HEADER = "indenter,diameter_mm,mass_g,surface,release,bounce,apex_height_mm,apex_height_sd_mm"


def sequence_rows(result: TrackResult, indenter: Indenter, surface: str, release: int = 1) -> list[list[str]]:
    """Make the rows of the bounce-sequence file: bounce 0 the release height, bounce k the apex after impact k.

    A ball at rest after its last flight gets one more row, apex 0 (stuck), with an empty standard error
    (no height is measured).

    Parameters
    ----------
    result
        From :func:`analyze_track`.
    indenter
        A :class:`~reboundfit.catalog.Indenter` (diameter [m], mass [kg]).
    surface
        ``clean`` or ``talc``.
    release
        The release number written on every row.
    """
    from reboundfit.campaign.data import SURFACES, format_number, quote_field

    if surface not in SURFACES:
        raise ReboundError(f"--surface must be clean or talc, got '{surface}'")
    if release < 1:
        raise ReboundError(f"--release must be ≥ 1, got {release}")
    head = [quote_field(indenter.name), format_number(indenter.diameter * 1e3), format_number(indenter.mass * 1e3)]
    head += [surface, str(release)]
    rows = [
        [*head, str(k), format_number(h * 1e3), format_number(sd * 1e3)]
        for k, (h, sd) in enumerate(zip(result.apex_height, result.apex_height_sd, strict=True))
    ]
    if result.stuck:
        rows.append([*head, str(len(rows)), "0", ""])
    return rows


def sequence_text(result: TrackResult, indenter: Indenter, surface: str, release: int = 1) -> str:
    """Make the bounce-sequence file's text (see :func:`sequence_rows`)."""
    lines = [SEQUENCE_HEADER, *(",".join(r) for r in sequence_rows(result, indenter, surface, release))]
    return "\n".join(lines) + "\n"
