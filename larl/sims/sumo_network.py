"""SUMO highway networks: the committed defaults, and any lane count, width and speed limit on demand.

A network is one straight edge ``highway`` along +x (as highway-env's ``straight_road_network``:
10 km), ``numLanes`` lanes of ``width`` metres, ``spreadType="center"`` (SUMO lane ``i``, 0 =
rightmost, has its centre at ``y = ((n − 1) / 2 − (n − 1 − i)) · width``). The 4-m, 30-m/s networks
of 3-5 lanes are committed under ``sumo_scenarios/`` (``make sumo-networks`` rebuilds them); any
other request is built with ``netconvert`` into ``<cache>/sumo-networks/`` once and reused only
while the file still describes the request (:func:`read_network`): a stale or foreign file is
rebuilt, never reused.
"""

from __future__ import annotations

import math
import os
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from larl.config import HIGHWAY_SPEED_LIMIT, LANE_WIDTH, SumoConfig
from larl.model_files import cache_dir
from larl.paths import SUMO_SCENARIOS


@dataclass(frozen=True)
class NetworkRequest:
    lanes: int
    lane_width: float = LANE_WIDTH  # [m]
    speed_limit: float = HIGHWAY_SPEED_LIMIT  # [m/s]
    road_length: float = SumoConfig.road_length  # [m]
    edge_id: str = SumoConfig.edge_id

    @property
    def default(self) -> bool:
        """Whether a committed network serves it."""
        return (math.isclose(self.lane_width, LANE_WIDTH) and math.isclose(self.speed_limit, HIGHWAY_SPEED_LIMIT)
                and self.road_length == SumoConfig.road_length and self.edge_id == SumoConfig.edge_id)

    @property
    def stem(self) -> str:
        if self.default:
            return f"highway-{self.lanes}-lanes"
        return (f"highway-{self.lanes}-lanes-{self.lane_width:g}m-{self.speed_limit:g}mps-"
                f"{self.road_length:g}m-{self.edge_id}")


def write_sources(request: NetworkRequest, directory: Path) -> tuple[Path, Path]:
    """The node and edge files of ``request`` in ``directory``."""
    stem = Path(directory) / request.stem
    nodes, edges = stem.with_suffix(".nod.xml"), stem.with_suffix(".edg.xml")
    nodes.write_text(
        "<nodes>\n"
        '    <node id="start" x="0.0" y="0.0"/>\n'
        f'    <node id="end" x="{request.road_length:.1f}" y="0.0"/>\n'
        "</nodes>\n"
    )
    edges.write_text(
        "<edges>\n"
        f'    <edge id="{request.edge_id}" from="start" to="end" numLanes="{request.lanes}" '
        f'width="{request.lane_width:.2f}" speed="{request.speed_limit:.2f}" spreadType="center"/>\n'
        "</edges>\n"
    )
    return nodes, edges


def build(request: NetworkRequest, directory: Path) -> Path:
    """Write the sources and run netconvert in ``directory``; returns the ``.net.xml`` path."""
    from sumolib import checkBinary

    nodes, edges = write_sources(request, directory)
    network = Path(directory) / f"{request.stem}.net.xml"
    subprocess.run([checkBinary("netconvert"), "--node-files", nodes.name, "--edge-files", edges.name,
                    "--output-file", network.name, "--no-turnarounds", "true", "--output.street-names", "false",
                    "--no-warnings", "true"], check=True, capture_output=True, text=True, cwd=directory)
    return network


def read_network(path: Path, edge_id: str = SumoConfig.edge_id) -> NetworkRequest | None:
    """What the network file at ``path`` holds (None: unreadable, or no edge ``edge_id``)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return None
    edge = root.find(f"edge[@id='{edge_id}']")
    if edge is None or not edge.findall("lane"):
        return None
    lanes = edge.findall("lane")
    widths = {float(lane.get("width", "3.2")) for lane in lanes}
    speeds = {float(lane.get("speed")) for lane in lanes}
    length = float(lanes[0].get("length"))
    if len(widths) != 1 or len(speeds) != 1:
        return None
    return NetworkRequest(len(lanes), widths.pop(), speeds.pop(), length, edge_id)


def _matches(found: NetworkRequest | None, request: NetworkRequest) -> bool:
    return (found is not None and found.lanes == request.lanes
            and math.isclose(found.lane_width, request.lane_width, abs_tol=0.005)
            and math.isclose(found.speed_limit, request.speed_limit, abs_tol=0.005)
            and math.isclose(found.road_length, request.road_length, abs_tol=0.5))


def network_for(request: NetworkRequest) -> Path:
    """The ``.net.xml`` for ``request``: a committed one (missing: a clear error), or one built once
    into the cache and checked on every use."""
    if request.default:
        path = SUMO_SCENARIOS / f"{request.stem}.net.xml"
        if not path.is_file():
            raise FileNotFoundError(f"no SUMO network for {request.lanes} lanes at {path}; "
                                    "build it with `make sumo-networks` (sumo_scenarios/generate.py)")
        return path
    directory = cache_dir() / "sumo-networks"
    path = directory / f"{request.stem}.net.xml"
    if _matches(read_network(path, request.edge_id), request):
        return path
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory) as scratch:  # built aside, then moved in whole
        built = build(request, Path(scratch))
        if not _matches(read_network(built, request.edge_id), request):
            raise RuntimeError(f"netconvert built {built.name} that does not hold {request}")
        os.replace(built, path)
    return path
