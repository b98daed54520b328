"""The conventions drawing of the guide (docs/vehicle.png): frames, joint angles, thrust directions.

Run ``python -m harness.report.drawing [OUT.png]`` (or ``omnimav docs``) to draw it. The vehicle is drawn
by :mod:`omnimav_fmu.geometry`, the same helper the animation uses, so the
picture is the model's own geometry at an example configuration, not a sketch. ``omnimav docs``
regenerates the PNG; ``tests/commands/test_docs.py`` regenerates it and compares it with the committed
one pixel by pixel.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Arc, FancyArrowPatch  # noqa: E402

from omnimav_fmu import VehicleParams  # noqa: E402
from omnimav_fmu.geometry import Geometry, geometry  # noqa: E402

from .docs_reference import DOCS  # noqa: E402

DRAWING = DOCS / "vehicle.png"

#: The example configuration drawn: q = (x, y, phi, theta_1, theta_2) [m, m, rad, rad, rad].
EXAMPLE_Q = (0.0, 0.0, math.radians(15.0), math.radians(-40.0), math.radians(30.0))

#: Example thrusts f_1 and u_Ns [N] (arrow length scale below).
EXAMPLE_THRUSTS = (45.0, 35.0)
ARROW_SCALE = 0.012  # m per N

BODY_COLOR = "#34495e"
LINK_COLORS = ("#c0392b", "#2471a3", "#1e8449", "#7d3c98", "#b9770e", "#117a65", "#6e2c00", "#1b4f72")
THRUST_COLOR = "#e67e22"

DPI = 100


def arrow(ax, start: np.ndarray, end: np.ndarray, color: str, width: float = 1.6, style: str = "-|>",
          mutation: float = 14.0, zorder: int = 4) -> None:
    """A straight arrow from ``start`` to ``end`` in data coordinates."""
    ax.add_patch(FancyArrowPatch(tuple(start), tuple(end), arrowstyle=style, mutation_scale=mutation,
                                 color=color, lw=width, zorder=zorder, shrinkA=0, shrinkB=0))


def angle_arc(ax, centre: np.ndarray, radius: float, start: float, end: float, label: str, color: str,
              label_radius: float | None = None, label_angle: float | None = None) -> None:
    """An arc from angle ``start`` to ``end`` [rad, counter-clockwise from +x] with an arrow head."""
    lo, hi = (start, end) if end >= start else (end, start)
    ax.add_patch(Arc(tuple(centre), 2 * radius, 2 * radius, theta1=math.degrees(lo), theta2=math.degrees(hi),
                     color=color, lw=1.2, zorder=3))
    tip = centre + radius * np.array([math.cos(end), math.sin(end)])
    back = end - math.copysign(0.15, end - start)
    tail = centre + radius * np.array([math.cos(back), math.sin(back)])
    arrow(ax, tail, tip, color, width=1.2, mutation=10)
    mid = 0.5 * (start + end) if label_angle is None else label_angle
    r = label_radius if label_radius is not None else radius + 0.07
    ax.text(*(centre + r * np.array([math.cos(mid), math.sin(mid)])), label, color=color, ha="center",
            va="center", fontsize=11)


def draw_vehicle(ax, params: VehicleParams, geo: Geometry, thrusts: np.ndarray | None = None,
                 thrust_scale: float = ARROW_SCALE, alpha: float = 1.0, size: float = 1.0) -> list:
    """Draw body, links, joints, link CoMs, propellers and thrust arrows of one configuration.

    Parameters
    ----------
    ax
        Matplotlib axes (equal aspect expected).
    params
        Vehicle, for the structure (Type 2 draws the coupled-rotor module on link N).
    geo
        Geometry of one configuration (:func:`omnimav_fmu.geometry.geometry` of a single q).
    thrusts
        f_1..f_N [N]; arrows of length ``thrust_scale * f_i`` along e_i (none if None).
    thrust_scale
        Arrow length per newton [m/N].
    alpha
        Opacity of everything drawn.
    size
        Factor on line widths and marker sizes (points), for small-scale views such as animations.

    Returns
    -------
    list
        The artists added.
    """
    artists = []
    n = params.n_links
    body_pts = np.vstack([geo.joints, geo.joints[:1]]) if n > 2 else geo.joints
    artists += ax.plot(body_pts[:, 0], body_pts[:, 1], color=BODY_COLOR, lw=6 * size, solid_capstyle="round",
                       alpha=alpha, zorder=2)
    for j in geo.joints:
        artists += ax.plot([geo.body[0], j[0]], [geo.body[1], j[1]], color=BODY_COLOR, lw=6 * size,
                           solid_capstyle="round", alpha=alpha, zorder=2)
    artists += ax.plot(*geo.body, "o", ms=11 * size, mfc="white", mec=BODY_COLOR, mew=2.5 * size, alpha=alpha,
                       zorder=5)
    perp = np.stack([geo.axes[:, 1], -geo.axes[:, 0]], axis=-1)  # e_i rotated by -90 deg
    for i in range(n):
        color = LINK_COLORS[i % len(LINK_COLORS)]
        seg = np.vstack([geo.link_coms[i], geo.propellers[i]])
        artists += ax.plot(seg[:, 0], seg[:, 1], color=color, lw=3.5 * size, alpha=alpha, zorder=3)
        artists += ax.plot(*geo.joints[i], "o", ms=8 * size, color="black", mfc="white", mew=2 * size, alpha=alpha,
                           zorder=6)
        artists += ax.plot(*geo.link_coms[i], "o", ms=7 * size, color=color, alpha=alpha, zorder=6)
        module = params.vehicle_type == 2 and i == n - 1 and params.option == 2
        centres = ([geo.propellers[i] + s * params.a11 * perp[i] for s in (-1.0, 1.0)] if module
                   else [geo.propellers[i]])
        half = 0.09 if module else 0.15
        for c in centres:
            blade = np.vstack([c - half * perp[i], c + half * perp[i]])
            artists += ax.plot(blade[:, 0], blade[:, 1], color=color, lw=4 * size, solid_capstyle="round",
                               alpha=alpha, zorder=5)
        if thrusts is not None and thrusts[i] > 0:
            tip = geo.propellers[i] + thrust_scale * thrusts[i] * geo.axes[i]
            patch = FancyArrowPatch(tuple(geo.propellers[i]), tuple(tip), arrowstyle="-|>", mutation_scale=14 * size,
                                    color=THRUST_COLOR, lw=2.2 * size, alpha=alpha, zorder=7, shrinkA=0, shrinkB=0)
            ax.add_patch(patch)
            artists.append(patch)
    return artists


def draw_conventions(path: Path = DRAWING, params: VehicleParams | None = None) -> Path:
    """Draw the labelled conventions figure and save it as a PNG.

    Parameters
    ----------
    path
        Output PNG.
    params
        Vehicle (default: the nominal Type 2, N = 2, option 2). Only N = 2 is labelled in full.

    Returns
    -------
    Path
        ``path``.
    """
    params = params if params is not None else VehicleParams()
    q = np.array(EXAMPLE_Q[: 3 + params.n_links] + (0.0,) * max(0, params.n_links - 2))
    geo = geometry(params, q)
    thrusts = np.array(EXAMPLE_THRUSTS[: params.n_links])
    fig, ax = plt.subplots(figsize=(9.5, 7.2), dpi=DPI)
    ax.set_aspect("equal")
    draw_vehicle(ax, params, geo, thrusts)
    body = geo.body
    phi = q[2]
    xb, yb = geo.body_axes
    # World frame, away from the vehicle, and gravity.
    origin = np.array([-1.45, -0.95])
    for vec, name in ((np.array([1.0, 0.0]), "$x$"), (np.array([0.0, 1.0]), "$y$")):
        arrow(ax, origin, origin + 0.35 * vec, "black")
        ax.text(*(origin + 0.42 * vec), name, fontsize=12, ha="center", va="center")
    ax.text(*(origin + np.array([-0.08, -0.08])), "world", fontsize=9, ha="right", va="top")
    g0 = origin + np.array([0.75, 0.3])
    arrow(ax, g0, g0 + np.array([0.0, -0.3]), "gray")
    ax.text(*(g0 + np.array([0.06, -0.15])), "$g$", color="gray", fontsize=12, va="center")
    # Body frame and body angle phi.
    for vec, name, offset in ((xb, "$x_b$", -0.08 * yb), (yb, "$y_b$", 0.07 * yb)):
        arrow(ax, body, body + 0.3 * vec, "black", width=1.4, zorder=8)
        ax.text(*(body + 0.3 * vec + offset), name, fontsize=11, ha="center", va="center", zorder=8)
    ax.plot([body[0], body[0] + 0.45], [body[1], body[1]], ls=":", color="gray", lw=1)
    angle_arc(ax, body, 0.42, 0.0, phi, r"$\varphi$", "black", label_radius=0.4, label_angle=-0.12)
    ax.annotate("body CoM $(x, y)$", body, xytext=(body[0] - 0.12, body[1] - 0.32), fontsize=9,
                ha="center", arrowprops={"arrowstyle": "-", "color": "gray", "lw": 0.8})
    # Arms: a and gamma_i.
    for i in range(params.n_links):
        mid = 0.35 * body + 0.65 * geo.joints[i] + 0.06 * yb
        ax.text(*mid, "$a$", fontsize=11, ha="center", va="bottom", color=BODY_COLOR)
    # Per link: theta_i from y_b to e_i at the joint, b and c (or d_N = 0), thrust label.
    n = params.n_links
    for i in range(n):
        color = LINK_COLORS[i % len(LINK_COLORS)]
        j, e = geo.joints[i], geo.axes[i]
        ref_dir = math.atan2(yb[1], yb[0])
        ax.plot([j[0], j[0] + 0.55 * yb[0]], [j[1], j[1] + 0.55 * yb[1]], ls="--", color="gray", lw=1)
        angle_arc(ax, j, 0.3, ref_dir, float(geo.beta[i]) + math.pi / 2, rf"$\theta_{i + 1}$", color,
                  label_radius=0.38)
        side = np.array([e[1], -e[0]]) * (1 if i == 0 else -1)
        ax.text(*(j + 0.5 * params.b * e + 0.09 * side), "$b$", color=color, fontsize=11, ha="center", va="center")
        type2_last = params.vehicle_type == 2 and i == n - 1
        if not type2_last:
            ax.text(*(j - 0.5 * params.c * e + 0.09 * side), "$c$", color=color, fontsize=11, ha="center",
                    va="center")
            ax.annotate(f"CoM of link {i + 1}", geo.link_coms[i], xytext=tuple(geo.link_coms[i] + 0.25 * side
                        + np.array([0.0, -0.1])), fontsize=9, ha="center", color=color,
                        arrowprops={"arrowstyle": "-", "color": color, "lw": 0.8})
        else:
            ax.annotate(f"joint {i + 1} = CoM of link {i + 1}\n(moment-actuated)", j,
                        xytext=tuple(j + np.array([0.05, -0.45])), fontsize=9, ha="center", color=color,
                        arrowprops={"arrowstyle": "-", "color": color, "lw": 0.8})
        tip = geo.propellers[i] + ARROW_SCALE * thrusts[i] * e
        name = "u_{Ns}" if type2_last else f"f_{i + 1}"
        ax.text(*(tip + 0.1 * e), rf"${name}\,e_{i + 1}$", color=THRUST_COLOR, fontsize=12, ha="center",
                va="center")
        if type2_last and params.option == 2:
            ax.annotate("two rotors $\\pm a_{11}$ apart:\nthrust $u_{Ns}$, torque $a_{11} u_{Nd}$",
                        geo.propellers[i], xytext=tuple(geo.propellers[i] + np.array([-0.2, -0.45])),
                        fontsize=9, ha="center", color=color,
                        arrowprops={"arrowstyle": "-", "color": color, "lw": 0.8})
    ax.text(0.01, 0.99,
            r"$\beta_i = \varphi + \theta_i + \theta_{l,i}$,  $e_i = (-\sin\beta_i, \cos\beta_i)$" "\n"
            r"joint $i$ at body point $a(\cos\gamma_i, \sin\gamma_i)$, $\gamma = (0, \pi)$" "\n"
            r"propeller at joint $+ b\,e_i$, link CoM at joint $- c\,e_i$",
            transform=ax.transAxes, fontsize=10, va="top", ha="left",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.8"})
    title = (f"Type {params.vehicle_type}, N = {params.n_links}"
             + (f", option {params.option}" if params.vehicle_type == 2 else "")
             + rf": $\varphi$ = {math.degrees(phi):.0f}°, "
             + ", ".join(rf"$\theta_{i + 1}$ = {math.degrees(t):.0f}°" for i, t in enumerate(q[3:])))
    ax.set_title(title, fontsize=11)
    pts = np.vstack([geo.joints, geo.propellers, geo.link_coms, origin[None, :]])
    ax.set_xlim(pts[:, 0].min() - 0.35, pts[:, 0].max() + 0.45)
    ax.set_ylim(pts[:, 1].min() - 0.3, pts[:, 1].max() + 0.75)
    ax.set_xlabel("world x [m]")
    ax.set_ylabel("world y [m]")
    ax.grid(True, alpha=0.2)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return path


def image_difference(a: Path, b: Path) -> str | None:
    """None if the PNGs ``a`` and ``b`` show the same picture, else what differs.

    Same picture: same size, and fewer than 0.1 % of the pixels differ by more than 32 levels in
    any channel (room for anti-aliasing noise, none for a moved line or label).
    """
    from PIL import Image

    ia = np.asarray(Image.open(a).convert("RGB"), dtype=int)
    ib = np.asarray(Image.open(b).convert("RGB"), dtype=int)
    if ia.shape != ib.shape:
        return f"sizes differ: {ia.shape[1]}x{ia.shape[0]} vs {ib.shape[1]}x{ib.shape[0]}"
    changed = float(np.mean(np.abs(ia - ib).max(axis=-1) > 32))
    if changed >= 1e-3:
        return f"{100 * changed:.2f} % of the pixels differ"
    return None


def main(argv: list[str] | None = None) -> int:
    """``python -m harness.report.drawing [OUT.png]``: draw the conventions figure (default docs/vehicle.png)."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    print(f"wrote {draw_conventions(Path(args[0]) if args else DRAWING)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["DRAWING", "EXAMPLE_Q", "angle_arc", "arrow", "draw_conventions", "draw_vehicle", "image_difference"]
