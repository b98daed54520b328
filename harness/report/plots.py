"""PNG figures of a closed-loop run, laid out like the paper's Fig. 2."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..cosim.results import PLOT_ROWS, Result  # noqa: E402
from .figure_files import figure_files  # noqa: E402


def _columns(result: Result, component: str, names: list[str]) -> list[str]:
    return [f"{component}.{n}" for n in names if f"{component}.{n}" in result]


def _indexed(result: Result, component: str, stem: str) -> list[str]:
    return [c for c in result.columns if c.startswith(f"{component}.{stem}[")]


def _finish(fig, axes, title: str, what: str, path: Path) -> Path:
    """Grid and legend on every panel, "title: what" over the first, then save and close."""
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[0].set_title(f"{title}: {what}" if title else what)
    return save_figure(fig, path, dpi=110)


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Lay out ``fig``, write it as PNG to ``path`` (creating its folder) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_pose(result: Result, path: Path, title: str = "") -> Path:
    """Pose x, y, phi with their references (dashed), and the joint angles."""
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
    t = result.time
    for act, ref, label in (("plant.x", "reference.x_ref", "x"), ("plant.y", "reference.y_ref", "y")):
        line, = ax1.plot(t, result[act], label=f"{label} [m]")
        if ref in result:
            ax1.plot(t, result[ref], "--", color=line.get_color(), lw=1, label=f"{label}_ref")
    ax1.set_ylabel("position [m]")
    line, = ax2.plot(t, [math.degrees(v) for v in result["plant.phi"]], label="phi")
    if "reference.phi_ref" in result:
        ax2.plot(t, [math.degrees(v) for v in result["reference.phi_ref"]], "--", color=line.get_color(), lw=1,
                 label="phi_ref")
    ax2.set_ylabel("body angle [deg]")
    for c in _indexed(result, "plant", "theta"):
        ax3.plot(t, [math.degrees(v) for v in result[c]], label=c.split(".", 1)[1])
    ax3.set_ylabel("joint angles [deg]")
    ax3.set_xlabel("time [s]")
    return _finish(fig, (ax1, ax2, ax3), title, "pose states", path)


def plot_velocities(result: Result, path: Path, title: str = "") -> Path:
    """Linear velocities, body rate and joint rates."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    t = result.time
    for c in _columns(result, "plant", ["vx", "vy"]):
        ax1.plot(t, result[c], label=c.split(".", 1)[1])
    ax1.set_ylabel("velocity [m/s]")
    for c in _columns(result, "plant", ["omega"]) + _indexed(result, "plant", "theta_dot"):
        ax2.plot(t, result[c], label=c.split(".", 1)[1])
    ax2.set_ylabel("angular rate [rad/s]")
    ax2.set_xlabel("time [s]")
    return _finish(fig, (ax1, ax2), title, "velocity states", path)


def plot_inputs(result: Result, path: Path, title: str = "") -> Path:
    """The control inputs: thrusts and the third input (u_Nd or tau_a)."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    t = result.time
    thrusts = _indexed(result, "controller", "f") + _columns(result, "controller", ["u_Ns"])
    for c in thrusts:
        ax1.plot(t, result[c], label=c.split(".", 1)[1])
    ax1.set_ylabel("thrust [N]")
    for c, unit in (("controller.u_Nd", "N"), ("controller.tau_a", "rad/s2")):
        if c in result:
            ax2.plot(t, result[c], label=c.split(".", 1)[1])
            ax2.set_ylabel(f"{c.split('.', 1)[1]} [{unit}]")
    ax2.set_xlabel("time [s]")
    return _finish(fig, (ax1, ax2), title, "control input", path)


def plot_path(result: Result, path: Path, title: str = "") -> Path:
    """Reference vs actual path in the plane, and phi vs phi_ref over time."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.8))
    ax1.plot(result["reference.x_ref"], result["reference.y_ref"], "--", color="k", lw=1, label="reference")
    ax1.plot(result["plant.x"], result["plant.y"], label="actual")
    ax1.plot(result["plant.x"][:1], result["plant.y"][:1], "o", label="start")
    ax1.set_xlabel("x [m]")
    ax1.set_ylabel("y [m]")
    ax1.set_aspect("equal", adjustable="datalim")
    t = result.time
    ax2.plot(t, [math.degrees(v) for v in result["reference.phi_ref"]], "--", color="k", lw=1, label="phi_ref")
    ax2.plot(t, [math.degrees(v) for v in result["plant.phi"]], label="phi")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("body angle [deg]")
    return _finish(fig, (ax1, ax2), title, "reference vs actual path", path)


def plot_all(result: Result, out_dir: Path, stem: str, tracking: bool, title: str = "") -> list[Path]:
    """Write ``stem_pose.png``, ``stem_velocities.png``, ``stem_inputs.png`` (and ``stem_path.png``
    for tracking) into ``out_dir``; returns the files written."""
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    result = result.thinned(PLOT_ROWS)
    drawers = (plot_pose, plot_velocities, plot_inputs, plot_path)  # in the order of figure_files
    return [draw(result, path, title) for draw, path in zip(drawers, figure_files(out_dir, stem, tracking))]
