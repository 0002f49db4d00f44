"""Simulator backends behind one protocol (:class:`larl.sims.base.Simulator`), built from a registry.

Each :class:`SimulatorInfo` says how to build its backend (with its own settings and a traffic
variant), what it can do (several instances per process or one), and what of its settings a run
records; code above ``larl/sims/`` asks the registry and never branches on a simulator's name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from larl.config import SIMULATORS, ScenarioConfig, SumoConfig
from larl.sims.base import Simulator
from larl.variants import TrafficVariant


@dataclass(frozen=True)
class SimulatorInfo:
    build: Callable[..., Simulator]  # (scenario, control_limits, variant, **settings) -> Simulator
    one_per_process: bool  # only one instance may run in a process (libsumo)
    # its own settings as a run records them ("sumo" key of a run's config.json), and, under a
    # traffic variant, what the variant resolves to in this simulator
    settings: Callable[[], dict | None]
    resolved: Callable[[TrafficVariant], dict]
    label: str  # its name in tables and figures


def _highway(scenario, control_limits, variant, **settings):
    from larl.sims.highway import HighwaySimulator

    return HighwaySimulator(scenario, control_limits, variant=variant, **settings)


def _sumo(scenario, control_limits, variant, **settings):
    from larl.sims.sumo import SumoSimulator

    return SumoSimulator(scenario, control_limits, variant=variant, **settings)


def _highway_resolved(variant: TrafficVariant) -> dict:
    from larl.sims.highway import driver_settings

    return {"idm_attributes": driver_settings(variant)}


def _sumo_resolved(variant: TrafficVariant) -> dict:
    from larl.sims.sumo import background_types

    return {"vtypes": background_types(SumoConfig(), variant)}


REGISTRY: dict[str, SimulatorInfo] = {
    "highway": SimulatorInfo(_highway, one_per_process=False, settings=lambda: None, resolved=_highway_resolved,
                             label="highway-env"),
    "sumo": SimulatorInfo(_sumo, one_per_process=True, settings=lambda: dataclasses.asdict(SumoConfig()),
                          resolved=_sumo_resolved, label="SUMO"),
}


def simulator_info(name: str) -> SimulatorInfo:
    if name not in REGISTRY:
        raise ValueError(f"unknown simulator {name!r}; known: {', '.join(SIMULATORS)}")
    return REGISTRY[name]


def make_simulator(name: str, scenario: ScenarioConfig, control_limits: tuple[float, float, float],
                   variant: TrafficVariant | None = None, **settings: object) -> Simulator:
    """Build the backend called ``name`` for ``scenario`` (and traffic ``variant``).

    ``control_limits`` = (a_min [m/s²], a_max [m/s²], steer_max [rad]): the physical range that
    the backend must pass through unchanged. ``settings``: the backend's own keyword arguments
    (SUMO: ``config=SumoConfig(...)``; highway-env: ``vectorised_road``, ``stock_reversing``); one
    it does not take is a ``TypeError`` naming it.
    """
    return simulator_info(name).build(scenario, control_limits, variant, **settings)
