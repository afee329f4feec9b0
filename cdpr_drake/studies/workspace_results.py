"""The files and figures of a wrench-feasible workspace analysis (`workspace`), and the
analysis of a scenario's robot with them: ``cdpr-drake workspace SCENARIO --out DIR``.

`run` writes the results folder: ``workspace.npz`` and ``poses.csv`` (every pose),
``summary.json``, horizontal slices as PNG heat maps of the capacity margin with the
scenario's path drawn over them (`plot_slice`), and ``workspace.html``, a Meshcat point cloud
of the feasible positions coloured by margin (`write_point_cloud`). With several workers the
grid's chunks run in the sweep's process pool.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..experiment.progress import ProgressBar
from ..workspace import RequiredWrenches, WorkspaceResult, analyze, feasible, static_wrench

#: Below this many pose-wrench checks (~10 s on one core) `run` does not start a pool: a
#: worker process takes 1-3 s to start.
POOL_MIN_CHECKS = 3_000_000


def write_tables(result: WorkspaceResult, out) -> None:
    """``workspace.npz`` (the grid, per position and per orientation) and ``poses.csv`` (one
    row per pose done: x y z phi theta psi, margin [N], largest payload [kg], feasible)."""
    from pathlib import Path

    from ..results.report import write_atomic
    out = Path(out)
    x, y, z = result.axes
    arrays = dict(x=x, y=y, z=z, orientations=result.orientations, margin_n=result.margin,
                  payload_kg=result.payload, feasible=result.feasible, done=result.done,
                  margin_by_orientation_n=result.margin_by_orientation,
                  payload_by_orientation_kg=result.payload_by_orientation,
                  step_m=result.step, tolerance_n=result.tolerance, volume_m3=result.volume,
                  masses_kg=np.asarray(result.required.masses, dtype=float),
                  payload_com_m=np.asarray(result.required.payload_com, dtype=float),
                  dynamic_half_widths=np.asarray(result.required.dynamic, dtype=float))
    import io
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_atomic(out / "workspace.npz", buffer.getvalue())
    O = result.orientations
    grid = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1)
    keep = result.done
    pos = np.repeat(grid[keep], len(O), axis=0)
    rows = np.column_stack((pos, np.tile(O, (len(pos) // max(len(O), 1), 1)),
                            result.margin_by_orientation[keep].reshape(-1),
                            result.payload_by_orientation[keep].reshape(-1)))
    lines = ["x_m,y_m,z_m,phi_rad,theta_rad,psi_rad,margin_n,payload_kg,feasible"]
    lines += [",".join(f"{v:.6g}" for v in row) + f",{int(row[6] >= -result.tolerance)}"
              for row in rows]
    write_atomic(out / "poses.csv", "\n".join(lines) + "\n")


def path_positions(scenario, period: float = 0.1) -> np.ndarray:
    """(k, 3) positions of P along the scenario's desired trajectory, every ``period`` s."""
    from ..trajectory import Trajectory, Waypoint
    trajectory = Trajectory([Waypoint(w.time, w.pose) for w in scenario.trajectory])
    times = np.arange(trajectory.start_time, trajectory.end_time + 1e-9, period)
    return np.array([trajectory.evaluate(float(t))[0][:3] for t in times])


def slice_levels(path: np.ndarray | None, low, high) -> list[float]:
    """Default slice heights: the path's distinct heights where it rests or turns (at most
    six), else three levels across the box."""
    if path is not None and len(path):
        levels = np.unique(np.round(path[:, 2], 3))
        counts = np.array([(np.abs(path[:, 2] - h) < 5e-4).sum() for h in levels])
        flat = levels[counts >= 5]                       # heights it stays at for >= 0.5 s
        if 0 < len(flat) <= 6:
            return [float(h) for h in flat]
    return [float(low[2] + (high[2] - low[2]) * f) for f in (0.25, 0.5, 0.75)]


def plot_slice(model, result: WorkspaceResult, path, file, *, title: str) -> None:
    """A horizontal slice (``result`` of one z) as a PNG heat map of the capacity margin:
    infeasible positions grey, the exit points as triangles, the path's ground track dashed
    and its part at this height solid."""
    from ..results.plots import new_figure, save_figure
    x, y, z = result.axes
    margin = result.margin[:, :, 0].T
    feasible = result.feasible[:, :, 0].T
    fig = new_figure(8.2, 5.8)
    ax = fig.add_subplot()
    half = 0.5 * result.step
    extent = (x[0] - half, x[-1] + half, y[0] - half, y[-1] + half)
    ax.imshow(np.where(feasible, np.nan, 1.0), origin="lower", extent=extent, cmap="Greys",
              vmin=0.0, vmax=4.0, interpolation="nearest")
    top = max(float(np.nanmax(np.where(feasible, margin, np.nan), initial=1.0)), 1.0)
    image = ax.imshow(np.where(feasible, margin, np.nan), origin="lower", extent=extent,
                      cmap="viridis", vmin=0.0, vmax=top, interpolation="nearest")
    fig.colorbar(image, ax=ax, label="capacity margin [N]")
    a = model.exit_points
    ax.plot(a[:, 0], a[:, 1], "k^", markersize=7, label="cable exit points")
    if path is not None and len(path):
        ax.plot(path[:, 0], path[:, 1], "--", color="tab:red", lw=1.0, label="path (ground track)")
        here = np.where(np.abs(path[:, 2] - z[0]) < 0.5 * result.step, path[:, 1], np.nan)
        ax.plot(path[:, 0], here, "-", color="tab:red", lw=2.5, label=f"path at z = {z[0]:.2f} m")
    area = result.area()
    ax.set_title(f"{title}\nz = {z[0]:.2f} m: feasible area {area:.1f} m² "
                 f"({feasible.mean():.0%} of the slice)", fontsize=10)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=3, fontsize=8, frameon=False)
    save_figure(fig, file)


def _margin_colors(margin: np.ndarray, top: float, *, linear: bool = False) -> np.ndarray:
    """(N, 3) uint8 RGB of margins on matplotlib's viridis from 0 to ``top``; ``linear``: the
    sRGB values decoded to linear light (Meshcat's point colours are encoded to sRGB on
    display, so the cloud then shows viridis itself)."""
    from matplotlib import colormaps
    rgb = colormaps["viridis"](np.clip(margin / max(top, 1e-9), 0.0, 1.0))[:, :3]
    if linear:
        rgb = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    return np.round(255 * rgb).astype(np.uint8)


def write_point_cloud(model, result: WorkspaceResult, path, file, *, title: str) -> None:
    """A self-contained Meshcat page (``StaticHtml``): the feasible positions as a point
    cloud coloured by margin (viridis), the exit points and the path; the legend's id is the
    replay's, ``cdpr-legend``, so tools/check_replay.py checks it."""
    from pydrake.geometry import Rgba, Sphere
    from pydrake.math import RigidTransform
    from pydrake.perception import BaseField, Fields, PointCloud

    from ..experiment.replay import headless_meshcat, view_frame
    from ..results.report import write_atomic
    x, y, z = result.axes
    grid = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1)
    keep = result.feasible
    points = grid[keep]
    margin = result.margin[keep]
    top = float(margin.max()) if len(margin) else 1.0
    cloud = PointCloud(len(points), Fields(BaseField.kXYZs | BaseField.kRGBs))
    cloud.mutable_xyzs()[:] = points.T
    cloud.mutable_rgbs()[:] = _margin_colors(margin, top, linear=True).T
    meshcat = headless_meshcat()
    try:
        meshcat.SetObject("/cdpr/workspace", cloud, point_size=0.4 * result.step)
        for i, ai in enumerate(model.exit_points):
            meshcat.SetObject(f"/cdpr/exit_points/{i}", Sphere(0.12), Rgba(0.1, 0.1, 0.1, 1.0))
            meshcat.SetTransform(f"/cdpr/exit_points/{i}", RigidTransform(ai))
        if path is not None and len(path) > 1:
            meshcat.SetLine("/cdpr/path", np.asfortranarray(path.T), 3.0, Rgba(0.85, 0.1, 0.1, 1.0))
        view_frame(meshcat, model.exit_points)
        html = meshcat.StaticHtml()
    finally:
        del meshcat
    ramp = ",".join("rgb({},{},{})".format(*c) for c in _margin_colors(np.linspace(0, 1, 5), 1.0))
    legend = (
        '<div id="cdpr-legend" style="position:fixed;left:10px;bottom:10px;padding:6px 10px;'
        'background:rgba(255,255,255,0.85);font:13px sans-serif;border-radius:4px">'
        f'cdpr_drake wrench-feasible workspace: {title}; {len(points)} feasible positions '
        f'({result.volume:.1f} m³), path in red<br>capacity margin 0 N <span style="display:'
        f'inline-block;width:120px;height:10px;vertical-align:middle;background:linear-gradient('
        f'to right,{ramp})"></span> {top:.0f} N</div>\n')
    marker = "</body>"
    html = html.replace(marker, legend + marker, 1) if marker in html else html + legend
    write_atomic(file, html)


def required_text(required: RequiredWrenches) -> str:
    lo, hi = required.masses
    text = f"payload {lo:g}-{hi:g} kg at {list(required.payload_com)} m"
    if any(required.dynamic):
        text += f", dynamic box ±{list(required.dynamic)} N, N m"
    return text


class PositionProgress(ProgressBar):
    """The progress of a workspace over its grid's positions, with the checks per minute."""

    def __init__(self, checks_per_position: float, enabled: bool):
        super().__init__("workspace", enabled)
        self.per_position, self.start = checks_per_position, time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        elapsed = time.perf_counter() - self.start
        rate = done * self.per_position / elapsed * 60 if elapsed > 0 else 0.0
        left = elapsed / done * (total - done) if done else float("nan")
        eta = f", ~{left:.0f} s left" if done < total and math.isfinite(left) else ""
        self.draw(done, total, f"{done}/{total} positions, {rate / 1e6:.1f} M checks/min{eta}   ")


def run(model, out, *, path=None, slices=None, progress: bool = False, workers: int = 1,
        **options) -> dict:
    """`workspace.analyze` plus its results folder ``out``: workspace.npz, poses.csv,
    summary.json, slice_z*.png (one per height of ``slices``, default `slice_levels`, on a
    grid of half the step) and workspace.html (the point cloud). ``path``: (k, 3) positions
    drawn over the slices and in the cloud (`path_positions`). ``workers`` > 1: the grid's
    chunks run in the sweep's process pool when it has over `POOL_MIN_CHECKS` checks.
    ``options``: `analyze`'s. Returns the summary (``partial`` true after Ctrl-C: the files
    then hold what was done)."""
    from pathlib import Path

    from ..experiment.sweep_runner import process_pool
    from ..results.report import write_json
    from ..workspace import frame_box, grid_axes
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: {workers!r} given; an integer >= 1 required")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    box = options.get("box") or frame_box(model)
    positions = np.prod([len(a) for a in grid_axes(*box, options.get("step", 0.25))])
    checks = positions * len(np.atleast_2d(options.get("orientations", ((0.0,) * 3,)))) * \
        options.get("required", RequiredWrenches()).count
    pool = process_pool(workers, max_tasks_per_child=1_000_000) \
        if workers > 1 and checks >= POOL_MIN_CHECKS else None
    bar = PositionProgress(checks / positions, progress)
    try:
        result = analyze(model, progress=bar, executor=pool, **options)
    finally:
        bar.finish()
        if pool is not None:
            pool.terminate()               # idle (done) or interrupted: its workers go
    write_tables(result, out)
    title = required_text(result.required)
    summary = _summary(result)
    if path is not None and len(path) and not result.interrupted:
        poses = np.column_stack((path, np.zeros((len(path), 3))))
        inside = np.ones(len(path), dtype=bool)
        for mass in result.required.masses:     # at rest, orientation 0, both ends of the range
            inside &= feasible(model, poses, static_wrench(model, poses, mass,
                                                           result.required.payload_com))
        summary["path_samples_feasible"] = [int(inside.sum()), len(inside)]
    if not result.interrupted:
        low = [a[0] for a in result.axes]
        high = [a[-1] for a in result.axes]
        for h in (slices if slices is not None else slice_levels(path, low, high)):
            opts = dict(options, step=result.step / 2,
                        box=((low[0], low[1], h), (high[0], high[1], h)))
            cut = analyze(model, **opts)
            name = f"slice_z{h:.2f}.png"
            plot_slice(model, cut, path, out / name, title=title)
            summary["slices"].append({"file": name, "z_m": float(h),
                                      "feasible_area_m2": cut.area()})
        write_point_cloud(model, result, path, out / "workspace.html", title=title)
    write_json(out / "summary.json", summary)
    return summary


def _summary(result) -> dict:
    """summary.json's fields of a `workspace.WorkspaceResult` (its slices added after)."""
    return {
        "volume_m3": result.volume, "positions": int(result.done.size),
        "positions_done": int(result.done.sum()), "feasible_positions": int(result.feasible.sum()),
        "orientations": result.orientations.tolist(), "step_m": result.step,
        "box_m": [[float(a[0]), float(a[-1])] for a in result.axes],
        "masses_kg": list(result.required.masses),
        "payload_com_m": list(result.required.payload_com),
        "dynamic_half_widths": list(result.required.dynamic),
        "wrenches_per_pose": result.required.count, "tolerance_n": result.tolerance,
        "checks": result.checks, "wall_time_s": result.wall_time_s,
        "checks_per_minute": result.checks / result.wall_time_s * 60 if result.wall_time_s else 0,
        "unusable_poses": result.unusable, "lp_failures": result.lp_failures,
        "partial": result.interrupted, "slices": []}
