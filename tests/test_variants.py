"""Traffic variants: files round-trip, bad files name the field and the file, both simulators build
what a variant asks for (read back through highway-env and libsumo), SUMO's imperfection acts,
a truck's collision is seen at its bumper, cached networks are checked, runs record the variant."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from larl.config import get_scenario
from larl.deciders import DECIDERS
from larl.env import LARLEnv
from larl.evaluate import main as evaluate
from larl.paths import VARIANTS
from larl.sims import make_simulator
from larl.sims.placement import initial_traffic
from larl.state import Control
from larl.variants import (
    HighwayDrivers,
    Road,
    SumoDrivers,
    TrafficVariant,
    VariantError,
    VehicleType,
    load_variant,
    to_toml,
)

LIMITS = (-8.0, 5.0, 0.3)
TRUCKS = TrafficVariant("trucks", road=Road(lane_width=3.5, speed_limit=33.0),
                        vehicle_types=(VehicleType("car", 0.5), VehicleType("truck", 0.5, 15.0, 2.5, 1.0, 3.0)),
                        sumo=SumoDrivers("Krauss", sigma=0.3, tau=1.2, lc_assertive=2.0),
                        highway=HighwayDrivers(time_wanted=1.2, politeness=0.3))


def write(tmp_path, text: str, name: str = "variant"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_every_committed_variant_loads_and_round_trips(tmp_path):
    files = sorted(VARIANTS.glob("*.toml"))
    assert len(files) >= 8
    for path in files:
        variant = load_variant(path)
        assert variant.name == path.stem and variant.description
        assert load_variant(write(tmp_path, to_toml(variant), "copy")) == variant
    assert load_variant(write(tmp_path, to_toml(TRUCKS))) == TRUCKS


@pytest.mark.parametrize("text,message", [
    ('name = "x"\nlanes = 3\n', "unknown key 'lanes'"),
    ('name = "x"\n[road]\nwidth = 3.0\n', "road: unknown key 'width'"),
    ('name = "x"\n[[vehicle_types]]\nname = "car"\nshare = 0.5\n', "vehicle_types.share: shares sum to 0.5"),
    ('name = "x"\n[[vehicle_types]]\nname = "car"\nshare = 1.0\nlength = -5.0\n',
     "vehicle_types[0].length: must be a number > 0"),
    ('name = "x"\n[drivers.sumo]\ncar_follow_model = "Wiedemann"\n', "unknown model 'Wiedemann'"),
    ('name = "x"\n[drivers.sumo]\nsigma = 0.5\n', "SUMO's IDM has no driver imperfection"),
    ('name = "x"\n[road]\nlane_width = 3.0\n[[vehicle_types]]\nname = "bus"\nshare = 1.0\nwidth = 3.2\n',
     "vehicle_types[0].width: 3.2 m is not narrower than the 3.0-m lane"),
    ('name = "x"\n[drivers.vissim]\ncc0 = 1.5\n', "unknown simulator 'vissim'"),
    ('name = "x"\n[drivers.highway]\nclear_crashes = 1\n', "clear_crashes: must be true or false"),
    ('name = "x"\n[road\n', "not valid TOML"),
])
def test_bad_files_name_the_field_and_the_file(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(VariantError, match=re.escape(message)) as error:
        load_variant(path)
    assert str(path) in str(error.value)


def test_a_variant_runs_only_where_it_can_be_expressed(tmp_path, capsys):
    sumo_only = TrafficVariant("sumo-only", sumo=SumoDrivers("Krauss", sigma=0.5))
    sumo_only.check_simulator("sumo")
    assert sumo_only.unsupported_in("sumo") is None
    assert "unknown simulator 'carla'" in str(sumo_only.unsupported_in("carla"))
    with pytest.raises(VariantError, match="drivers.sumo: sets sumo's driver models only"):
        sumo_only.check_simulator("highway")
    with pytest.raises(SystemExit):
        evaluate(["--decider", "keep", "--variant", str(VARIANTS / "imperfect-drivers.toml"), "--scenario",
                  "lane-3-density-1.0", "--tracks", "1", "--out", str(tmp_path / "x")])
    assert "the highway simulator cannot express them" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("sim", ["highway", "sumo"])
def test_each_simulator_builds_the_variant_it_is_given(sim):
    env = LARLEnv("lane-3-density-2.0", simulator=sim, variant=TRUCKS)
    try:
        env.reset(seed=3)
        state = env.state
        assert state.lane_width == 3.5
        placed = initial_traffic(env.config.scenario, 3, TRUCKS)
        kinds = {(v.length, v.width) for v in state.others}
        assert kinds == {(5.0, 2.0), (15.0, 2.5)}
        # the same initial traffic as placed (and so in both simulators)
        assert sorted(round(v.x, 6) for v in state.others) == sorted(round(p.x, 6) for p in placed[1:])
        others = sorted(state.others, key=lambda v: v.id)  # ids follow the placement's order
        assert [v.y for v in others] == pytest.approx([p.lane * 3.5 for p in placed[1:]], abs=1e-6)
        assert [v.length for v in others] == [p.length for p in placed[1:]]
        for ego_body, other in ((state.ego, o) for o in state.others if o.lane == state.ego.lane):
            assert abs(other.x - ego_body.x) >= (ego_body.length + other.length) / 2  # sized placement: no overlap
        if sim == "highway":
            road = env.sim.env.unwrapped.road
            lane = road.network.get_lane(("0", "1", 0))
            assert (lane.width, lane.speed_limit) == (3.5, 33.0)
            trucks = [v for v in road.vehicles[1:] if v.LENGTH == 15.0]
            assert trucks and all(v.TIME_WANTED == 1.2 and v.POLITENESS == 0.3 and v.COMFORT_ACC_MAX == 1.0
                                  and v.COMFORT_ACC_MIN == -3.0 for v in trucks)
        else:
            import libsumo

            assert libsumo.lane.getWidth("highway_0") == 3.5 and libsumo.lane.getMaxSpeed("highway_0") == 33.0
            assert libsumo.vehicletype.getImperfection("background-truck") == 0.3
            assert libsumo.vehicletype.getTau("background-truck") == 1.2
            assert libsumo.vehicletype.getLength("background-truck") == 15.0
            assert libsumo.vehicletype.getAccel("background-truck") == 1.0
            truck = next(v for v in libsumo.vehicle.getIDList() if libsumo.vehicle.getTypeID(v) == "background-truck")
            assert float(libsumo.vehicle.getParameter(truck, "laneChangeModel.lcAssertive")) == 2.0
        for _ in range(10):
            env.step(1)
    finally:
        env.close()


def test_imperfection_changes_background_speeds_in_sumo():
    def speeds(sigma: float) -> np.ndarray:
        variant = TrafficVariant(f"krauss-{sigma}", sumo=SumoDrivers("Krauss", sigma=sigma))
        sim = make_simulator("sumo", get_scenario("lane-3-density-1.0", vehicles_count=10), LIMITS, variant)
        try:
            sim.reset(seed=1)
            for _ in range(25):
                state = sim.step(Control(0.0, 0.0)).state
            return np.array([v.speed for v in sorted(state.others, key=lambda v: v.id)])
        finally:
            sim.close()

    calm, again, dawdling = speeds(0.0), speeds(0.0), speeds(0.5)
    assert np.array_equal(calm, again)  # σ = 0 is deterministic
    assert np.abs(dawdling - calm).max() > 0.1 and dawdling.mean() < calm.mean()  # dawdlers are slower


@pytest.mark.parametrize("sim", ["highway", "sumo"])
def test_a_trucks_collision_is_seen_at_its_bumper(sim):
    trucks = TrafficVariant("all-trucks", vehicle_types=(VehicleType("truck", 1.0, 15.0, 2.5),),
                            sumo=SumoDrivers(), highway=HighwayDrivers())
    scenario = get_scenario("lane-3-density-1.0", vehicles_count=1)
    seed = next(s for s in range(50) if (p := initial_traffic(scenario, s, trucks))[1].lane == p[0].lane)
    simulator = make_simulator(sim, scenario, LIMITS, trucks)
    try:
        state = simulator.reset(seed=seed)
        for _ in range(150):
            result = simulator.step(Control(5.0, 0.0))
            (truck,) = result.state.others
            gap = truck.x - result.state.ego.x - (truck.length + result.state.ego.length) / 2
            if result.collision:
                break
            assert gap > -0.1  # no overlap goes unseen
            state = result.state
        assert result.collision and gap <= 0.0
        assert gap > -(state.ego.speed - truck.speed + 5.0) * 0.2 - 0.5  # seen within the step it began
    finally:
        simulator.close()


def test_a_cached_network_that_does_not_match_is_rebuilt(tmp_path, monkeypatch):
    from larl.sims.sumo_network import NetworkRequest, network_for, read_network

    monkeypatch.setenv("LARL_CACHE", str(tmp_path))
    request = NetworkRequest(2, lane_width=3.0, speed_limit=25.0)
    path = network_for(request)
    assert read_network(path) == request and path.is_relative_to(tmp_path)
    path.write_text(path.read_text().replace('width="3.00"', 'width="3.60"'))  # someone edited it
    assert read_network(network_for(request)).lane_width == 3.0
    path.write_text("not xml")
    assert read_network(network_for(request)) == request


def test_a_varied_run_records_its_variant_and_cannot_pass_for_a_default_one(tmp_path):
    variant_file = VARIANTS / "narrow-lanes.toml"
    out = tmp_path / "run"
    evaluate(["--decider", "keep", "--sim", "sumo", "--variant", str(variant_file), "--scenario",
              "lane-3-density-1.0", "--tracks", "1", "--duration", "2", "--out", str(out)])
    config = json.loads((out / "config.json").read_text())
    assert config["traffic_variant"] == load_variant(variant_file).record()
    assert config["traffic_variant_resolved"]["vtypes"]["background"]["carFollowModel"] == "IDM"
    with pytest.raises(SystemExit, match="differs in: traffic_variant"):
        evaluate(["--decider", "keep", "--sim", "sumo", "--scenario", "lane-3-density-1.0", "--tracks", "1",
                  "--duration", "2", "--out", str(out)])
    assert math.isclose(json.loads((out / "config.json").read_text())["traffic_variant"]["road"]["lane_width"], 3.25)


def test_robustness_runs_skip_what_a_simulator_cannot_express_and_report_the_paired_change(tmp_path, monkeypatch):
    from larl.report import build
    from larl.robustness import commands, default_deciders

    paper_baselines = {"dqn-mlp", "dqn-cnn", "ppo-mlp", "ppo-attention", "so-dm", "drb-fsm"}
    assert {"keep", "rule", "larl"} | paper_baselines <= set(default_deciders()) <= set(DECIDERS)
    files = [VARIANTS / "imperfect-drivers.toml", VARIANTS / "narrow-lanes.toml"]
    runs, skipped = commands(files, ["keep", "larl"], ["sumo", "highway"], "challenging", 1, 2)
    assert len(runs) == 6 and skipped == [s for s in skipped if s.startswith("imperfect-drivers in highway")]
    monkeypatch.chdir(VARIANTS.parent.parent)  # run from the checkout: the command (summary.md) names the file so
    shown = {line[line.index("--variant") + 1] for line in commands(files, ["keep"], ["sumo"], "challenging", 1, 2)[0]}
    assert shown == {"eval/variants/imperfect-drivers.toml", "eval/variants/narrow-lanes.toml"}
    monkeypatch.undo()
    assert all(("--compile" in line) == ("larl" in line) for line in runs)

    out = tmp_path / "runs"
    common = ["--decider", "keep", "--scenario", "lane-4-density-2.0", "--tracks", "2", "--duration", "3"]
    for sim in ("sumo", "highway"):
        evaluate([*common, "--sim", sim, "--out", str(out / f"{sim}__default")])
        evaluate([*common, "--sim", sim, "--variant", str(files[1]), "--out", str(out / f"{sim}__narrow")])
    lines = build(out, tmp_path / "report", readme=None, shortened=True)
    table = (tmp_path / "report" / "robustness.csv").read_text()
    assert "narrow-lanes" in table and table.count("\n") == 3  # header + one row per simulator
    assert (tmp_path / "report" / "fig_robustness.png").stat().st_size > 5_000
    assert any("| Lane keep + MPC | 2 |" in line for line in lines if "Paired" not in line)  # default tables intact


def test_the_robustness_figure_tells_a_variant_a_simulator_cannot_express_from_one_not_run():
    from larl.report import expressible

    assert not expressible("imperfect-drivers", "highway")  # SUMO's Krauss σ only
    assert expressible("imperfect-drivers", "sumo") and expressible("narrow-lanes", "highway")
    assert expressible("default", "highway") and expressible("a-variant-without-a-file", "sumo")


@pytest.mark.parametrize("argv", [["--workers", "0"], ["--tracks", "0"], ["--threads", "-1"],
                                  ["--deciders", "nope"], ["--variants", "missing.toml"]])
def test_robustness_refuses_bad_options_before_any_run(argv, capsys):
    from larl.robustness import main

    with pytest.raises(SystemExit) as stop:
        main(argv)
    printed = capsys.readouterr()
    assert stop.value.code == 2 and "error:" in printed.err and "python -m larl.evaluate" not in printed.out


def test_the_env_passes_a_simulators_own_settings():
    from larl.config import SumoConfig

    env = LARLEnv("lane-3-density-1.0", simulator="sumo", vehicles_count=2,
                  simulator_settings={"config": SumoConfig(lane_change_duration=0.0, tau=1.0)})
    try:
        env.reset(seed=0)
        import libsumo

        assert libsumo.vehicletype.getTau("background") == 1.0
    finally:
        env.close()
    with pytest.raises(TypeError, match="stock_reversing"):
        LARLEnv("lane-3-density-1.0", simulator="sumo", simulator_settings={"stock_reversing": True})
    with pytest.raises(ValueError, match="IDM has no driver imperfection"):
        SumoConfig(sigma=0.5)


def test_cleared_crashes_leave_highway_envs_road_and_change_nothing_else():
    """lane-3-density-3.0, seed 100001: two background vehicles collide in the first 3 s (highway-env's
    initial placement); by default they stay on the road, stopped; under ``cleared-crashes`` they
    are gone, and a seed without a background crash runs exactly as in the default traffic."""
    cleared = load_variant(VARIANTS / "cleared-crashes.toml")
    assert cleared.unsupported_in("highway") is None and cleared.unsupported_in("sumo") is not None

    def run(variant, seed: int, steps: int = 15):
        env = LARLEnv("lane-3-density-3.0", simulator="highway", variant=variant)
        env.reset(seed=seed)
        for _ in range(steps):
            env.step(1)
        road = env.sim.env.unwrapped.road
        return env.state, len(road.vehicles), sum(v.crashed for v in road.vehicles)

    (_, count, crashed), (_, count_cleared, crashed_cleared) = run(None, 100001), run(cleared, 100001)
    assert crashed >= 2 and crashed_cleared == 0 and count_cleared == count - crashed
    default, cleared_state = run(None, 100000)[0], run(cleared, 100000)[0]
    assert cleared_state == default
