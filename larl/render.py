"""Top-down pictures of episodes, the same for every simulator (they draw ``TrafficState``s).

:func:`draw_state` draws one state (lanes, vehicles, the ego highlighted, its planned MPC
trajectory); :func:`snapshot_strip` stacks a few of them (the paper's snapshot figure);
:func:`animate` writes a GIF (Pillow) or an MP4 (when ffmpeg is on the PATH) of a whole track;
:func:`write_track_pictures` writes both for a driven track (``python -m larl.evaluate --video``).
Headless (matplotlib's Agg).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from larl.geometry import corners  # noqa: E402
from larl.state import TrafficState  # noqa: E402

EGO_COLOUR, OTHER_COLOUR, PLAN_COLOUR, ROAD_COLOUR = "#d62728", "#1f77b4", "#2ca02c", "#bbbbbb"
VIEW_BEHIND, VIEW_AHEAD = 40.0, 90.0  # [m] shown around the ego


def draw_state(ax, state: TrafficState, plan: np.ndarray | None = None, title: str | None = None) -> None:
    """Draw ``state`` on ``ax``: travel to the right, the leftmost lane (lane 0) on top."""
    ego, w = state.ego, state.lane_width
    left, right = ego.x - VIEW_BEHIND, ego.x + VIEW_AHEAD
    ax.clear()
    ax.set_facecolor("#eeeeee")
    top, bottom = -w / 2, (state.lanes - 0.5) * w
    ax.fill_between([left, right], top, bottom, color=ROAD_COLOUR, zorder=0)
    for k in range(state.lanes + 1):
        y = top + k * w
        ax.plot([left, right], [y, y], color="white", lw=1.5 if k in (0, state.lanes) else 1.0,
                ls="-" if k in (0, state.lanes) else (0, (6, 6)), zorder=1)
    for vehicle in state.others:
        if left - 5 <= vehicle.x <= right + 5:
            ax.add_patch(Polygon(corners(vehicle), closed=True, color=OTHER_COLOUR, zorder=2))
    ax.add_patch(Polygon(corners(ego), closed=True, color=EGO_COLOUR, zorder=3))
    if plan is not None:
        ax.plot(plan[:, 0], plan[:, 1], color=PLAN_COLOUR, marker=".", ms=3, lw=1.2, zorder=4)
    ax.set_xlim(left, right)
    ax.set_ylim(bottom + w / 2, top - w / 2)  # y points to the driver's right: draw it downward
    ax.set_aspect("equal")
    ax.set_yticks([])
    ax.set_xlabel("x [m]")
    if title:
        ax.set_title(title, fontsize=9, loc="left")


def snapshot_strip(states: list[TrafficState], plans: list, indices: list[int], path: Path) -> Path:
    """Panels of ``states[i]`` for ``i`` in ``indices``, one above the other, labelled with time."""
    fig, axes = plt.subplots(len(indices), 1, figsize=(10, 1.05 * len(indices) + 0.4), squeeze=False)
    for k, (ax, i) in enumerate(zip(axes[:, 0], indices, strict=True)):
        draw_state(ax, states[i], plans[i], title=f"t = {states[i].time:.1f} s")
        if k < len(indices) - 1:
            ax.set_xlabel("")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def animate(states: list[TrafficState], plans: list, path: Path, fps: int = 5) -> Path:
    """A GIF (or MP4 for a ``.mp4`` path, needs ffmpeg) of the states, one frame per step."""
    from matplotlib import animation

    fig, ax = plt.subplots(figsize=(9, 2.0))

    def frame(i: int):
        state = states[i]
        draw_state(ax, state, plans[i],
                   title=f"t = {state.time:.1f} s, lane {state.lane_of(state.ego.y)}, {state.ego.speed:.1f} m/s")
        return []

    movie = animation.FuncAnimation(fig, frame, frames=len(states), blit=False)
    if Path(path).suffix == ".mp4":
        if not animation.FFMpegWriter.isAvailable():
            plt.close(fig)
            raise RuntimeError("writing MP4 needs ffmpeg on the PATH; write a .gif instead")
        writer = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    movie.save(str(path), writer=writer, dpi=80)
    plt.close(fig)
    return Path(path)


def write_track_pictures(states: list[TrafficState], plans: list, out_dir: Path, stem: str,
                         suffix: str = ".gif") -> list[Path]:
    """A driven track's animation ``<stem><suffix>`` and six-panel snapshot strip ``<stem>.png`` in ``out_dir``;
    returns both paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    strip = snapshot_strip(states, plans, list(np.linspace(0, len(states) - 1, 6).round().astype(int)),
                           out_dir / f"{stem}.png")
    return [animate(states, plans, out_dir / f"{stem}{suffix}"), strip]
