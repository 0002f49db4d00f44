"""A plain (non-editable) wheel finds its networks, protocols, traffic variants and default
checkpoint, and evaluates from a directory outside the checkout."""

from __future__ import annotations

import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHECK = """
import larl, larl.paths as paths
from larl.evaluate import default_checkpoint
from larl.protocols import get_protocol
from larl.sims.sumo_network import NetworkRequest, network_for
from larl.variants import load_variant
assert not paths.CHECKOUT and larl.__file__.startswith(sys.prefix), larl.__file__
assert network_for(NetworkRequest(5)).is_file() and get_protocol("challenging")
assert load_variant(paths.VARIANTS / "heavy-vehicles.toml").vehicle_types
for protocol in get_protocol("all"):
    assert default_checkpoint("larl", protocol.scenarios).is_file(), protocol.name
"""


def test_a_plain_wheel_finds_its_data_and_evaluates(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path / "wheel")], check=True, capture_output=True)
    (wheel,) = (tmp_path / "wheel").glob("larl-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               check=True, capture_output=True, text=True).stdout.strip())
    # the dependencies from this environment (its own .pth files, the editable larl's among them, are not read)
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--prefix", str(venv), str(wheel)],
                   check=True, capture_output=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    subprocess.run([python, "-c", "import sys\n" + CHECK], check=True, cwd=work)
    subprocess.run([python, "-m", "larl.evaluate", "--sim", "sumo", "--decider", "keep", "--scenario",
                    "lane-3-density-1.0", "--tracks", "1", "--duration", "1"], check=True, cwd=work,
                   capture_output=True)
    assert list((work / "eval" / "results" / "runs").glob("sumo__keep__*/tracks/*/000.json.gz"))
