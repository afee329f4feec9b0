"""Tests of the 3-D replay (cdpr_drake.experiment.replay) and of its headless-browser check (tools/)."""

import base64
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cdpr_drake import kinematics
from conftest import BROWSER_ARGS, BROWSER_TIMEOUT_S, BROWSER_WAIT_MS
from cdpr_drake.experiment.replay import ReplayError, record_replay, sample_frames, tension_colors

REPO = Path(__file__).resolve().parent.parent
CHECK_REPLAY = REPO / "tools" / "check_replay.py"


def unpack(data: bytes):
    """A minimal msgpack decoder (what Meshcat's commands use), so no msgpack package is needed."""
    def read(i):
        b = data[i]
        if b <= 0x7F:
            return b, i + 1
        if b >= 0xE0:
            return b - 0x100, i + 1
        if 0x80 <= b <= 0x8F:
            return read_map(i + 1, b & 0x0F)
        if 0x90 <= b <= 0x9F:
            return read_array(i + 1, b & 0x0F)
        if 0xA0 <= b <= 0xBF:
            n = b & 0x1F
            return data[i + 1:i + 1 + n].decode(), i + 1 + n
        fixed = {0xC0: None, 0xC2: False, 0xC3: True}
        if b in fixed:
            return fixed[b], i + 1
        sizes = {0xC4: 1, 0xC5: 2, 0xC6: 4, 0xD9: 1, 0xDA: 2, 0xDB: 4}
        if b in sizes:  # bin and str with a length
            k = sizes[b]
            n = int.from_bytes(data[i + 1:i + 1 + k], "big")
            raw = data[i + 1 + k:i + 1 + k + n]
            return (raw.decode() if b >= 0xD9 else raw), i + 1 + k + n
        if b in (0xC7, 0xC8, 0xC9):  # ext: length, type, bytes
            k = {0xC7: 1, 0xC8: 2, 0xC9: 4}[b]
            n = int.from_bytes(data[i + 1:i + 1 + k], "big")
            return data[i + 2 + k:i + 2 + k + n], i + 2 + k + n
        if 0xD4 <= b <= 0xD8:  # fixext
            n = 1 << (b - 0xD4)
            return data[i + 2:i + 2 + n], i + 2 + n
        numbers = {0xCA: ">f", 0xCB: ">d", 0xCC: ">B", 0xCD: ">H", 0xCE: ">I", 0xCF: ">Q",
                   0xD0: ">b", 0xD1: ">h", 0xD2: ">i", 0xD3: ">q"}
        if b in numbers:
            k = struct.calcsize(numbers[b])
            return struct.unpack(numbers[b], data[i + 1:i + 1 + k])[0], i + 1 + k
        if b in (0xDC, 0xDD, 0xDE, 0xDF):
            k = 2 if b in (0xDC, 0xDE) else 4
            n = int.from_bytes(data[i + 1:i + 1 + k], "big")
            return (read_array if b <= 0xDD else read_map)(i + 1 + k, n)
        raise ValueError(f"msgpack byte {b:#x} at {i}")

    def read_array(i, n):
        out = []
        for _ in range(n):
            v, i = read(i)
            out.append(v)
        return out, i

    def read_map(i, n):
        out = {}
        for _ in range(n):
            k, i = read(i)
            out[k], i = read(i)
        return out, i

    return read(0)[0]


def meshcat_commands(html: str) -> list:
    """The Meshcat commands a StaticHtml page replays (base64 msgpack in fetch() calls)."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [unpack(base64.b64decode(b)) for b in blobs]


def animation_tracks(commands) -> dict:
    """{(path, track name): keys} of the page's set_animation command."""
    [anim] = [c for c in commands if c["type"] == "set_animation"]
    return {(a["path"], t["name"]): t["keys"] for a in anim["animations"]
            for t in a["clip"]["tracks"]}


def synthetic_logs(model, duration=2.0, dt=0.01, pick=1.0):
    """A platform moving 0.5 m along x while rolling, tensions ramping up; payload from ``pick``."""
    t = np.arange(0.0, duration + 1e-9, dt)
    s = t / duration
    pose = np.column_stack([0.5 * s, 0.1 * s, 1.0 + 0.2 * s, 0.05 * s, -0.03 * s, 0.02 * s])
    t_max = float(model.tension_max.max())
    tensions = np.outer(s, np.full(model.num_cables, t_max))
    payload = np.zeros((t.size, 10))
    mass = np.where(t >= pick, 110.0, 0.0)
    payload[:, 0] = mass
    payload[:, 1:4] = mass[:, None] * np.array([0.0, 0.0, -0.3])
    return {"pose": (t, pose), "tensions": (t, tensions), "payload": (t, payload)}


@pytest.fixture(scope="module")
def short_run():
    """The paper's scenario, 1 s, PD controller (the model comes with the kept diagram)."""
    from cdpr_drake.config import load_scenario
    from cdpr_drake.experiment.simulation import simulate
    scenario = load_scenario(REPO / "scenarios" / "cogiro_pick_and_place.yaml",
                             overrides=["{duration: 1.0}"])
    run = simulate(scenario, controller="pd", keep_diagram=True)
    assert run.status == "complete", run.reason
    return run.handles.model, run.logs


@pytest.fixture(scope="module")
def short_replay(short_run, tmp_path_factory):
    model, logs = short_run
    path = record_replay(model, logs, tmp_path_factory.mktemp("replay") / "replay.html")
    return model, path


def test_replay_of_a_short_run_is_written_with_the_animation(short_replay):
    model, path = short_replay
    assert path.name == "replay.html" and path.is_file()
    html = path.read_text()
    assert len(html) > 2_000_000  # Meshcat's viewer is inlined: the page works offline
    assert 'id="cdpr-legend"' in html and "0 to 1.00 s at 30 frames/s" in html
    commands = meshcat_commands(html)
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    m = model.num_cables
    assert {"/cdpr/platform/body", *(f"/cdpr/cables/{i}" for i in range(m)),
            *(f"/cdpr/exit_points/{i}" for i in range(m))} <= objects
    assert sum(p.startswith("/cdpr/frame/post_") for p in objects) == m
    assert "/cdpr/platform/pallet" not in objects  # the pallet is picked at 19 s
    tracks = animation_tracks(commands)
    n_frames = 31  # 0 to 1 s at 30 frames/s
    assert len(tracks[("/cdpr/platform", ".position")]) == n_frames
    assert len(tracks[("/cdpr/platform", ".quaternion")]) == n_frames
    for i in range(m):
        for name in (".position", ".quaternion", ".scale"):
            assert len(tracks[(f"/cdpr/cables/{i}", name)]) == n_frames
        assert len(tracks[(f"/cdpr/cables/{i}/<object>", ".material.color")]) == n_frames
    # Cable scale = length: at rest at the home pose, the lengths of eq. 2.
    lengths = [tracks[(f"/cdpr/cables/{i}", ".scale")][0]["value"][2] for i in range(m)]
    start_pose = np.array(tracks[("/cdpr/platform", ".position")][0]["value"])
    np.testing.assert_allclose(start_pose, [0.0, 0.0, 1.0], atol=1e-3)
    np.testing.assert_allclose(lengths, kinematics.cable_lengths(model, [0, 0, 1, 0, 0, 0]),
                               atol=2e-3)


def test_frames_put_each_cable_from_its_exit_point_to_its_attachment_point(model):
    logs = synthetic_logs(model)
    frames = sample_frames(model, logs, frame_rate=10)
    assert frames.times.size == 21
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix
    for k in (0, 7, 20):
        pose = logs["pose"][1][int(round(frames.times[k] / 0.01))]
        g = kinematics.cable_geometry(model, pose)
        np.testing.assert_allclose(frames.rotation[k], kinematics.rotation(pose[3:6]), atol=1e-12)
        b_world = pose[0:3] + g.qb
        for i in range(model.num_cables):
            q = frames.cable_quaternion[k, i]
            axis = RotationMatrix(Quaternion(q)).matrix()[:, 2]
            half = 0.5 * frames.cable_length[k, i] * axis
            ends = {tuple(np.round(frames.cable_centre[k, i] + sgn * half, 9)) for sgn in (1, -1)}
            expected = {tuple(np.round(model.exit_points[i], 9)), tuple(np.round(b_world[i], 9))}
            assert ends == expected
            assert frames.cable_length[k, i] == pytest.approx(g.lengths[i], abs=1e-12)


def test_pallet_shows_only_while_carried_and_colours_follow_tension(model, tmp_path):
    logs = synthetic_logs(model, pick=1.0)
    frames = sample_frames(model, logs, frame_rate=10)
    np.testing.assert_array_equal(frames.carried, frames.times >= 1.0 - 1e-9)
    np.testing.assert_allclose(frames.pallet_com, [0.0, 0.0, -0.3])
    np.testing.assert_allclose(frames.colors[0], tension_colors(np.zeros(8), (0, 5000)))
    np.testing.assert_allclose(frames.colors[-1, 0], tension_colors(5000.0, (0, 5000)))
    assert frames.colors[0, 0, 2] > frames.colors[0, 0, 0]    # blue at t_min
    assert frames.colors[-1, 0, 0] > frames.colors[-1, 0, 2]  # red at t_max
    path = record_replay(model, logs, tmp_path / "replay.html", frame_rate=10)
    tracks = animation_tracks(meshcat_commands(path.read_text()))
    visible = tracks[("/cdpr/platform/pallet", ".visible")]
    assert [(k["time"], k["value"]) for k in visible] == [(0, False), (10, True)]
    # A narrower colour range saturates sooner.
    narrow = sample_frames(model, logs, frame_rate=10, tension_range=(0.0, 1000.0))
    np.testing.assert_allclose(narrow.colors[-1], tension_colors(np.full(8, 5000.0), (0, 1)))


def test_a_failed_run_replays_up_to_its_first_non_finite_sample(model, tmp_path):
    logs = synthetic_logs(model)
    t, pose = logs["pose"]
    pose = pose.copy()
    pose[151:] = np.nan  # the run "failed" after 1.5 s
    logs["pose"] = (t, pose)
    frames = sample_frames(model, logs, frame_rate=10)
    assert frames.times[-1] == pytest.approx(1.5)
    assert np.all(np.isfinite(frames.cable_length))
    path = record_replay(model, logs, tmp_path / "replay.html", frame_rate=10)
    assert "0 to 1.50 s" in path.read_text()


def test_write_is_atomic_and_replaces_an_old_file(model, tmp_path):
    path = tmp_path / "out" / "replay.html"
    path.parent.mkdir()
    path.write_text("old")
    record_replay(model, synthetic_logs(model, duration=0.2), path, frame_rate=10)
    assert 'id="cdpr-legend"' in path.read_text()
    assert sorted(p.name for p in path.parent.iterdir()) == ["replay.html"]  # no temp file left
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's private 0600


@pytest.mark.parametrize("change, message", [
    (lambda logs: logs.pop("tensions"), r"signal 'tensions' missing"),
    (lambda logs: logs.pop("pose"), r"signal 'pose' missing"),
    (lambda logs: logs.update(tensions=(logs["tensions"][0], logs["tensions"][1][:, :6])),
     r"logs\['tensions'\]: 6 columns given, 8 required"),
    (lambda logs: logs.update(pose=(logs["pose"][0][:-1], logs["pose"][1])),
     r"logs\['pose'\]: times \(200,\) and values \(201, 6\)"),
    (lambda logs: logs.update(pose=(logs["pose"][0][:0], logs["pose"][1][:0])),
     r"logs\['pose'\]: no samples"),
    (lambda logs: logs.update(pose=(logs["pose"][0], np.full_like(logs["pose"][1], np.nan))),
     r"logs\['pose'\]: the first sample is already non-finite"),
    (lambda logs: logs.update(payload=(logs["payload"][0], logs["payload"][1][:, :2])),
     r"logs\['payload'\]: 2 columns given"),
    (lambda logs: logs.update(tensions=(logs["tensions"][0] + 10.0, logs["tensions"][1])),
     r"do not overlap in time"),
    (lambda logs: logs.update(pose="not a pair"), r"logs\['pose'\]: a \(times"),
])
def test_refuses_bad_logs_with_a_clear_message(model, tmp_path, change, message):
    logs = synthetic_logs(model)
    change(logs)
    with pytest.raises(ReplayError, match=message):
        record_replay(model, logs, tmp_path / "replay.html")
    assert not (tmp_path / "replay.html").exists()


@pytest.mark.parametrize("kwargs, message", [
    ({"frame_rate": 0}, r"frame_rate: 0.0 given"),
    ({"frame_rate": float("nan")}, r"frame_rate"),
    ({"frame_rate": "fast"}, r"frame_rate"),
    ({"tension_range": (100.0, 100.0)}, r"tension_range: \(100.0, 100.0\) given"),
    ({"tension_range": (0.0,)}, r"tension_range"),
    ({"pallet_size": (1.2, 0.8)}, r"pallet_size"),
])
def test_refuses_bad_arguments(model, tmp_path, kwargs, message):
    with pytest.raises(ReplayError, match=message):
        record_replay(model, synthetic_logs(model, duration=0.2), tmp_path / "r.html", **kwargs)
    assert isinstance(ReplayError("x"), ValueError)


@pytest.mark.requires_program("chromium")
def test_replay_renders_in_headless_chromium(short_replay, tmp_path):
    _, path = short_replay
    shot = tmp_path / "replay.png"
    done = subprocess.run([sys.executable, str(CHECK_REPLAY), str(path), "--screenshot", str(shot),
                           *BROWSER_ARGS], capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S + 60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "check_replay: PASS" in done.stdout
    assert shot.stat().st_size > 10_000


@pytest.mark.requires_program("chromium")
def test_browser_check_fails_a_page_that_draws_nothing(tmp_path):
    page = tmp_path / "blank.html"
    page.write_text('<html><body><div id="cdpr-legend"></div>'
                    '<script>throw new Error("broken replay")</script></body></html>')
    done = subprocess.run([sys.executable, str(CHECK_REPLAY), str(page), *BROWSER_ARGS],
                          capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S + 60)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "check_replay: FAIL" in done.stdout
    assert "Uncaught Error: broken replay" in done.stdout
    assert "no three.js <canvas>" in done.stdout and "blank" in done.stdout


@pytest.mark.requires_program("chromium")
@pytest.mark.parametrize("prop, expected", [("material.color", "blue"), ("color", "red")])
def test_meshcat_keyframes_material_color_but_not_color(tmp_path, prop, expected):
    """The colour track record_replay relies on: a red box keyframed blue from frame 0.

    Blue at frames 0 and 30, so the box is blue whenever the page is captured (Chromium takes
    the screenshot once the page has loaded, anywhere in the animation) if the track works.
    """
    import importlib.util

    from pydrake.geometry import Box, Meshcat, MeshcatAnimation, MeshcatParams, Rgba
    from matplotlib import image
    spec = importlib.util.spec_from_file_location("check_replay", CHECK_REPLAY)
    check_replay = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(check_replay)
    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    meshcat.SetObject("/box", Box(1, 1, 1), Rgba(1, 0, 0, 1))
    meshcat.SetCameraPose(np.array([2.5, 2.5, 2.5]), np.zeros(3))
    animation = MeshcatAnimation(30)
    size = 3 if prop == "material.color" else 4
    animation.SetProperty(0, "/box/<object>", prop, [0.0, 0.0, 1.0, 1.0][:size])
    animation.SetProperty(30, "/box/<object>", prop, [0.0, 0.0, 1.0, 1.0][:size])
    meshcat.SetAnimation(animation)
    page, shot = tmp_path / "box.html", tmp_path / "box.png"
    page.write_text(meshcat.StaticHtml())
    check_replay.run_browser(check_replay.find_browser(None), page, shot, size=(640, 400),
                             wait_ms=BROWSER_WAIT_MS, timeout=BROWSER_TIMEOUT_S)
    r, g, b = image.imread(str(shot))[200, 320, :3]
    assert (b > 2 * r) if expected == "blue" else (r > 2 * b), (prop, r, g, b)


def test_cli_meshcat_flag_writes_replay_html(tmp_path, capsys):
    from cdpr_drake import cli
    scenario = str(REPO / "scenarios" / "cogiro_pick_and_place.yaml")
    short = ["--scenario-text", "{duration: 0.2}"]
    assert cli.main(["simulate", scenario, *short, "--controller", "pd", "--meshcat",
                     "--out", str(tmp_path / "with")]) == 0
    assert cli.main(["simulate", scenario, *short, "--controller", "pd",
                     "--out", str(tmp_path / "without")]) == 0
    assert 'id="cdpr-legend"' in (tmp_path / "with" / "replay.html").read_text()
    assert not (tmp_path / "without" / "replay.html").exists()
    assert cli.main(["compare", scenario, *short, "--controllers", "pd", "feedforward",
                     "--meshcat", "--out", str(tmp_path / "cmp")]) == 0
    assert all((tmp_path / "cmp" / n / "replay.html").is_file() for n in ("pd", "feedforward"))


def test_colours_span_the_run_tensions_and_the_legend_marks_the_limits(model, tmp_path):
    """CoGiRo's 150-1150 N on 0-5000 N limits: the ramp spans 150-1150 N (the lowest cable blue,
    the highest red), and the legend says where t_min and t_max lie."""
    logs = synthetic_logs(model)
    t, tensions = logs["tensions"]
    logs["tensions"] = (t, 150.0 + tensions / 5.0)  # 150 -> 1150 N
    frames = sample_frames(model, logs, frame_rate=10)
    assert frames.tension_range == pytest.approx((150.0, 1150.0))
    np.testing.assert_allclose(frames.colors[0], tension_colors(np.zeros(8), (0, 1)))   # blue
    np.testing.assert_allclose(frames.colors[-1], tension_colors(np.ones(8), (0, 1)))   # red
    html = record_replay(model, logs, tmp_path / "replay.html", frame_rate=10).read_text()
    assert "150 N" in html and "1150 N (this run's range)" in html
    assert "t_min = 0 N (below the scale)" in html and "t_max = 5000 N (above the scale)" in html
    # a run through its limits shows them as ticks on the ramp
    logs["tensions"] = (t, -100.0 + tensions * 1.1)
    html = record_replay(model, logs, tmp_path / "over.html", frame_rate=10).read_text()
    assert "t_min = 0 N (tick)" in html and "t_max = 5000 N (tick)" in html
    assert html.count('title="t_m') == 2
