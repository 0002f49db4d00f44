"""Top-down pictures: what is drawn where (pixels of a known scene), not just that a file exists."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import to_rgb

from larl.render import EGO_COLOUR, OTHER_COLOUR, PLAN_COLOUR, ROAD_COLOUR, draw_state, write_track_pictures
from larl.state import TrafficState, VehicleState


def scene(time: float = 0.0) -> TrafficState:
    """Three 4-m lanes: the ego in the middle one at x = 100 m, a truck in lane 0 30 m ahead."""
    ego = VehicleState(100.0 + 20.0 * time, 4.0, 20.0, 0.0, 0.0, 1, 5.0, 2.0, 0)
    truck = VehicleState(130.0, 0.0, 15.0, 0.0, 0.0, 0, 12.0, 2.5, 1)
    return TrafficState(ego, (truck,), 3, 4.0, time, 1)


def colour_at(ax, pixels: np.ndarray, x: float, y: float) -> np.ndarray:
    """The RGB colour [0, 1] of the pixel showing the road point (x, y) [m] in ``pixels`` (the
    figure's canvas, drawn once)."""
    column, row = ax.transData.transform((x, y))
    return pixels[pixels.shape[0] - 1 - int(round(row)), int(round(column))]


def test_each_vehicle_its_plan_and_the_road_are_drawn_where_they_are():
    fig, ax = plt.subplots(figsize=(9, 2.0), dpi=100)
    plan = np.array([[100.0 + 3.0 * k, 4.0 - 0.5 * k] for k in range(10)])  # towards lane 0
    draw_state(ax, scene(), plan)
    fig.canvas.draw()
    pixels = np.asarray(fig.canvas.buffer_rgba())[..., :3] / 255.0
    assert np.allclose(colour_at(ax, pixels, 98.0, 4.0), to_rgb(EGO_COLOUR), atol=0.05)  # behind the plan's start
    assert np.allclose(colour_at(ax, pixels, 134.0, 0.0), to_rgb(OTHER_COLOUR), atol=0.05)  # the truck's rear half
    assert np.allclose(colour_at(ax, pixels, 75.0, 8.0), to_rgb(ROAD_COLOUR), atol=0.05)  # an empty lane
    assert np.allclose(colour_at(ax, pixels, 115.0, 1.5), to_rgb(PLAN_COLOUR), atol=0.2)  # on the plan's line
    # lane 0 (the leftmost) is drawn on top: the truck's pixel row is above the ego's
    assert ax.transData.transform((130.0, 0.0))[1] > ax.transData.transform((100.0, 4.0))[1]
    plt.close(fig)


def test_a_track_gets_an_animation_and_a_six_panel_strip(tmp_path):
    states = [scene(0.2 * k) for k in range(8)]
    gif, strip = write_track_pictures(states, [None] * len(states), tmp_path, "track")
    assert gif.read_bytes()[:6] == b"GIF89a"
    from PIL import Image

    with Image.open(gif) as movie:
        assert movie.n_frames == len(states)
    with Image.open(strip) as picture:
        width, height = picture.size
    assert height > 3 * width / 10  # six panels stacked, not one
