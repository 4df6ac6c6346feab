"""Drawings of manoeuvres (Figs. 34-36) and of the integration-time map (Fig. 37).

matplotlib is imported inside the functions, so planning works without it.
"""

from __future__ import annotations

import numpy as np

from missionsim.vehicle.params import RANGER, VehicleSpec


def _body_segments(states: np.ndarray, spec: VehicleSpec):
    """Nose, tail and propeller-tip points of the hull at each node (inertial frame)."""
    a, b = states[:, 0], states[:, 1]
    nose_dir = np.stack([np.cos(a) * np.cos(b), np.sin(a) * np.cos(b), -np.sin(b)], axis=1)
    half = 0.5 * spec.length_m
    centre = states[:, 2:5]
    nose, tail = centre + half * nose_dir, centre - half * nose_dir
    prop = tail - 0.12 * spec.length_m * nose_dir
    return nose, tail, prop


def plot_manoeuvre(manoeuvre, path, spec: VehicleSpec = RANGER, title: str = ""):
    """Top (x-y) and side (x-z) views: the hull at each node, start/end in black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from missionsim import io

    states = np.asarray(manoeuvre.states)
    nose, tail, prop = _body_segments(states, spec)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    for ax, (i, j, label) in zip(axes, [(0, 1, "y (m)"), (0, 2, "z (m)")], strict=True):
        last = len(states) - 1
        for k in range(len(states)):
            colour = "black" if k in (0, last) else "0.7"
            ax.plot([tail[k, i], nose[k, i]], [tail[k, j], nose[k, j]], color=colour, lw=3,
                    solid_capstyle="round")
            ax.plot([prop[k, i], tail[k, i]], [prop[k, j], tail[k, j]], color="0.3", lw=1.5)
        ax.plot(states[:, 2 + i], states[:, 2 + j], "--", color="tab:blue", lw=1)
        ax.set_xlabel("x (m)")
        ax.set_ylabel(label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    axes[0].set_title("top view")
    axes[1].set_title("side view")
    fig.suptitle(title or f"{manoeuvre.method}: cost {manoeuvre.cost:.4f}, "
                 f"{manoeuvre.iterations} iterations")
    fig.tight_layout()
    return io.write_png(path, fig, dpi=120)


def plot_timing_map(frame, path, coefficients=(1.0, 3.0)):
    """Fig. 37: the tf each final position needed (from solves), with eqs. 8.2-8.3's parabolas."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from missionsim import io

    fig, ax = plt.subplots(figsize=(6.5, 6))
    shades = {1.0: "0.85", 2.0: "0.6", 3.0: "0.35"}
    for tf, group in frame.groupby("tf_needed", dropna=False):
        colour = shades.get(tf, "tab:red")
        label = f"{tf:g} s" if np.isfinite(tf) else "not reached"
        ax.scatter(group["y"], group["x"], s=60, marker="s", color=colour, label=label)
    ys = np.linspace(-1, 1, 200)
    for c in coefficients:
        ax.plot(ys, -c * ys**2, "k--", lw=1, label=f"x = -{c:g} y^2")
    ax.plot(0, 0, "k^", ms=10)
    ax.set_xlabel("y, body frame (m; left +)")
    ax.set_ylabel("x, body frame (m; ahead +)")
    ax.set_xlim(-1.1, 1.1)
    ax.set_ylim(-1.1, 1.1)
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("integration time needed (DPIP solves)")
    fig.tight_layout()
    return io.write_png(path, fig, dpi=120)
