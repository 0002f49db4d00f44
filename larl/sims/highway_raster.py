"""highway-env's ``GrayscaleObservation`` (a top-down raster, stacked frames) drawn from any
:class:`larl.state.TrafficState`, so a CNN trained in highway-env sees SUMO's traffic the same way.

:class:`GrayscaleRaster` puts the state's vehicles (plain highway-env ``Vehicle`` objects with the
state's poses and sizes; the ego in highway-env's ego colour, the others in its IDM vehicles'
colour, as highway-v0 with meta-actions draws them) on highway-env's straight road network and
renders them with highway-env's own ``EnvViewer`` offscreen: the same pixels highway-env draws for
the same scene (``tests/test_observations.py``). The defaults are highway-env's CNN reference
configuration (``scripts/sb3_highway_dqn_cnn.py``): 128 × 64 pixels, 4 frames, scaling 1.75.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from larl.config import HIGHWAY_SPEED_LIMIT, LANE_WIDTH, SumoConfig
from larl.state import TrafficState

# no display: SDL's "offscreen" video driver, or it prints "XDG_RUNTIME_DIR is invalid" at start-up ("dummy"
# would also be quiet, but highway-env's viewer then draws nothing)
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")


@dataclass(frozen=True)
class RasterConfig:
    observation_shape: tuple[int, int] = (128, 64)  # (width, height) [px]
    stack_size: int = 4  # frames
    weights: tuple[float, float, float] = (0.2989, 0.5870, 0.1140)  # RGB → gray
    scaling: float = 1.75  # [px/m]
    centering_position: tuple[float, float] = (0.3, 0.5)  # the ego's place in the frame (fractions)


class GrayscaleRaster:
    """Stacked grayscale frames (stack_size, width, height) of successive states of one episode."""

    def __init__(self, lanes: int, config: RasterConfig | None = None, lane_width: float = LANE_WIDTH,
                 road_length: float = SumoConfig.road_length) -> None:
        from highway_env.envs.common.graphics import EnvViewer
        from highway_env.road.road import Road, RoadNetwork

        self.config = config or RasterConfig()
        width, height = self.config.observation_shape
        if lane_width != LANE_WIDTH:
            raise ValueError(f"the raster draws highway-env's {LANE_WIDTH} m lanes, not {lane_width} m")
        if lanes * lane_width * self.config.scaling > height:
            raise ValueError(f"{lanes} lanes of {lane_width} m at {self.config.scaling} px/m need "
                             f"{lanes * lane_width * self.config.scaling:.0f} px, the raster is {height} px high")
        network = RoadNetwork.straight_road_network(lanes, length=road_length, speed_limit=HIGHWAY_SPEED_LIMIT)
        self.road = Road(network=network, np_random=np.random.default_rng(0), record_history=False)
        self.lanes = lanes
        self.env = SimpleNamespace(road=self.road, vehicle=None, observation_type=None, action_type=None,
                                   config={"simulation_frequency": 15, "real_time_rendering": False})
        self.viewer = EnvViewer(self.env, config={
            "offscreen_rendering": True, "screen_width": width, "screen_height": height,
            "scaling": self.config.scaling, "centering_position": list(self.config.centering_position),
            "render_agent": False})
        self.frames = np.zeros((self.config.stack_size, width, height), dtype=np.uint8)

    def reset(self) -> None:
        """Forget the stacked frames (a new episode)."""
        self.frames[:] = 0

    def _place(self, state: TrafficState) -> None:
        from highway_env.vehicle.graphics import VehicleGraphics
        from highway_env.vehicle.kinematics import Vehicle

        if state.lanes != self.lanes:
            raise ValueError(f"the raster was built for {self.lanes} lanes, the state has {state.lanes}")
        vehicles = []
        for k, v in enumerate((state.ego, *state.others)):
            vehicle = Vehicle(self.road, np.array([v.x, v.y]), v.heading, v.speed)
            vehicle.LENGTH, vehicle.WIDTH = v.length, v.width
            vehicle.color = VehicleGraphics.EGO_COLOR if k == 0 else VehicleGraphics.BLUE
            vehicles.append(vehicle)
        self.road.vehicles = vehicles
        self.env.vehicle = vehicles[0]

    def frame(self, state: TrafficState) -> np.ndarray:
        """One grayscale frame (width, height) of ``state``, centred on its ego."""
        self._place(state)
        self.viewer.observer_vehicle = self.env.vehicle
        self.viewer.display()
        rgb = np.moveaxis(self.viewer.get_image(), 0, 1)
        return np.dot(rgb[..., :3], self.config.weights).clip(0, 255).astype(np.uint8)

    def observe(self, state: TrafficState) -> np.ndarray:
        """The stack after adding ``state``'s frame (oldest first), as highway-env's observe()."""
        self.frames = np.roll(self.frames, -1, axis=0)
        self.frames[-1] = self.frame(state)
        return self.frames.copy()
