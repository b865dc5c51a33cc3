"""Bounce sequences and acoustic impact times: reading, checking, and the model's quantities (SI).

Two kinds of file, told apart by their columns (any order of columns; units from the suffixes of
:mod:`reboundfit.campaign.read`):

* **bounce sequence**: ``indenter, diameter_mm, mass_g, surface, release, bounce, apex_height_mm``.  One
  row per apex: ``bounce`` 0 is the release height, bounce k the apex after impact k; an apex of 0 means
  the ball stuck at the impact after the previous apex (nothing may follow it).  ``release`` labels one
  sequence (any text; per indenter and surface).
* **acoustic impact times**: ``indenter, diameter_mm, mass_g, surface, release, drop_height_mm, impact,
  impact_time_s``.  One row per impact (numbered 1, 2, …), its time on any clock [s]; the release height
  repeats on the rows of a release.  The apex between impacts k and k+1 is ``H = g·T²/8`` with
  ``T = t_{k+1} − t_k`` (a free parabola; :func:`apex_from_flight_time` with ``drag`` for air drag).
  The ball's identity columns (indenter, surface, size, mass) are those of a drops file: the fit needs
  them.  A list of impact times says nothing about sticking (the detector may miss a quiet bounce), so an
  acoustic sequence brackets no h_c.

A third form, phyphox's "(In)elastic collision" export, is read by :func:`read_phyphox` (its documented
columns are cited there).

Every error names the file, the 1-based data row and the column, as the drops reader does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reboundfit.campaign.data import SURFACES, Campaign, CriticalHeights, Drops
from reboundfit.campaign.read import (
    NUMBER,
    Collected,
    _cells,
    _delimiter,
    _indenter,
    _number,
    _read_text,
    _resolve_indenters,
    _split,
    objects,
)
from reboundfit.catalog import Indenter
from reboundfit.diagnostics import Diagnostic, InputError
from reboundfit.units import LENGTH_SUFFIXES, STANDARD_GRAVITY

#: Columns of a bounce-sequence file and their unit kinds.
SEQUENCE_COLUMNS: dict[str, str] = {
    "indenter": "name",
    "diameter": "length",
    "mass": "mass",
    "surface": "text",
    "release": "text",
    "bounce": "count",
    "apex_height": "length",
}
#: Columns of an acoustic impact-times file and their unit kinds (``impact_time_s`` is in seconds only).
ACOUSTIC_COLUMNS: dict[str, str] = {
    "indenter": "name",
    "diameter": "length",
    "mass": "mass",
    "surface": "text",
    "release": "text",
    "drop_height": "length",
    "impact": "count",
    "impact_time": "time",
}
#: Air density at 20 °C and 1013 hPa [kg m^-3] (the ``air_density`` setting's default).
AIR_DENSITY: float = 1.204
#: Drag coefficient of a smooth sphere at 10^3 < Re < 2·10^5 [1] (a value to give as ``air_drag``).
SPHERE_DRAG_COEFFICIENT: float = 0.47


@dataclass(frozen=True)
class Sequences:
    """Bounce sequences, one entry per release (SI).

    Attributes
    ----------
    indenter, surface, release, source
        Per sequence (object arrays of str).
    apex
        Per sequence: the release height then each apex [m]; a final 0 means the ball stuck.
    row
        Per sequence: the 1-based data row of each apex (0 where none: an acoustic release height).
    dh_dt
        Acoustic sequences only (else ``None``): per sequence, dH/dT of each apex [m s^-1] (NaN for the
        release height), so that a timing error σ_T [s] gives σ_H = (dH/dT)·σ_T (= g·T·σ_T/4 without drag).
    indenters
        Every indenter named, by name.
    kind
        ``"video"`` (apex heights read) or ``"acoustic"`` (from impact times).
    air_drag
        The drag coefficient C_d used in the flight time → apex relation, or ``None`` (none).
    """

    indenter: np.ndarray
    surface: np.ndarray
    release: np.ndarray
    source: np.ndarray
    apex: list[np.ndarray]
    row: list[np.ndarray]
    indenters: dict[str, Indenter]
    kind: str = "video"
    dh_dt: list[np.ndarray] | None = None
    air_drag: float | None = None
    warnings: list[Diagnostic] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.apex)

    @property
    def ends_stuck(self) -> np.ndarray:
        """Per sequence: whether the ball stuck (the last apex is 0)."""
        return np.array([a[-1] == 0.0 for a in self.apex], dtype=bool)

    def pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Each impact as a drop: (sequence index, k, h = apex k [m], h' = apex k+1 [m], 0 = stuck).

        Returned as four arrays ``(seq, k, h, h')``; every apex but the release appears twice, as the
        rebound of one impact and the drop of the next.
        """
        s, k, h, hp = [], [], [], []
        for i, a in enumerate(self.apex):
            m = len(a) - 1
            s += [i] * m
            k += list(range(m))
            h += list(a[:-1])
            hp += list(a[1:])
        return np.array(s, dtype=int), np.array(k, dtype=int), np.array(h), np.array(hp)

    def brackets(self) -> dict[str, tuple[float | None, float | None]]:
        """Per indenter on the clean surface, what the sequences say of h_c [m]: (above, below).

        ``above``: the highest apex from which the ball stuck (h_c > it); ``below``: the lowest apex
        from which it bounced (h_c < it), reading errors aside.  ``None`` where no impact says.
        """
        out: dict[str, tuple[float | None, float | None]] = {}
        s, _k, h, hp = self.pairs()
        for name in sorted(set(self.indenter[self.surface == "clean"].tolist())):
            sel = (self.indenter[s] == name) & (self.surface[s] == "clean")
            stuck, bounced = h[sel & (hp == 0)], h[sel & (hp > 0)]
            out[name] = (
                float(stuck.max()) if stuck.size else None,
                float(bounced.min()) if bounced.size else None,
            )
        return out

    def to_campaign(self) -> Campaign:
        """Return the naive form: every impact a drop (h = apex k, h' = apex k+1; 0 = stuck), no critical heights.

        The drops reader's stuck rows (h' = 0) carry the sticking bracket into every analysis that reads
        a campaign.  Rows name the file row of the rebound apex.
        """
        s, k, h, hp = self.pairs()
        rows = np.array([self.row[i][j + 1] for i, j in zip(s, k, strict=True)], dtype=int)
        order = np.lexsort((hp, h, self.surface[s].astype(str), self.indenter[s].astype(str)))
        drops = Drops(
            objects(self.indenter[s][order].tolist()),
            objects(self.surface[s][order].tolist()),
            h[order],
            hp[order],
            rows[order],
            objects(self.source[s][order].tolist()),
        )
        empty = CriticalHeights(objects([]), np.zeros(0))
        return Campaign(drops, empty, dict(self.indenters))


def drag_parameter(diameter: float, mass: float, drag_coefficient: float, air_density: float = AIR_DENSITY) -> float:
    """Quadratic-drag parameter ``κ = ρ·C_d·A/(2M)`` of a sphere [m^-1], so that ``dv/dt = −g ∓ κ·v·|v|``.

    Parameters
    ----------
    diameter
        Ball diameter [m] (A = π D²/4).
    mass
        M [kg].
    drag_coefficient
        C_d [1].
    air_density
        ρ [kg m^-3].
    """
    area = math.pi * diameter * diameter / 4.0
    return air_density * drag_coefficient * area / (2.0 * mass)


def flight_time(apex: np.ndarray, g: float = STANDARD_GRAVITY, drag: float = 0.0) -> np.ndarray:
    """Time between two impacts of a ball whose apex between them is ``apex`` [s].

    Without drag ``T = sqrt(8H/g)``.  With quadratic drag κ (:func:`drag_parameter`) the rise and the
    fall have closed forms (the equation of motion integrated with ``u = v·sqrt(κ/g)``):

    * rise from v0 to the apex: ``H = ln(1 + κ v0²/g)/(2κ)``, time ``atan(sqrt(e^{2κH} − 1))/sqrt(gκ)``;
    * fall from the apex: ``t = acosh(e^{κH})/sqrt(gκ)``;

    so ``T(H) = [atan(sqrt(e^{2κH} − 1)) + acosh(e^{κH})]/sqrt(gκ)``.  Expanded in x = κH, the rise is
    ``sqrt(2H/g)·(1 − x/6 + …)`` and the fall ``sqrt(2H/g)·(1 + x/6 + …)``: the first-order terms cancel and
    ``T = sqrt(8H/g)·(1 + x²/120 + O(x³))``, i.e. ``H ≈ (g T²/8)·(1 − x²/60)``.  Drag is a second-order
    correction to the apex: for a 10 mm steel ball (C_d = 0.47) at a 0.5 m apex x ≈ 3·10⁻³ (the apex moves
    by 10⁻⁷ of itself); for a table-tennis ball (40 mm, 2.7 g) x ≈ 0.07 (7·10⁻⁵).  The closed form is used.
    ``tests/test_sequences.py`` checks it against a numerical integration of the equation of motion.
    """
    h = np.asarray(apex, dtype=float)
    if drag <= 0.0:
        return np.sqrt(8.0 * h / g)
    x = drag * h
    rise = np.arctan(np.sqrt(np.expm1(2.0 * x)))
    fall = np.arccosh(np.exp(x))
    return (rise + fall) / math.sqrt(g * drag)


def apex_from_flight_time(
    time: np.ndarray, g: float = STANDARD_GRAVITY, drag: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Apex H [m] between two impacts ``time`` T [s] apart, and dH/dT [m s^-1].

    ``H = g·T²/8`` and ``dH/dT = g·T/4`` without drag; with quadratic drag κ [m^-1] the inverse of
    :func:`flight_time` (monotone in H) by Newton's method from the drag-free apex, dH/dT from the
    derivative of that relation.
    """
    t = np.asarray(time, dtype=float)
    h0 = g * t * t / 8.0
    if drag <= 0.0:
        return h0, g * t / 4.0
    h = h0.copy()
    for _ in range(50):
        f = flight_time(h, g, drag) - t
        d = _dT_dH(h, g, drag)
        step = f / d
        h = np.maximum(h - step, 0.5 * h)
        if np.all(np.abs(step) <= 1e-14 * np.maximum(h, 1e-300)):
            break
    return h, 1.0 / _dT_dH(h, g, drag)


def _dT_dH(h: np.ndarray, g: float, drag: float) -> np.ndarray:
    """dT/dH of :func:`flight_time` with drag [s m^-1]."""
    x = drag * h
    e2 = np.expm1(2.0 * x)
    # d/dH atan(sqrt(e^{2x}-1)) = κ / sqrt(e^{2x}-1);  d/dH acosh(e^x) = κ e^x / sqrt(e^{2x}-1)
    return drag * (1.0 + np.exp(x)) / np.sqrt(e2) / math.sqrt(g * drag)


def sequence_kind(header: Sequence[str]) -> str | None:
    """``"sequence"``, ``"acoustic"``, ``"phyphox"`` or ``None`` (another kind of file) from a header."""
    names = [h.strip().strip('"').lower() for h in header]
    stems = {n.rpartition("_")[0] if "_" in n else n for n in names} | set(names)
    if "bounce" in names and "apex_height" in stems:
        return "sequence"
    if "impact" in names and "impact_time" in stems:
        return "acoustic"
    if any(n.startswith("bounce 0 (s)") for n in names):
        return "phyphox"
    return None


def file_kind(path: str | Path) -> str | None:
    """Return the :func:`sequence_kind` of a CSV file's header (``None`` for a drops or critical-heights file).

    Reads the first lines only; a file it cannot read is ``None`` (the drops reader then names the problem).
    """
    try:
        with open(path, encoding="utf-8-sig", errors="replace") as fh:
            for _ in range(1000):
                line = fh.readline(1 << 16)
                if not line:
                    return None
                if line.strip() and not line.startswith("#"):
                    line = line.rstrip("\r\n")
                    return sequence_kind(_cells(line, _delimiter(line), str(path), None))
    except (OSError, InputError):
        return None
    return None


def read_sequences(
    paths: str | Path | Sequence[str | Path],
    *,
    air_drag: float | None = None,
    air_density: float = AIR_DENSITY,
    g: float = STANDARD_GRAVITY,
) -> Sequences:
    """Read bounce-sequence or acoustic impact-time CSV files (all of one kind) into :class:`Sequences`.

    Parameters
    ----------
    paths
        One or more files, each a bounce-sequence or an acoustic file (see the module docstring).
    air_drag
        Drag coefficient C_d [1] of the balls, to correct the acoustic flight time → apex relation for
        quadratic air drag (:func:`apex_from_flight_time`); ``None``: no drag (a free parabola).  Refused
        for video sequences (their apexes are read, not inferred).
    air_density
        ρ [kg m^-3] of the drag correction.
    g
        Gravity [m s^-2].

    Raises
    ------
    InputError
        A malformed file, naming the file, row and column.
    """
    items = [paths] if isinstance(paths, str | Path) else list(paths)
    if not items:
        raise InputError("no sequence file given")
    col = Collected()
    parsed: list[tuple[str, list[tuple]]] = []
    kinds = set()
    for p in items:
        kind, rows = _parse(str(p), col)
        kinds.add(kind)
        parsed.append((str(p), rows))
    if len(kinds) > 1:
        raise InputError("bounce-sequence and acoustic files cannot be fitted together: give one kind")
    kind = kinds.pop()
    if kind == "sequence" and air_drag is not None:
        raise InputError("air_drag corrects flight times: it applies to acoustic impact times, not to read apexes")
    indenters = _resolve_indenters(col)
    seqs: list[tuple[str, str, str, str, np.ndarray, np.ndarray, np.ndarray | None]] = []
    for path, rows in parsed:
        groups: dict[tuple[str, str, str], list[tuple]] = {}
        for r in rows:
            groups.setdefault((r[0], r[1], r[2]), []).append(r)
        for (name, surface, release), rs in groups.items():
            if kind == "sequence":
                apex, rws = _video_sequence(rs, path)
                dh = None
            else:
                drag = 0.0
                if air_drag is not None:
                    ind = indenters[name]
                    drag = drag_parameter(ind.diameter, ind.mass, air_drag, air_density)
                apex, rws, dh = _acoustic_sequence(rs, path, g, drag)
            seqs.append((name, surface, release, path, apex, rws, dh))
    return Sequences(
        indenter=objects(s[0] for s in seqs),
        surface=objects(s[1] for s in seqs),
        release=objects(s[2] for s in seqs),
        source=objects(s[3] for s in seqs),
        apex=[s[4] for s in seqs],
        row=[s[5] for s in seqs],
        indenters=indenters,
        kind="video" if kind == "sequence" else "acoustic",
        dh_dt=None if kind == "sequence" else [s[6] for s in seqs],  # type: ignore[misc]
        air_drag=air_drag,
        warnings=list(col.warnings),
    )


def _parse(path: str, col: Collected) -> tuple[str, list[tuple]]:
    """(kind, rows) of one file; each row ``(indenter, surface, release, index, value [SI], row)``."""
    text = _read_text(path, shown=path)
    lines = text.splitlines()
    start = 0
    while start < len(lines) and (not lines[start].strip() or lines[start].startswith("#")):
        start += 1
    if start == len(lines):
        raise InputError("file is empty (no header line)", file=path)
    delimiter = _delimiter(lines[start])
    header = [h.strip() for h in _cells(lines[start], delimiter, path, None)]
    kind = sequence_kind(header)
    if kind not in ("sequence", "acoustic"):
        raise InputError(
            "not a bounce-sequence file (indenter, surface, release, bounce, apex_height_mm) nor an acoustic one "
            "(indenter, surface, release, drop_height_mm, impact, impact_time_s)",
            file=path,
        )
    columns = _columns(header, path, SEQUENCE_COLUMNS if kind == "sequence" else ACOUSTIC_COLUMNS)
    rows: list[tuple] = []
    dec = delimiter == ";"
    for row_no, line in enumerate(lines[start + 1 :], start=1):
        if not line.strip() or line.startswith("#"):
            continue
        cells = _cells(line, delimiter, path, row_no)
        if all(not c.strip() for c in cells):
            continue
        if len(cells) != len(header):
            raise InputError(f"has {len(cells)} fields but the header has {len(header)}", file=path, row=row_no)
        name = _indenter(cells, columns, path, row_no, dec, col)
        sc = columns["surface"]
        surface = cells[sc.index].strip().lower()
        if surface not in SURFACES:
            raise InputError(
                f"unknown surface '{cells[sc.index].strip() or '(empty)'}' (expected clean or talc)",
                file=path,
                row=row_no,
                column=sc.header,
            )
        rc = columns["release"]
        release = cells[rc.index].strip()
        if not release:
            raise InputError("empty release label", file=path, row=row_no, column=rc.header)
        index_col = columns["bounce" if kind == "sequence" else "impact"]
        index = _count(cells[index_col.index], path, row_no, index_col.header)
        value_col = columns["apex_height" if kind == "sequence" else "impact_time"]
        value = _value(cells, value_col, path, row_no, dec)
        if "apex_height_sd" in columns:
            _check_sd(cells, columns["apex_height_sd"], path, row_no, dec)
        extra = None
        if kind == "acoustic":
            hc = columns["drop_height"]
            extra = _value(cells, hc, path, row_no, dec)
            if extra <= 0:
                raise InputError("drop height must be > 0", file=path, row=row_no, column=hc.header)
        rows.append((name, surface, release, index, value, row_no, extra))
    if not rows:
        raise InputError("has a header but no data rows", file=path)
    if "apex_height_sd" in columns:
        col.warn(
            "input_note",
            f"{path}: column '{columns['apex_height_sd'].header}' (the apexes' reading errors) is checked but not "
            "used: the sequence fit estimates the reading error sigma_r from the bounces themselves",
        )
    return kind, rows


def _check_sd(cells: list[str], c: _Col, path: str, row_no: int, dec: bool) -> None:
    """Check an apex's reading error: empty (none given), or a finite number >= 0."""
    if not cells[c.index].strip():
        return
    sd = _value(cells, c, path, row_no, dec)
    if not (math.isfinite(sd) and sd >= 0):
        raise InputError(
            f"reading error must be >= 0, got {cells[c.index].strip()}", file=path, row=row_no, column=c.header
        )


@dataclass(frozen=True)
class _Col:
    index: int
    header: str
    factor: float


def _columns(header: list[str], path: str, wanted: dict[str, str]) -> dict[str, _Col]:
    from reboundfit.campaign.read import _UNIT_TABLES

    out: dict[str, _Col] = {}
    for i, raw in enumerate(header):
        name = raw.lower()
        if name in wanted and wanted[name] in ("name", "text", "count"):
            stem, factor = name, 1.0
        elif name == "impact_time_s" and "impact_time" in wanted:
            stem, factor = "impact_time", 1.0
        elif name.startswith("apex_height_sd_") and "apex_height" in wanted:
            # The apex errors `rebound track` writes: checked, but the fit estimates the reading error itself.
            suffix = name[len("apex_height_sd_") :]
            if suffix not in LENGTH_SUFFIXES:
                allowed = ", ".join(f"_{s}" for s in LENGTH_SUFFIXES)
                raise InputError(f"unknown unit suffix '_{suffix}' (use one of {allowed})", file=path, column=raw)
            stem, factor = "apex_height_sd", LENGTH_SUFFIXES[suffix]
        elif name.startswith("apex_height_") and "apex_height" in wanted:
            suffix = name[len("apex_height_") :]
            if suffix not in LENGTH_SUFFIXES:
                allowed = ", ".join(f"_{s}" for s in LENGTH_SUFFIXES)
                raise InputError(f"unknown unit suffix '_{suffix}' (use one of {allowed})", file=path, column=raw)
            stem, factor = "apex_height", LENGTH_SUFFIXES[suffix]
        else:
            split, kind = _split(name)
            if split is None or split not in wanted or kind is None:
                raise InputError("unknown column in a sequence file", file=path, column=raw)
            stem = split
            suffix = name[len(stem) + 1 :]
            if suffix not in _UNIT_TABLES[kind]:
                raise InputError(f"unknown unit suffix '_{suffix}'", file=path, column=raw)
            factor = _UNIT_TABLES[kind][suffix]
        if stem in out:
            raise InputError(f"column given twice (also as '{out[stem].header}')", file=path, column=raw)
        out[stem] = _Col(i, raw, factor)
    for stem, kind in wanted.items():
        if stem not in out and stem not in ("diameter", "mass"):
            shown = {"length": f"{stem}_mm", "time": f"{stem}_s"}.get(kind, stem)
            raise InputError("missing required column in the header (sequence file)", file=path, column=shown)
    return out


def _count(text: str, path: str, row: int, column: str) -> int:
    s = text.strip()
    if not s.isascii() or not s.isdigit():
        raise InputError(f"must be a whole number >= 0, got {s or '(empty)'!r}", file=path, row=row, column=column)
    return int(s)


def _value(cells: list[str], c: _Col, path: str, row: int, dec: bool) -> float:
    x = _number(cells[c.index], path, row, c.header, dec)
    if x is None:
        raise InputError("empty cell (a value is required)", file=path, row=row, column=c.header)
    if x < 0:
        raise InputError(f"must be >= 0, got {x:g}", file=path, row=row, column=c.header)
    return x * c.factor


def _video_sequence(rows: list[tuple], path: str) -> tuple[np.ndarray, np.ndarray]:
    rows = sorted(rows, key=lambda r: r[3])
    where = f"release {rows[0][2]!r} of {rows[0][0]} on {rows[0][1]}"
    for j, r in enumerate(rows):
        if r[3] != j:
            raise InputError(
                f"{where}: bounce {r[3]} where {j} was expected (bounces are 0, 1, 2, … without gaps or repeats)",
                file=path,
                row=r[5],
                column="bounce",
            )
    apex = np.array([r[4] for r in rows], dtype=float)
    if apex[0] <= 0:
        raise InputError(f"{where}: the release height (bounce 0) must be > 0", file=path, row=rows[0][5])
    zeros = np.flatnonzero(apex == 0)
    if zeros.size and zeros[0] != len(apex) - 1:
        raise InputError(
            f"{where}: an apex follows a 0 (stuck) apex; a stuck ball does not bounce again",
            file=path,
            row=rows[zeros[0] + 1][5],
        )
    for j in range(1, len(apex)):
        if apex[j] > apex[j - 1]:
            raise InputError(
                f"{where}: apex {j} is higher than apex {j - 1}; a rebound cannot rise above its drop",
                file=path,
                row=rows[j][5],
            )
    if len(apex) < 2:
        raise InputError(f"{where}: only the release height; a sequence needs at least one apex", file=path)
    return apex, np.array([r[5] for r in rows], dtype=int)


def _acoustic_sequence(
    rows: list[tuple], path: str, g: float, drag: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = sorted(rows, key=lambda r: r[3])
    where = f"release {rows[0][2]!r} of {rows[0][0]} on {rows[0][1]}"
    for j, r in enumerate(rows, start=1):
        if r[3] != j:
            raise InputError(
                f"{where}: impact {r[3]} where {j} was expected (impacts are 1, 2, … without gaps or repeats)",
                file=path,
                row=r[5],
                column="impact",
            )
        if not math.isclose(r[6], rows[0][6], rel_tol=1e-9):
            raise InputError(f"{where}: the drop height differs between its rows", file=path, row=r[5])
    if len(rows) < 2:
        raise InputError(f"{where}: one impact gives no flight time; at least two are needed", file=path)
    t = np.array([r[4] for r in rows], dtype=float)
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        raise InputError(f"{where}: impact times must increase", file=path, row=rows[bad[0] + 1][5])
    h, dh = apex_from_flight_time(dt, g, drag)
    if h[0] > rows[0][6]:
        raise InputError(
            f"{where}: the first flight time gives an apex of {h[0]:.4g} m, above the drop height "
            f"{rows[0][6]:.4g} m (times in seconds? the right release?)",
            file=path,
            row=rows[1][5],
        )
    apex = np.concatenate([[rows[0][6]], h])
    return apex, np.concatenate([[0], [r[5] for r in rows[1:]]]).astype(int), np.concatenate([[np.nan], dh])


#: The columns of phyphox's "(In)elastic collision" export (set "Energy"): impact times "Bounce k (s)".
PHYPHOX_TIME_COLUMNS: tuple[str, ...] = tuple(f"Bounce {k} (s)" for k in range(6))


def read_phyphox(
    path: str | Path,
    *,
    indenter: Indenter,
    surface: str,
    drop_height: float,
    air_drag: float | None = None,
    air_density: float = AIR_DENSITY,
    g: float = STANDARD_GRAVITY,
) -> Sequences:
    """Read phyphox's "(In)elastic collision" CSV export into acoustic :class:`Sequences`.

    The format is phyphox's own experiment definition, ``inelastic_collision.phyphox`` in
    https://github.com/phyphox/phyphox-experiments (read at commit 103712b3b4847743e03681cd5f6e7dd60aff402e):
    its ``<export>`` has one set, "Energy", with the columns ``Bounce k (s)`` (t_k, the time of impact k,
    k = 0…5), ``Height k (m)`` and ``Energy k``.  ``Height k = (1/8)·9.81·(t_k − t_{k−1})²`` for k ≥ 1
    (its analysis multiplies by 1.22625), and ``Height 0`` is extrapolated by assuming the same energy
    ratio at the first two impacts — a model, not a measurement, so it is not used: the release height
    is ``drop_height``.  Only the impact times are read (the apexes are recomputed with ``g`` and, if
    asked, air drag); a time of 0 is phyphox's "not measured", which ends the sequence.  Each data row is
    one release.  The export carries no ball and no surface: they are given here.

    Parameters
    ----------
    path
        The exported CSV (comma, semicolon or tab delimited; quoted headers accepted).
    indenter
        The ball (size and mass, for the fit and the drag correction).
    surface
        ``"clean"`` or ``"talc"``.
    drop_height
        Release height [m], measured.
    air_drag, air_density, g
        As in :func:`read_sequences`.
    """
    p = str(path)
    if surface not in SURFACES:
        raise InputError(f"surface must be clean or talc, got {surface!r}")
    if not drop_height > 0:
        raise InputError(f"drop_height must be > 0 [m], got {drop_height!r}")
    text = _read_text(p, shown=p)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    delimiter = _delimiter(lines[0])
    header = [h.strip().strip('"') for h in _cells(lines[0], delimiter, p, None)]
    at = {h: i for i, h in enumerate(header)}
    missing = [c for c in PHYPHOX_TIME_COLUMNS[:2] if c not in at]
    if missing:
        raise InputError(
            "not a phyphox (In)elastic collision export (its set 'Energy' has 'Bounce 0 (s)' … 'Bounce 5 (s)')",
            file=p,
            column=missing[0],
        )
    drag = 0.0 if air_drag is None else drag_parameter(indenter.diameter, indenter.mass, air_drag, air_density)
    apexes, rows_out, dhs = [], [], []
    for row_no, line in enumerate(lines[1:], start=1):
        cells = _cells(line, delimiter, p, row_no)
        times: list[float] = []
        for c in PHYPHOX_TIME_COLUMNS:
            if c not in at:
                break
            raw = cells[at[c]].strip().strip('"')
            if delimiter == ";":
                raw = raw.replace(",", ".")
            if not NUMBER.fullmatch(raw):
                raise InputError(f"not a number: {raw!r}", file=p, row=row_no, column=c)
            x = float(raw)
            if x <= 0:
                break  # phyphox's "not measured"
            times.append(x)
        if len(times) < 2:
            raise InputError("fewer than two impact times: no flight time", file=p, row=row_no)
        dt = np.diff(times)
        if np.any(dt <= 0):
            raise InputError("impact times must increase", file=p, row=row_no)
        h, dh = apex_from_flight_time(dt, g, drag)
        if h[0] > drop_height:
            raise InputError(f"the first apex {h[0]:.4g} m is above the drop height {drop_height:.4g} m", file=p)
        apexes.append(np.concatenate([[drop_height], h]))
        dhs.append(np.concatenate([[np.nan], dh]))
        rows_out.append(np.full(len(times), row_no, dtype=int))
    n = len(apexes)
    return Sequences(
        indenter=objects([indenter.name] * n),
        surface=objects([surface] * n),
        release=objects(str(i + 1) for i in range(n)),
        source=objects([p] * n),
        apex=apexes,
        row=rows_out,
        indenters={indenter.name: indenter},
        kind="acoustic",
        dh_dt=dhs,
        air_drag=air_drag,
    )


def write_sequences(seq: Sequences, path: str | Path) -> None:
    """Write video :class:`Sequences` as a bounce-sequence CSV (heights in mm) that :func:`read_sequences` reads back.

    An existing file is not overwritten.
    """
    lines = ["indenter,diameter_mm,mass_g,surface,release,bounce,apex_height_mm"]
    for i, apex in enumerate(seq.apex):
        ind = seq.indenters[seq.indenter[i]]
        for k, a in enumerate(apex):
            lines.append(
                f'"{ind.name}",{float(ind.diameter * 1e3)!r},{float(ind.mass * 1e3)!r},{seq.surface[i]},'
                f'"{seq.release[i]}",{k},{float(a * 1e3)!r}'
            )
    with open(path, "x", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
