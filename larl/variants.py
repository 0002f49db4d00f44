"""Traffic variants: what differs from a named scenario's traffic, as data (one TOML file each).

A variant changes the road (lane width, speed limit), the background vehicles' types (share,
dimensions, acceleration limits), their desired speeds and their drivers' models, per simulator::

    name = "heavy-vehicles"
    description = "a quarter of the traffic is trucks"

    [road]
    lane_width = 3.5          # [m]
    speed_limit = 33.3        # [m/s]

    [[vehicle_types]]
    name = "car"
    share = 0.75
    length = 5.0              # [m]
    width = 2.0               # [m]
    [[vehicle_types]]
    name = "truck"
    share = 0.25
    length = 15.0
    width = 2.5
    accel = 1.0               # [m/s²] comfortable acceleration (IDM a)
    decel = 3.0               # [m/s²] comfortable deceleration (IDM b, positive)

    [desired_speed]
    spread = 0.1              # [-] relative standard deviation around each vehicle's initial speed

    [drivers.sumo]            # SUMO's car-following and lane-changing models
    car_follow_model = "Krauss"
    sigma = 0.5
    lc_assertive = 2.0

    [drivers.highway]         # highway-env's IDM and MOBIL
    time_wanted = 1.0
    politeness = 0.5
    clear_crashes = true      # crashed background vehicles leave the road (default: they stay, stopped)

Every key is optional; an omitted one keeps the default traffic (:class:`larl.config.SumoConfig`,
highway-env's ``IDMVehicle``). A variant applies to a simulator when it can express every field:
``drivers.sumo`` only to SUMO, ``drivers.highway`` only to highway-env, so a variant that sets one
and not the other runs only in that simulator (:meth:`TrafficVariant.check_simulator` says which
field stops it). Unknown keys, shares that do not sum to one, non-positive sizes, unknown models,
a model parameter the model lacks and vehicles wider than their lane are errors that name the
field and the file, raised when the file is read.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from larl.config import LANE_WIDTH, VEHICLE_LENGTH, VEHICLE_WIDTH

SUMO_CAR_FOLLOW_MODELS = ("IDM", "Krauss", "EIDM")
# [choice] with sized vehicles, the initial traffic keeps at least this bumper gap [m] between
# consecutive vehicles of a lane (highway-env's placement assumes 5-m cars; a 15-m truck on its
# spacing would overlap its neighbours): later vehicles move forward until it holds
SPAWN_BUMPER_GAP = 2.0
DESIRED_SPEED_CLIP = 2.0  # [standard deviations] desired-speed factors are drawn from N(1, spread) clipped here


class VariantError(ValueError):
    """A traffic-variant file or object that cannot be used; the message names the field (and file)."""


@dataclass(frozen=True)
class VehicleType:
    """One class of background vehicle and its share of the traffic."""

    name: str
    share: float  # [-] fraction of background vehicles
    length: float = VEHICLE_LENGTH  # [m]
    width: float = VEHICLE_WIDTH  # [m]
    accel: float | None = None  # [m/s²] comfortable acceleration (None: the driver model's)
    decel: float | None = None  # [m/s²] comfortable deceleration, positive (None: the driver model's)


@dataclass(frozen=True)
class Road:
    lane_width: float = LANE_WIDTH  # [m]
    speed_limit: float | None = None  # [m/s] (None: the default, 30 m/s as highway-env's)


@dataclass(frozen=True)
class DesiredSpeed:
    """Each background vehicle's desired speed = its initial speed × a factor drawn from N(1, spread),
    clipped at ±DESIRED_SPEED_CLIP standard deviations and at the speed limit (highway-env's IDM
    never exceeds it). spread = 0: the desired speed is the initial speed (the default traffic)."""

    spread: float = 0.0  # [-]


@dataclass(frozen=True)
class SumoDrivers:
    """SUMO background drivers (SUMO's vType attributes); None keeps :class:`larl.config.SumoConfig`'s."""

    car_follow_model: str = "IDM"
    sigma: float | None = None  # [-] driver imperfection (Krauss, EIDM; IDM has none)
    tau: float | None = None  # [s] desired time headway
    min_gap: float | None = None  # [m] standstill bumper gap
    action_step_length: float | None = None  # [s] reaction time: how often a driver decides
    lc_assertive: float | None = None  # LC2013 lcAssertive: accepts smaller gaps (> 1)
    lc_cooperative: float | None = None  # LC2013 lcCooperative in [0, 1]
    lc_speed_gain: float | None = None  # LC2013 lcSpeedGain: eagerness to change for speed
    lc_keep_right: float | None = None  # LC2013 lcKeepRight: eagerness to return right


@dataclass(frozen=True)
class HighwayDrivers:
    """highway-env background drivers (``IDMVehicle`` attributes, and what happens to those that
    crash); None keeps highway-env's."""

    time_wanted: float | None = None  # [s] IDM desired time headway T (1.5)
    min_gap: float | None = None  # [m] IDM standstill bumper gap s0 (5: DISTANCE_WANTED 10 m centre to centre)
    delta: float | None = None  # [-] IDM exponent (drawn from U(3.5, 4.5))
    politeness: float | None = None  # [-] MOBIL politeness p (0)
    lane_change_min_acc_gain: float | None = None  # [m/s²] MOBIL Δa_th (0.2)
    lane_change_max_braking_imposed: float | None = None  # [m/s²] MOBIL b_safe (2)
    # background vehicles that crash leave the road at once (None/False: they stay, stopped in their
    # lane, for the rest of the episode, as highway-env's do)
    clear_crashes: bool | None = None


@dataclass(frozen=True)
class TrafficVariant:
    """A named change of the traffic; see the module docstring. ``source``: the file it came from."""

    name: str
    description: str = ""
    road: Road = Road()
    vehicle_types: tuple[VehicleType, ...] = ()  # empty: every vehicle a 5 × 2 m car
    desired_speed: DesiredSpeed = DesiredSpeed()
    sumo: SumoDrivers | None = None
    highway: HighwayDrivers | None = None
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        validate(self)

    def _error(self, field_name: str, message: str) -> VariantError:
        where = f" ({self.source})" if self.source else ""
        return VariantError(f"traffic variant {self.name!r}{where}: {field_name}: {message}")

    @property
    def sized(self) -> bool:
        """Whether any background vehicle differs from the default 5 × 2 m car."""
        return any((t.length, t.width) != (VEHICLE_LENGTH, VEHICLE_WIDTH) for t in self.vehicle_types)

    def unsupported_in(self, sim: str) -> VariantError | None:
        """The error naming the field that simulator ``sim`` cannot express; None if it can run the variant."""
        other = {"highway": "sumo", "sumo": "highway"}.get(sim)
        if other is None:
            return self._error("simulator", f"unknown simulator {sim!r}")
        if getattr(self, other) is not None and getattr(self, sim) is None:
            return self._error(f"drivers.{other}", f"sets {other}'s driver models only; the {sim} simulator cannot "
                                                   f"express them (add a [drivers.{sim}] section to run it there)")
        return None

    def check_simulator(self, sim: str) -> None:
        """Raise :meth:`unsupported_in`'s error, if any."""
        if (error := self.unsupported_in(sim)) is not None:
            raise error

    def check_scenario(self, sim: str, lane_width: float) -> None:
        """What an adapter checks before it builds anything: ``sim`` can express the variant, and the
        scenario (``lane_width`` [m]) was given the variant's road (:class:`larl.env.LARLEnv` does)."""
        self.check_simulator(sim)
        if not math.isclose(self.road.lane_width, lane_width):
            raise ValueError(f"traffic variant {self.name!r} has {self.road.lane_width}-m lanes; the scenario "
                             f"{lane_width}-m (apply the variant to the scenario first)")

    def record(self) -> dict:
        """The complete variant as plain data (a run's ``config.json``)."""
        data = dataclasses.asdict(self)
        data.pop("source")
        return json.loads(json.dumps(data))  # as config.json reads it back (tuples become lists)

    def vehicle_type_draws(self, seed: int, count: int) -> list[VehicleType]:
        """The types of ``count`` background vehicles for ``seed`` (a stream of its own: the
        placement's draws, and so highway-env's, are unchanged)."""
        if not self.vehicle_types:
            return [VehicleType("car", 1.0)] * count
        rng = np.random.default_rng([seed, 1])
        shares = np.array([t.share for t in self.vehicle_types])
        return [self.vehicle_types[i] for i in rng.choice(len(shares), size=count, p=shares / shares.sum())]

    def desired_speed_factors(self, seed: int, count: int) -> np.ndarray:
        """Desired speed ÷ initial speed for ``count`` background vehicles (ones without a spread)."""
        spread = self.desired_speed.spread
        if spread == 0:
            return np.ones(count)
        rng = np.random.default_rng([seed, 2])
        return 1.0 + spread * np.clip(rng.standard_normal(count), -DESIRED_SPEED_CLIP, DESIRED_SPEED_CLIP)


def speed_limit(variant: TrafficVariant | None, default: float) -> float:
    """The lane speed limit [m/s] under ``variant`` (``default`` without one, or when it keeps the limit)."""
    return variant.road.speed_limit if variant is not None and variant.road.speed_limit else default


def _positive(variant: TrafficVariant, name: str, value, allow_zero: bool = False) -> None:
    if value is None:
        return
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise variant._error(name, f"must be a number {bound}, got {value!r}")


def validate(variant: TrafficVariant) -> None:
    """Check every field's value (see the module docstring); a :class:`VariantError` names the first bad one."""
    if not variant.name or not isinstance(variant.name, str):
        raise VariantError(f"a traffic variant needs a name ({variant.source or 'no file'})")
    _positive(variant, "road.lane_width", variant.road.lane_width)
    _positive(variant, "road.speed_limit", variant.road.speed_limit)
    _positive(variant, "desired_speed.spread", variant.desired_speed.spread, allow_zero=True)
    if variant.desired_speed.spread >= 1 / DESIRED_SPEED_CLIP:
        raise variant._error("desired_speed.spread", f"must be < {1 / DESIRED_SPEED_CLIP} (a factor of "
                             f"1 − {DESIRED_SPEED_CLIP}·spread must stay positive), got {variant.desired_speed.spread}")
    names = [t.name for t in variant.vehicle_types]
    if len(set(names)) != len(names):
        raise variant._error("vehicle_types.name", f"names repeat: {names}")
    for k, vehicle_type in enumerate(variant.vehicle_types):
        for attribute in ("share", "length", "width", "accel", "decel"):
            _positive(variant, f"vehicle_types[{k}].{attribute}", getattr(vehicle_type, attribute))
        if vehicle_type.width >= variant.road.lane_width:
            raise variant._error(f"vehicle_types[{k}].width", f"{vehicle_type.width} m is not narrower than the "
                                 f"{variant.road.lane_width}-m lane")
    if VEHICLE_WIDTH >= variant.road.lane_width:
        raise variant._error("road.lane_width", f"{variant.road.lane_width} m is not wider than the ego "
                             f"({VEHICLE_WIDTH} m)")
    if variant.vehicle_types and not math.isclose(sum(t.share for t in variant.vehicle_types), 1.0, abs_tol=1e-6):
        raise variant._error("vehicle_types.share", f"shares sum to {sum(t.share for t in variant.vehicle_types)}, "
                             "not 1")
    if variant.sumo is not None:
        drivers = variant.sumo
        if drivers.car_follow_model not in SUMO_CAR_FOLLOW_MODELS:
            raise variant._error("drivers.sumo.car_follow_model", f"unknown model {drivers.car_follow_model!r}; "
                                 f"known: {', '.join(SUMO_CAR_FOLLOW_MODELS)}")
        if drivers.car_follow_model == "IDM" and drivers.sigma:
            raise variant._error("drivers.sumo.sigma", "SUMO's IDM has no driver imperfection; choose Krauss or EIDM")
        if drivers.sigma is not None and not 0 <= drivers.sigma <= 1:
            raise variant._error("drivers.sumo.sigma", f"must be in [0, 1], got {drivers.sigma!r}")
        if drivers.lc_cooperative is not None and not 0 <= drivers.lc_cooperative <= 1:
            raise variant._error("drivers.sumo.lc_cooperative", f"must be in [0, 1], got {drivers.lc_cooperative!r}")
        for name in ("tau", "action_step_length", "lc_assertive", "lc_speed_gain"):
            _positive(variant, f"drivers.sumo.{name}", getattr(drivers, name))
        for name in ("min_gap", "lc_keep_right"):
            _positive(variant, f"drivers.sumo.{name}", getattr(drivers, name), allow_zero=True)
    if variant.highway is not None:
        drivers = variant.highway
        for name in ("time_wanted", "delta", "lane_change_max_braking_imposed"):
            _positive(variant, f"drivers.highway.{name}", getattr(drivers, name))
        for name in ("min_gap", "lane_change_min_acc_gain"):
            _positive(variant, f"drivers.highway.{name}", getattr(drivers, name), allow_zero=True)
        if drivers.politeness is not None and not 0 <= drivers.politeness <= 1:
            raise variant._error("drivers.highway.politeness", f"must be in [0, 1], got {drivers.politeness!r}")
        if drivers.clear_crashes is not None and not isinstance(drivers.clear_crashes, bool):
            raise variant._error("drivers.highway.clear_crashes", f"must be true or false, got "
                                 f"{drivers.clear_crashes!r}")


def _build(cls, data: dict, where: str, variant_name: str, source: str):
    """``cls(**data)`` with unknown keys and wrong kinds named."""
    known = {f.name for f in dataclasses.fields(cls)}
    if not isinstance(data, dict):
        raise VariantError(f"traffic variant {variant_name!r} ({source}): {where}: must be a table, got {data!r}")
    unknown = sorted(set(data) - known)
    if unknown:
        raise VariantError(f"traffic variant {variant_name!r} ({source}): {where}: unknown key "
                           f"{unknown[0]!r}; known: {', '.join(sorted(known))}")
    return cls(**data)


def from_dict(data: dict, source: str = "") -> TrafficVariant:
    """A variant from its TOML table (or :meth:`TrafficVariant.record`)."""
    name = data.get("name", "")
    top = {f.name for f in dataclasses.fields(TrafficVariant)} - {"sumo", "highway", "source"} | {"drivers"}
    unknown = sorted(set(data) - top)
    if unknown:
        raise VariantError(f"traffic variant {name!r} ({source}): unknown key {unknown[0]!r}; "
                           f"known: {', '.join(sorted(top))}")
    drivers = data.get("drivers", {})
    if set(drivers) - {"sumo", "highway"}:
        raise VariantError(f"traffic variant {name!r} ({source}): drivers: unknown simulator "
                           f"{sorted(set(drivers) - {'sumo', 'highway'})[0]!r}; known: highway, sumo")
    types = data.get("vehicle_types", [])
    if not isinstance(types, list):
        raise VariantError(f"traffic variant {name!r} ({source}): vehicle_types: must be an array of tables")
    return TrafficVariant(
        name=name, description=data.get("description", ""),
        road=_build(Road, data.get("road", {}), "road", name, source),
        vehicle_types=tuple(_build(VehicleType, t, f"vehicle_types[{k}]", name, source) for k, t in enumerate(types)),
        desired_speed=_build(DesiredSpeed, data.get("desired_speed", {}), "desired_speed", name, source),
        sumo=None if "sumo" not in drivers else _build(SumoDrivers, drivers["sumo"], "drivers.sumo", name, source),
        highway=None if "highway" not in drivers else _build(HighwayDrivers, drivers["highway"], "drivers.highway",
                                                             name, source),
        source=source)


def to_toml(variant: TrafficVariant) -> str:
    """The variant as a TOML file that :func:`load_variant` reads back equal."""
    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        return f'"{v}"' if isinstance(v, str) else repr(v)

    def table(header: str, obj) -> list[str]:
        rows = [f"{k} = {value(v)}" for k, v in dataclasses.asdict(obj).items() if v is not None]
        return [f"[{header}]", *rows, ""]

    lines = [f"name = {value(variant.name)}", f"description = {value(variant.description)}", "",
             *table("road", variant.road), *table("desired_speed", variant.desired_speed)]
    for vehicle_type in variant.vehicle_types:
        lines += ["[[vehicle_types]]", *table("", vehicle_type)[1:]]
    for sim in ("sumo", "highway"):
        if getattr(variant, sim) is not None:
            lines += table(f"drivers.{sim}", getattr(variant, sim))
    return "\n".join(lines)


def load_variant(path: str | Path) -> TrafficVariant:
    """Read and validate a variant file; a :class:`VariantError` names the field and the file."""
    path = Path(path)
    if not path.is_file():
        raise VariantError(f"no traffic-variant file at {path}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise VariantError(f"{path}: not valid TOML: {error}") from error
    try:
        return from_dict(data, source=str(path))
    except TypeError as error:  # a value of the wrong kind inside a table
        raise VariantError(f"{path}: {error}") from error
