"""Build the SUMO highway networks: ``python sumo_scenarios/generate.py`` (``make sumo-networks``).

For each lane count in ``SUMO_LANE_COUNTS`` it writes plain-XML sources and runs ``netconvert``:

    sumo_scenarios/highway-<n>-lanes.nod.xml   two nodes, (0, 0) and (road length, 0)
    sumo_scenarios/highway-<n>-lanes.edg.xml   one edge "highway": n lanes, 4.0 m wide, centred
    sumo_scenarios/highway-<n>-lanes.net.xml   the network larl's SUMO backend loads

The road is straight along +x, as highway-env's (``RoadNetwork.straight_road_network``: 10 km,
lane speed limit 30 m/s); ``spreadType="center"`` puts the edge line in the middle of the road,
so SUMO lane ``i`` (0 = rightmost) has its centre at ``y = ((n − 1) / 2 − (n − 1 − i)) · 4``.
The built networks are committed; this script only needs rerunning after a change to
``larl.config.SumoConfig``'s road settings.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from larl.config import LANE_WIDTH, SUMO_LANE_COUNTS, SumoConfig  # noqa: E402


def write_sources(lanes: int, config: SumoConfig, directory: Path) -> tuple[Path, Path]:
    """The node and edge files for a ``lanes``-lane highway."""
    stem = directory / f"highway-{lanes}-lanes"
    nodes, edges = stem.with_suffix(".nod.xml"), stem.with_suffix(".edg.xml")
    nodes.write_text(
        "<nodes>\n"
        '    <node id="start" x="0.0" y="0.0"/>\n'
        f'    <node id="end" x="{config.road_length:.1f}" y="0.0"/>\n'
        "</nodes>\n"
    )
    edges.write_text(
        "<edges>\n"
        f'    <edge id="{config.edge_id}" from="start" to="end" numLanes="{lanes}" width="{LANE_WIDTH:.1f}" '
        f'speed="{config.lane_speed_limit:.1f}" spreadType="center"/>\n'
        "</edges>\n"
    )
    return nodes, edges


def build(lanes: int, config: SumoConfig | None = None, directory: Path = HERE) -> Path:
    """Write the sources and run netconvert; returns the ``.net.xml`` path."""
    from sumolib import checkBinary

    config = config or SumoConfig()
    nodes, edges = write_sources(lanes, config, directory)
    network = directory / f"highway-{lanes}-lanes.net.xml"
    subprocess.run([checkBinary("netconvert"), "--node-files", nodes.name, "--edge-files", edges.name,
                    "--output-file", network.name, "--no-turnarounds", "true", "--output.street-names", "false",
                    "--no-warnings", "true"], check=True, capture_output=True, text=True, cwd=directory)
    return network


def main() -> None:
    for lanes in SUMO_LANE_COUNTS:
        print(build(lanes).relative_to(HERE.parent))


if __name__ == "__main__":
    main()
