"""Build the committed SUMO highway networks: ``python sumo_scenarios/generate.py`` (``make sumo-networks``).

For each lane count in ``SUMO_LANE_COUNTS`` it writes plain-XML sources and runs ``netconvert``
(:mod:`larl.sims.sumo_network`, which also builds other lane widths and speed limits on demand):

    sumo_scenarios/highway-<n>-lanes.nod.xml   two nodes, (0, 0) and (road length, 0)
    sumo_scenarios/highway-<n>-lanes.edg.xml   one edge "highway": n lanes, 4.0 m wide, centred
    sumo_scenarios/highway-<n>-lanes.net.xml   the network larl's SUMO backend loads

The road is straight along +x, as highway-env's (``RoadNetwork.straight_road_network``: 10 km,
lane speed limit 30 m/s). The built networks are committed; this script only needs rerunning
after a change to the road's defaults (``larl.config``).
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from larl.config import SUMO_LANE_COUNTS  # noqa: E402
from larl.sims.sumo_network import NetworkRequest, build  # noqa: E402


def main(directory: Path = HERE) -> None:
    for lanes in SUMO_LANE_COUNTS:
        print(build(NetworkRequest(lanes), directory))


if __name__ == "__main__":
    main()
