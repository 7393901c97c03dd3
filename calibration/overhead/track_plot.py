"""The overhead video's floor tracks as a figure: the truck's and the follower's paths seen from above."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_tracks(path: Path, tracks: np.ndarray, title: str) -> Path:
    """The truck's and the follower's paths on the floor, seen from above (camera at the origin)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from twin.viz.plots import save_figure

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    t = tracks[:, 0]
    for (x, y, name, cmap) in ((1, 2, "truck (ball)", "autumn"), (4, 5, "follower", "winter")):
        ok = np.isfinite(tracks[:, x])
        ax.plot(tracks[ok, x], tracks[ok, y], "-", lw=0.6, color="grey", alpha=0.5)
        points = ax.scatter(tracks[ok, x], tracks[ok, y], c=t[ok], cmap=cmap, s=6, label=name)
    fig.colorbar(points, ax=ax, label="video time (s)", shrink=0.7)
    ax.plot([0], [0], "k^", ms=9, label="camera")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, image right)")
    ax.set_ylabel("y (m, away from the camera)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
