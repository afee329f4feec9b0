"""Figures in the manner of the seed paper's Figs. 6-10 (matplotlib, Agg backend)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .report import COLUMN_TITLES, write_atomic


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")  # files only: no display on CI or servers
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    write_atomic(path, buffer.getvalue())


def tracking_errors(name: str, logs: dict, path: Path) -> None:
    """Figs. 6, 7, 9: position and velocity tracking errors of P per axis (true values)."""
    plt = _pyplot()
    t, pose = logs["pose"]
    _, pose_d = logs["pose_desired"]
    _, twist = logs["twist"]
    _, twist_d = logs["twist_desired"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for k, axis in enumerate("xyz"):
        axes[0].plot(t, 1e3 * (pose_d[:, k] - pose[:, k]), label=f"e_{axis}")
        axes[1].plot(t, 1e3 * (twist_d[:, k] - twist[:, k]), label=f"de_{axis}")
    axes[0].set_ylabel("position error [mm]")
    axes[1].set_ylabel("velocity error [mm/s]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=3, fontsize=8)
    fig.suptitle(f"Tracking errors in operational space: {COLUMN_TITLES.get(name, name)}")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def motor_torques(name: str, logs: dict, path: Path) -> None:
    """Fig. 8: the control input signals tau_m."""
    plt = _pyplot()
    t, tau = logs["motor_torque"]
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(tau.shape[1]):
        ax.plot(t, tau[:, i], lw=0.8, label=f"tau_{i + 1}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("motor torque [N m]")
    ax.grid(True, alpha=0.3)
    ax.legend(ncol=4, fontsize=7)
    ax.set_title(f"Control input signals: {COLUMN_TITLES.get(name, name)}")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def parameter_estimates(logs: dict, num_cables: int, truth: dict, path: Path) -> None:
    """Fig. 10: estimated mass, COM (platform frame) and friction, true values dashed.

    ``truth`` holds arrays over the log's times: "mass" (N,), "com" (N, 3), "dry" (m,), "viscous" (m,).
    """
    plt = _pyplot()
    t, theta = logs["parameter_estimates"]
    m = num_cables
    mass = theta[:, 2 * m]
    _, pose = logs["pose"]
    from .kinematics import rotation
    com = np.array([rotation(o).T @ md for o, md in zip(pose[:, 3:6], theta[:, 2 * m + 1:2 * m + 4])])
    com /= np.maximum(mass, 1e-9)[:, None]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    axes[0, 0].plot(t, mass, label="estimate")
    axes[0, 0].plot(t, truth["mass"], "k--", label="truth")
    axes[0, 0].set_ylabel("mass [kg]")
    for k, axis in enumerate("xyz"):
        line, = axes[0, 1].plot(t, com[:, k], label=f"delta_{axis}")
        axes[0, 1].plot(t, truth["com"][:, k], "--", color=line.get_color())
    axes[0, 1].set_ylabel("COM from P, platform frame [m]")
    for i in range(m):
        line, = axes[1, 0].plot(t, theta[:, i], lw=0.8)
        axes[1, 0].axhline(truth["dry"][i], ls="--", lw=0.6, color=line.get_color())
        line, = axes[1, 1].plot(t, theta[:, m + i], lw=0.8)
        axes[1, 1].axhline(truth["viscous"][i], ls="--", lw=0.6, color=line.get_color())
    axes[1, 0].set_ylabel("dry friction F_s [N m]")
    axes[1, 1].set_ylabel("viscous friction F_v [N m s/rad]")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    axes[0, 1].legend(fontsize=8, ncol=3)
    fig.suptitle("Parameter estimations (dashed: truth)")
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)
