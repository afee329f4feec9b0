"""A 3-D replay of a run: a self-contained Meshcat HTML page (frame, platform, pallet, cables).

`record_replay` draws the robot in a headless Drake Meshcat (localhost, no browser needed),
keyframes the logged motion into a MeshcatAnimation and writes ``Meshcat.StaticHtml()``: one
file that any browser opens offline (drag the time slider under "Open Controls").

Scene tree (all under ``/cdpr``):
    frame/post_i, frame/beam_i   vertical posts under each exit point a_i, top beams between them
    exit_points/i                a sphere at each a_i
    platform                     keyframed pose of P; its child ``body`` is the bounding box of
                                 the attachment points b_i (CoGiRo: the 1 m cube, bottom face at P)
    platform/pallet              the payload box at the payload COM, visible while carried
                                 (absent if the logs never carry a payload)
    cables/i                     a unit cylinder, keyframed transform + "scale" from a_i to B_i;
                                 ``cables/i/<object>`` keyframes ``material.color`` by tension

Line segments can't be keyframed, hence the cylinders. A colour track works: MeshcatAnimation
stores ``SetProperty(frame, ".../<object>", "material.color", [r, g, b])`` as a three.js track
``.material.color`` on the mesh, which three.js interpolates. Not ``"color"``: that name is
only a live set_property shortcut and does nothing in an animation (Drake issue #20879). Both
checked in headless Chromium 156 with drake 1.51.1 (tests/test_replay.py keeps checking it).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from pathlib import Path

import numpy as np

from .. import kinematics
from ..results import report
from ..model import CdprModel

#: Signals `record_replay` reads (RunResult.logs names); "payload" is optional.
REQUIRED_SIGNALS = ("pose", "tensions")

ROOT = "/cdpr"
PALLET_SIZE = (1.2, 0.8, 0.3)  # m, the pallet of the seed paper's task (scenario payload.box)
CABLE_RADIUS = 0.04  # m, drawn (the real cable is 4 mm: invisible at the frame's 15 m scale)
LOW_COLOR = np.array([0.1, 0.3, 1.0])   # blue, at t_min
HIGH_COLOR = np.array([1.0, 0.1, 0.05])  # red, at t_max


class ReplayError(ValueError):
    """The logs can't be replayed (missing signal, wrong shape, nothing finite); says which."""


def _signal(logs: dict, name: str, width: int | None) -> tuple[np.ndarray, np.ndarray]:
    if name not in logs:
        raise ReplayError(f"logs: signal {name!r} missing (have {sorted(logs)}); "
                          f"a replay needs {list(REQUIRED_SIGNALS)} (and optionally 'payload')")
    try:
        times, values = logs[name]
        times = np.asarray(times, dtype=float)
        values = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as e:
        raise ReplayError(f"logs[{name!r}]: a (times (N,), values (N, k)) pair required ({e})") \
            from None
    if times.ndim != 1 or values.ndim != 2 or values.shape[0] != times.shape[0]:
        raise ReplayError(f"logs[{name!r}]: times {times.shape} and values {values.shape} given; "
                          "(N,) and (N, k) required")
    if width is not None and values.shape[1] != width:
        raise ReplayError(f"logs[{name!r}]: {values.shape[1]} columns given, {width} required")
    if times.size == 0:
        raise ReplayError(f"logs[{name!r}]: no samples")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        raise ReplayError(f"logs[{name!r}]: sample times must be finite and non-decreasing")
    return times, values


def _at(times: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The sample nearest each of ``t`` (no interpolation: Euler angles may wrap, the payload
    mass is a step on the frame scale; at 1 kHz logging the nearest sample is 0.5 ms away)."""
    right = np.clip(np.searchsorted(times, t), 0, times.size - 1)
    left = np.maximum(right - 1, 0)
    index = np.where(np.abs(times[left] - t) <= np.abs(times[right] - t), left, right)
    return values[index]


def _z_to(direction: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions [w x y z] of the shortest rotation taking e_z to ``direction``.

    A cylinder is symmetric end for end, so d and -d are both fine: d is flipped to d_z >= 0,
    which keeps w = 1 + d_z >= 1 away from the antipodal singularity.
    """
    d = direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    d = np.where(d[..., 2:3] < 0, -d, d)
    q = np.stack([1.0 + d[..., 2], -d[..., 1], d[..., 0], np.zeros(d.shape[:-1])], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def tension_colors(tensions, tension_range) -> np.ndarray:
    """(..., 3) RGB of tensions on the blue (t_min) to red (t_max) ramp; clipped to the range."""
    t_min, t_max = tension_range
    s = np.clip((np.asarray(tensions, dtype=float) - t_min) / (t_max - t_min), 0.0, 1.0)
    s = np.nan_to_num(s, nan=0.0)
    return LOW_COLOR + s[..., None] * (HIGH_COLOR - LOW_COLOR)


def _platform_box(model: CdprModel) -> tuple[np.ndarray, np.ndarray]:
    """(size, centre) in the platform frame: the bounding box of the b_i, at least 5 cm thick."""
    b = model.attachment_points
    low, high = b.min(axis=0), b.max(axis=0)
    size = high - low
    size = np.maximum(size, max(0.05, 0.1 * float(size.max())))
    return size, 0.5 * (low + high)


def _frame_loop(a: np.ndarray) -> np.ndarray:
    """Indices of the exit points in angular order about their centroid (the top of the frame)."""
    c = a[:, :2] - a[:, :2].mean(axis=0)
    return np.argsort(np.arctan2(c[:, 1], c[:, 0]))


class _QuietDrakeLog:
    """Silences pydrake's "Meshcat listening for connections at ..." while in the block."""

    def __enter__(self):
        self._logger = logging.getLogger("drake")
        self._level = self._logger.level
        self._logger.setLevel(logging.WARNING)

    def __exit__(self, *exc):
        self._logger.setLevel(self._level)


def headless_meshcat():
    """A Meshcat server on localhost without its stats plot, for a `StaticHtml` page."""
    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams()
    params.host = "localhost"
    params.show_stats_plot = False
    with _QuietDrakeLog():
        return Meshcat(params)


def view_frame(meshcat, exit_points) -> None:
    """The camera on the whole frame, from a front-left corner above the workspace."""
    lo, hi = exit_points.min(axis=0), exit_points.max(axis=0)
    centre = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.4 * hi[2]])
    extent = float(np.linalg.norm(hi[:2] - lo[:2]))
    meshcat.SetCameraPose(centre + np.array([-0.4, -0.62, 0.33]) * extent, centre)


def _legend(tension_range, limits, start: float, end: float, frame_rate: float) -> str:
    """A small HTML overlay: what the page is, the tension colour ramp over ``tension_range``
    and where the cable limits ``limits`` = (t_min, t_max) lie on it (a tick on the ramp when
    within it, else said in words)."""
    lo = "rgb({:.0f},{:.0f},{:.0f})".format(*(255 * LOW_COLOR))
    hi = "rgb({:.0f},{:.0f},{:.0f})".format(*(255 * HIGH_COLOR))
    t_lo, t_hi = tension_range
    ticks, words = "", []
    for value, name in zip(limits, ("t_min", "t_max")):
        where = (value - t_lo) / (t_hi - t_lo)
        if 0.0 <= where <= 1.0:
            ticks += (f'<span title="{name}" style="position:absolute;left:{100 * where:.1f}%;top:-3px;'
                      'width:2px;height:16px;background:black"></span>')
            words.append(f"{name} = {value:g} N (tick)")
        else:
            words.append(f"{name} = {value:g} N ({'below' if where < 0 else 'above'} the scale)")
    return (
        '<div id="cdpr-legend" style="position:fixed;left:10px;bottom:10px;padding:6px 10px;'
        'background:rgba(255,255,255,0.85);font:13px sans-serif;border-radius:4px">'
        f'cdpr_drake replay of log time {start:.2f} to {end:.2f} s at {frame_rate:g} '
        'frames/s (Open Controls &rarr; animation: play, pause, scrub)<br>cable tension '
        f'{t_lo:.0f} N <span style="display:inline-block;position:relative;width:160px;height:10px;'
        f'vertical-align:middle;background:linear-gradient(to right,{lo},{hi})">{ticks}</span> '
        f'{t_hi:.0f} N (this run\'s range)<br>limits: {", ".join(words)}</div>\n')


@dataclasses.dataclass(frozen=True)
class ReplayFrames:
    """The logs sampled at the animation's frames (n frames, m cables), base frame.

    Attributes: times (n,) log times of the frames [s]; rotation (n, 3, 3) Q; position (n, 3) P;
    cable_centre (n, m, 3), cable_quaternion (n, m, 4) [w x y z] taking e_z along the cable,
    cable_length (n, m): the unit cylinder's pose and z scale from a_i to B_i = p + Q b_i;
    colors (n, m, 3) RGB of the tensions; tension_range (t_lo, t_hi) [N] the colour ramp's ends;
    carried (n,) payload mass > 0; pallet_com (3,) the payload COM in the platform frame (at
    its largest mass), None if never carried.
    """

    times: np.ndarray
    rotation: np.ndarray
    position: np.ndarray
    cable_centre: np.ndarray
    cable_quaternion: np.ndarray
    cable_length: np.ndarray
    colors: np.ndarray
    tension_range: tuple
    carried: np.ndarray
    pallet_com: np.ndarray | None


def sample_frames(model: CdprModel, logs: dict, *, frame_rate: float = 30.0,
                  tension_range: tuple[float, float] | None = None) -> ReplayFrames:
    """Samples ``logs`` every 1/frame_rate s (the sample nearest each frame time).

    Frames run from the later of the pose and tension logs' first samples to the earlier of
    their last samples, and stop before the first non-finite pose or tension sample (a failed
    run's logs end in one). The colours span ``tension_range`` (default: the lowest and highest
    tension replayed, `run_tension_range`). Raises `ReplayError` naming the signal or argument
    at fault.
    """
    try:
        frame_rate = float(frame_rate)
    except (TypeError, ValueError):
        frame_rate = math.nan
    if not (math.isfinite(frame_rate) and frame_rate > 0):
        raise ReplayError(f"frame_rate: {frame_rate!r} given; a positive number required")
    m = model.num_cables
    pose_t, pose = _signal(logs, "pose", 6)
    ten_t, ten = _signal(logs, "tensions", m)
    payload = _signal(logs, "payload", None) if "payload" in logs else None
    if payload is not None and payload[1].shape[1] < 4:
        raise ReplayError(f"logs['payload']: {payload[1].shape[1]} columns given; at least 4 "
                          "(mass, mass times COM) required")

    end = min(pose_t[-1], ten_t[-1])
    for name, times, values in (("pose", pose_t, pose), ("tensions", ten_t, ten)):
        bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
        if bad.size:
            if bad[0] == 0:
                raise ReplayError(f"logs[{name!r}]: the first sample is already non-finite; "
                                  "nothing to replay")
            end = min(end, times[bad[0] - 1])
    start = max(pose_t[0], ten_t[0])
    if end < start:
        raise ReplayError(f"logs: pose and tensions do not overlap in time "
                          f"([{pose_t[0]}, {pose_t[-1]}] vs [{ten_t[0]}, {ten_t[-1]}] s)")
    n_frames = int(math.floor((end - start) * frame_rate + 1e-9)) + 1
    t = start + np.arange(n_frames) / frame_rate

    x = _at(pose_t, pose, t)
    Q = kinematics.rotations(x[:, 3:6])
    p = x[:, 0:3]
    B = p[:, None, :] + np.einsum("nij,mj->nmi", Q, model.attachment_points)
    a = model.exit_points
    vec = a[None, :, :] - B
    length = np.linalg.norm(vec, axis=-1)
    quaternion = _z_to(np.where(length[..., None] > 1e-9, vec, [0.0, 0.0, 1.0]))
    t_lo, t_hi = (run_tension_range(ten[(ten_t >= start) & (ten_t <= end)]) if tension_range is None
                  else _tension_range(tension_range))
    colors = tension_colors(_at(ten_t, ten, t), (t_lo, t_hi))
    carried = np.zeros(n_frames, dtype=bool)
    pallet_com = None
    if payload is not None:
        pay = _at(payload[0], payload[1], t)
        carried = np.isfinite(pay[:, 0]) & (pay[:, 0] > 0)
        if carried.any():
            k = int(np.argmax(np.where(carried, pay[:, 0], -np.inf)))
            pallet_com = pay[k, 1:4] / pay[k, 0]
    return ReplayFrames(t, Q, p, 0.5 * (a[None, :, :] + B), quaternion, length, colors,
                        (t_lo, t_hi), carried, pallet_com)


def run_tension_range(tensions) -> tuple[float, float]:
    """(lowest, highest) finite tension of a run [N], the colour ramp that tells its cables
    apart (CoGiRo's 150-1150 N on its 0-5000 N limits would all be the same blue); widened to
    1 N when the tensions hardly vary, (0, 1) when none is finite."""
    finite = np.asarray(tensions, dtype=float)
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return 0.0, 1.0
    lo, hi = float(finite.min()), float(finite.max())
    if hi - lo < 1.0:
        centre = 0.5 * (lo + hi)
        lo, hi = centre - 0.5, centre + 0.5
    return lo, hi


def _tension_range(tension_range) -> tuple[float, float]:
    try:
        t_lo, t_hi = (float(v) for v in tension_range)
    except (TypeError, ValueError):
        t_lo = t_hi = math.nan
    if not (math.isfinite(t_lo) and math.isfinite(t_hi) and t_lo < t_hi):
        raise ReplayError(f"tension_range: {tension_range!r} given; finite (t_min, t_max) with "
                          "t_min < t_max required")
    return t_lo, t_hi


def record_replay(model: CdprModel, logs: dict, path, *, frame_rate: float = 30.0,
                  tension_range: tuple[float, float] | None = None,
                  pallet_size=PALLET_SIZE) -> Path:
    """Writes a self-contained 3-D replay (Meshcat StaticHtml) of a run's logs to ``path``.

    Args:
        model: the robot (exit points a_i, attachment points b_i, tension limits).
        logs: signal name -> (times (N,), values (N, k)), as `RunResult.logs`: "pose" (6, the
            true pose [x y z phi theta psi]) and "tensions" (m) are required; "payload" (10,
            column 0 the carried mass, columns 1-3 mass times its COM in the platform frame)
            shows the pallet, a box at the payload COM, while the mass is > 0.
        path: the .html file to write (atomically: a temporary file, then os.replace).
        frame_rate: animation frames per second of log time (the logs are sampled at it).
        tension_range: (low, high) [N] of the cable colour ramp, blue to red; default the
            run's own range (`run_tension_range`). The legend marks the model's t_min, t_max.
        pallet_size: (x, y, z) [m] of the pallet box (the scenario's ``payload.box``).

    See `sample_frames` for the frames and the errors (`ReplayError`, a ValueError, naming
    the signal or argument). Returns ``Path(path)``. A 60 s run at 30 frames/s: about 0.8 s
    and 6 MB (2.2 MB of it Meshcat's viewer code).
    """
    path = Path(path)
    size = np.asarray(pallet_size, dtype=float)
    if size.shape != (3,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise ReplayError(f"pallet_size: {pallet_size!r} given; 3 positive lengths [m] required")
    frames = sample_frames(model, logs, frame_rate=frame_rate, tension_range=tension_range)
    frame_rate = float(frame_rate)
    t, a = frames.times, model.exit_points

    meshcat = headless_meshcat()
    try:
        _static_scene(meshcat, a)
        _moving_parts(meshcat, model, frames, size)
        animation = _animation(frames, frame_rate, model.num_cables)
        animation.set_autoplay(True)
        meshcat.SetAnimation(animation)
        view_frame(meshcat, a)
        html = meshcat.StaticHtml()
    finally:
        del meshcat
    marker = "</body>"
    legend = _legend(frames.tension_range, (float(model.tension_min.min()), float(model.tension_max.max())),
                     float(t[0]), float(t[-1]), frame_rate)
    html = html.replace(marker, legend + marker, 1) if marker in html else html + legend
    report.write_atomic(path, html)  # temp file + os.replace; mode 0666 & ~umask
    return path


def _static_scene(meshcat, a) -> None:
    """The replay's static scene: posts, top beams and the exit points ``a``."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.geometry import Box, Cylinder, Rgba, Sphere
    from pydrake.math import RigidTransform
    grey = Rgba(0.55, 0.55, 0.6, 1.0)
    for i, ai in enumerate(a):
        if ai[2] > 0:
            meshcat.SetObject(f"{ROOT}/frame/post_{i}", Box(0.12, 0.12, ai[2]), grey)
            meshcat.SetTransform(f"{ROOT}/frame/post_{i}",
                                 RigidTransform([ai[0], ai[1], 0.5 * ai[2]]))
        meshcat.SetObject(f"{ROOT}/exit_points/{i}", Sphere(0.12), Rgba(0.1, 0.1, 0.1, 1.0))
        meshcat.SetTransform(f"{ROOT}/exit_points/{i}", RigidTransform(ai))
    loop = _frame_loop(a)
    for k in range(len(loop)):
        a0, a1 = a[loop[k]], a[loop[(k + 1) % len(loop)]]
        d = a1 - a0
        span = float(np.linalg.norm(d))
        if span < 1e-6:
            continue
        meshcat.SetObject(f"{ROOT}/frame/beam_{k}", Cylinder(0.05, span), grey)
        meshcat.SetTransform(f"{ROOT}/frame/beam_{k}", RigidTransform(
            Quaternion(_z_to(d)), 0.5 * (a0 + a1)))


def _moving_parts(meshcat, model: CdprModel, frames, size) -> None:
    """The platform, the pallet (box ``size``) and the cables at the first frame."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.geometry import Box, Cylinder, Rgba
    from pydrake.math import RigidTransform, RotationMatrix
    Q, p, mid, cable_q = frames.rotation, frames.position, frames.cable_centre, frames.cable_quaternion
    length, colors, carried, pallet_com = frames.cable_length, frames.colors, frames.carried, frames.pallet_com
    body, centre = _platform_box(model)
    meshcat.SetObject(f"{ROOT}/platform/body", Box(*body), Rgba(0.85, 0.6, 0.2, 0.9))
    meshcat.SetTransform(f"{ROOT}/platform/body", RigidTransform(centre))
    if pallet_com is not None:
        meshcat.SetObject(f"{ROOT}/platform/pallet", Box(*size),
                          Rgba(0.55, 0.4, 0.25, 1.0))
        meshcat.SetTransform(f"{ROOT}/platform/pallet", RigidTransform(pallet_com))
        meshcat.SetProperty(f"{ROOT}/platform/pallet", "visible", bool(carried[0]))
    meshcat.SetTransform(f"{ROOT}/platform", RigidTransform(RotationMatrix(Q[0]), p[0]))
    for i in range(model.num_cables):  # frame 0 also without the animation
        meshcat.SetObject(f"{ROOT}/cables/{i}", Cylinder(CABLE_RADIUS, 1.0),
                          Rgba(*colors[0, i], 1.0))
        meshcat.SetTransform(f"{ROOT}/cables/{i}",
                             RigidTransform(Quaternion(cable_q[0, i]), mid[0, i]))
        meshcat.SetProperty(f"{ROOT}/cables/{i}", "scale", [1.0, 1.0, float(length[0, i])])


def _animation(frames, frame_rate: float, m: int):
    """The MeshcatAnimation of the platform, the cables and the pallet's visibility."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.geometry import MeshcatAnimation
    from pydrake.math import RigidTransform, RotationMatrix
    Q, p, mid, cable_q = frames.rotation, frames.position, frames.cable_centre, frames.cable_quaternion
    length, colors, carried, pallet_com = frames.cable_length, frames.colors, frames.carried, frames.pallet_com
    animation = MeshcatAnimation(frame_rate)
    for k in range(frames.times.size):
        animation.SetTransform(k, f"{ROOT}/platform",
                               RigidTransform(RotationMatrix(Q[k]), p[k]))
        for i in range(m):
            node = f"{ROOT}/cables/{i}"
            animation.SetTransform(k, node, RigidTransform(Quaternion(cable_q[k, i]),
                                                           mid[k, i]))
            animation.SetProperty(k, node, "scale", [1.0, 1.0, float(length[k, i])])
            animation.SetProperty(k, node + "/<object>", "material.color",
                                  colors[k, i].tolist())
    if pallet_com is not None:  # a boolean track is stepwise: keyframe the changes only
        for k in np.flatnonzero(np.diff(carried.astype(int), prepend=-1)):
            animation.SetProperty(int(k), f"{ROOT}/platform/pallet", "visible",
                                  bool(carried[k]))
    return animation


def main(argv=None) -> int:
    """Times a replay of a simulated scenario: python -m cdpr_drake.experiment.replay SCENARIO OUT.html."""
    import argparse

    from ..config import load_scenario
    from . import simulate
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("scenario")
    parser.add_argument("out")
    parser.add_argument("--controller", default="pd")
    parser.add_argument("--scenario-text", action="append", default=[])
    parser.add_argument("--frame-rate", type=float, default=30.0)
    args = parser.parse_args(argv)
    run = simulate(load_scenario(args.scenario, overrides=args.scenario_text),
                   controller=args.controller, keep_diagram=True)
    start = time.perf_counter()
    out = record_replay(run.handles.model, run.logs, args.out, frame_rate=args.frame_rate)
    print(f"{out}: {out.stat().st_size / 1e6:.2f} MB in {time.perf_counter() - start:.2f} s "
          f"({run.sim_time_s:.1f} s simulated, {run.status})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
