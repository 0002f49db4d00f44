"""Simulator backends behind one protocol (:class:`larl.sims.base.Simulator`)."""

from __future__ import annotations

from larl.config import SIMULATORS, ScenarioConfig
from larl.sims.base import Simulator


def make_simulator(name: str, scenario: ScenarioConfig, control_limits: tuple[float, float, float]) -> Simulator:
    """Build the backend called ``name`` for ``scenario``.

    ``control_limits`` = (a_min [m/s²], a_max [m/s²], steer_max [rad]): the physical range that
    the backend must pass through unchanged.
    """
    if name == "highway":
        from larl.sims.highway import HighwaySimulator

        return HighwaySimulator(scenario, control_limits)
    if name == "sumo":
        from larl.sims.sumo import SumoSimulator

        return SumoSimulator(scenario, control_limits)
    raise ValueError(f"unknown simulator {name!r}; known: {', '.join(SIMULATORS)}")
