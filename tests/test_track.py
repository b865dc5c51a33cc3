"""Video tracks (``rebound track``): synthetic bouncing balls of known frame rate, scale and restitution."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from reboundfit.campaign.track import Track, analyze_track, read_track
from reboundfit.cli.app import main
from reboundfit.diagnostics import InputError, ReboundError

G = 9.80665
SCALE = 2e-4  # m per px


def synth_track(seed=0, h0=0.2, e=0.7, fps=240.0, s=SCALE, noise_px=0.5, stick=0.01, end=None, y_down=True):
    """A ball released at rest from h0 [m] at t = 0 (the first frame within one frame after), bouncing
    with apex ratio ``e`` until the next apex would be below ``stick`` [m], then at rest on the floor.

    Returns times [s], image y [px], the true apex heights [m] (bounce 0 first) and the impact times [s].
    """
    rng = np.random.default_rng(seed)
    heights = [h0]
    while heights[-1] * e > stick:
        heights.append(heights[-1] * e)
    impacts = [np.sqrt(2 * h0 / G)]
    for h in heights[1:]:
        impacts.append(impacts[-1] + 2 * np.sqrt(2 * h / G))
    t = rng.uniform(0, 1 / fps) + np.arange(0, impacts[-1] + 0.15 if end is None else end, 1 / fps)
    z = np.zeros_like(t)
    first = t < impacts[0]
    z[first] = h0 - 0.5 * G * t[first] ** 2
    for k in range(1, len(heights)):
        a, b = impacts[k - 1], impacts[k]
        m = (t >= a) & (t < b)
        z[m] = 0.5 * G * (t[m] - a) * (b - t[m])
    y = (900.0 - z / s if y_down else 100.0 + z / s) + rng.normal(0, noise_px, len(t))
    return t, y, np.array(heights), np.array(impacts)


def as_track(t, y, unit="px") -> Track:
    return Track(np.asarray(t), np.asarray(y), unit, np.arange(1, len(t) + 1), "synthetic.csv")


def write_csv(path: Path, t, y, time_col="t_s", y_col="y_px") -> Path:
    cols = np.round(t * 240) if time_col == "frame" else t
    lines = [f"{time_col},x_px,{y_col}", *(f"{a:.10g},12,{b:.6g}" for a, b in zip(cols, y, strict=True))]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def run_cli(args, capsys, monkeypatch) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["rebound", *map(str, args)])
    with pytest.raises(SystemExit) as exc:
        main()
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def test_apexes_and_the_scale_from_gravity_lie_within_their_stated_errors():
    """Coverage over 50 seeded tracks (h0, restitution, noise and phase vary): |z| < 1.96 for ~95 %."""
    z_apex, z_scale = [], []
    for seed in range(50):
        rng = np.random.default_rng(1000 + seed)
        t, y, heights, _ = synth_track(
            seed, h0=rng.uniform(0.08, 0.3), e=rng.uniform(0.55, 0.8), noise_px=rng.uniform(0.2, 1.0)
        )
        r = analyze_track(as_track(t, y), y_down=True)  # y's direction: test_orientation_...
        assert r.scale_source == "gravity" and r.stuck and len(r.apex_height) == len(heights), r.notes
        z_apex += list((r.apex_height - heights) / r.apex_height_sd)
        z_scale.append((r.scale - SCALE) / r.scale_sd)
    inside = np.mean(np.abs(z_apex) < 1.96)
    assert 0.92 < inside < 0.985, inside
    assert 0.88 <= np.mean(np.abs(z_scale) < 1.96) <= 1.0
    assert abs(np.mean(z_apex)) < 0.3  # no bias


def test_apexes_with_a_given_scale_and_the_gravity_check():
    z, flagged = [], 0
    for seed in range(25):
        t, y, heights, _ = synth_track(seed, h0=0.15, e=0.65)
        r = analyze_track(as_track(t, y), scale=SCALE, y_down=True)
        z += list((r.apex_height - heights) / r.apex_height_sd)
        assert abs(r.gravity - G) < 4 * r.gravity_sd
        flagged += "track_scale_suspect" in r.log.codes()
    assert flagged == 0  # no false alarm on correct-scale tracks
    assert 0.9 < np.mean(np.abs(z) < 1.96) < 0.99
    wrong = analyze_track(as_track(t, y), scale=SCALE * 1.08)
    assert wrong.log.codes() == ["track_scale_suspect"] and "+8" in wrong.log.items[0].message


def test_orientation_is_decided_by_the_flights_or_given():
    t, y, heights, _ = synth_track(3, y_down=False)
    r = analyze_track(as_track(t, y), scale=SCALE)
    assert not r.y_down and "decided by the fit" in r.orientation
    assert np.allclose(r.apex_height, heights, atol=5 * r.apex_height_sd.max())
    with pytest.raises(ReboundError, match="y-up"):
        analyze_track(as_track(t, y), y_down=True)


def test_a_track_ending_in_flight_writes_no_zero_and_says_what_it_cut():
    t, y, heights, impacts = synth_track(4, h0=0.2, e=0.7)
    end = t < 0.35 * impacts[2] + 0.65 * impacts[3]  # just past the apex of bounce 3
    r = analyze_track(as_track(t[end], y[end]))
    assert not r.stuck and len(r.apex_height) == 4
    assert abs(r.apex_height[3] - heights[3]) < 4 * r.apex_height_sd[3]
    cut = t < impacts[2] + 0.3 * (impacts[3] - impacts[2])  # rising, before the apex
    r = analyze_track(as_track(t[cut], y[cut]))
    assert not r.stuck and len(r.apex_height) == 3 and r.log.codes() == ["track_note"]


def test_sticking_is_written_as_zero(tmp_path, capsys, monkeypatch):
    t, y, heights, _ = synth_track(5, h0=0.1, e=0.5, stick=0.02)
    track = write_csv(tmp_path / "track.csv", t, y, time_col="frame")
    out = tmp_path / "seq.csv"
    args = ["track", track, "--fps", 240, "--indenter", "ball3", "--surface", "clean", "--out", out]
    code, stdout, err = run_cli([*args, "--release", 3], capsys, monkeypatch)
    assert code == 0, err
    lines = out.read_text().splitlines()
    assert lines[0] == "indenter,diameter_mm,mass_g,surface,release,bounce,apex_height_mm,apex_height_sd_mm"
    rows = [ln.split(",") for ln in lines[1:]]
    assert [r[5] for r in rows] == [str(k) for k in range(len(heights) + 1)]
    assert rows[-1][6:] == ["0", ""] and all(r[:5] == ["ball3", "4", "0.262", "clean", "3"] for r in rows)
    got = np.array([float(r[6]) for r in rows[:-1]]) * 1e-3
    assert np.allclose(got, heights, rtol=0.01)
    assert "from gravity" in stdout and "stuck" in stdout and "downward" in stdout
    code, _, err = run_cli(args, capsys, monkeypatch)
    assert code == 2 and "exists" in err  # no overwrite without --force


def test_json_summary_and_figures(tmp_path, capsys, monkeypatch):
    t, y, heights, _ = synth_track(6, h0=0.12, e=0.6, stick=0.02)
    track = write_csv(tmp_path / "track.csv", t, y)
    args = ["track", track, "--mm-per-px", 0.2, "--diameter-mm", 5, "--mass-g", 0.5, "--surface", "talc"]
    code, stdout, err = run_cli(
        [*args, "--out", tmp_path / "s.csv", "--png", tmp_path / "f.png", "--svg", tmp_path / "f.svg", "--json"],
        capsys,
        monkeypatch,
    )
    assert code == 0, err
    obj = json.loads(stdout)
    assert obj["scale_source"] == "given" and abs(obj["gravity_m_s2"] - G) < 0.05 and obj["stuck"]
    assert np.allclose(obj["apex_heights_m"], heights, rtol=0.01)
    assert (tmp_path / "f.png").stat().st_size > 1000 and "<svg" in (tmp_path / "f.svg").read_text()


def _refusal(tmp_path, capsys, monkeypatch, args) -> str:
    defaults = ["--indenter", "ball3", "--surface", "clean", "--out", tmp_path / "o.csv"]
    code, _, err = run_cli(["track", *defaults, *args], capsys, monkeypatch)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), err
    assert not (tmp_path / "o.csv").exists()
    return lines[0]


def test_cli_refusals(tmp_path, capsys, monkeypatch):
    t, y, _, impacts = synth_track(7, h0=0.1, e=0.5, stick=0.02)
    frames = write_csv(tmp_path / "frames.csv", t, y, time_col="frame")
    assert "--fps" in _refusal(tmp_path, capsys, monkeypatch, [frames])
    times = write_csv(tmp_path / "times.csv", t, y)
    assert "disagrees" in _refusal(tmp_path, capsys, monkeypatch, [times, "--fps", 200])
    text = (tmp_path / "times.csv").read_text().splitlines()
    bad = tmp_path / "nan.csv"
    bad.write_text("\n".join([*text[:10], text[10].rsplit(",", 1)[0] + ",nan", *text[11:]]) + "\n")
    assert "row 10, column 'y_px'" in _refusal(tmp_path, capsys, monkeypatch, [bad])
    back = tmp_path / "back.csv"
    back.write_text("\n".join([*text[:20], text[5], *text[21:]]) + "\n")
    message = _refusal(tmp_path, capsys, monkeypatch, [back])
    assert "row 20, column 't_s'" in message and "does not increase" in message
    fall = t < impacts[0] - 0.01  # no impact in the track
    assert "no impact" in _refusal(tmp_path, capsys, monkeypatch, [write_csv(tmp_path / "fall.csv", t[fall], y[fall])])
    mm = write_csv(tmp_path / "mm.csv", t, y * 0.2, y_col="y_mm")
    assert "y_mm" in _refusal(tmp_path, capsys, monkeypatch, [mm, "--mm-per-px", 0.2])
    assert "Table I" in _refusal(tmp_path, capsys, monkeypatch, [times, "--indenter", "ball9"])
    assert "clean or talc" in _refusal(tmp_path, capsys, monkeypatch, [times, "--surface", "grass"])
    assert "track file itself" in _refusal(tmp_path, capsys, monkeypatch, [times, "--out", times, "--force"])
    assert times.read_text().startswith("t_s,")


def test_read_track_names_the_cell(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("t_s,y_px\n0,1\n0.1,\n")
    with pytest.raises(InputError, match=r"row 2, column 'y_px': empty cell"):
        read_track(str(p))
    p.write_text("time,y\n0,1\n")
    with pytest.raises(InputError, match="no a time column"):
        read_track(str(p))


def test_a_held_start_is_left_out_and_a_low_frame_rate_still_works():
    t, y, heights, _ = synth_track(8, h0=0.15, e=0.6)
    rng = np.random.default_rng(8)
    held_t = np.concatenate([t[0] - np.arange(20, 0, -1) / 240, t])  # the ball held for 20 frames
    held_y = np.concatenate([y[0] + rng.normal(0, 0.5, 20), y])
    r = analyze_track(as_track(held_t, held_y), scale=SCALE)
    assert r.log.codes() == [] and "held" in r.notes[1] and set(range(20)) <= set(r.excluded)
    assert np.all(np.abs(r.apex_height - heights) < 4 * r.apex_height_sd)
    t, y, heights, _ = synth_track(9, fps=60.0, h0=0.3, e=0.7, stick=0.05)
    r = analyze_track(as_track(t, y))
    assert r.stuck and len(r.apex_height) == len(heights)
    assert np.all(np.abs(r.apex_height - heights) < 4 * r.apex_height_sd)


def test_flights_that_curve_differently_are_flagged():
    """A scale that grows 10 % over the fall's height (lens distortion, perspective) bends the high flights
    more than the low ones; correct tracks flag 1 of 300 at p < 0.001 (measured; nominal 0.3)."""
    t, y, heights, _ = synth_track(11, h0=0.2, e=0.7)
    r = analyze_track(as_track(t, y), y_down=True)
    assert "track_flights_inconsistent" not in r.log.codes() and r.curvature_p > 1e-3
    z = (900.0 - y) * SCALE  # the true height [m] with its noise
    bent = 900.0 - z / SCALE * (1 + 0.5 * z)
    r = analyze_track(as_track(t, bent), y_down=True)
    assert "track_flights_inconsistent" in r.log.codes() and r.curvature_p < 1e-6
    assert len(r.flight_gravity) == len(heights) and np.nanmax(r.flight_gravity) > 1.03 * np.nanmin(r.flight_gravity)
