"""The wheel installs only modules whose names say "palp", and ships the data the session needs."""
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    (whl,) = out.glob("palp-*.whl")
    with zipfile.ZipFile(whl) as z:
        return z.namelist()


def test_every_top_level_module_says_palp(wheel):
    tops = {n.split("/")[0] for n in wheel if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops and all(t.startswith("palp_") for t in tops), sorted(tops)


def test_default_scenario_and_rig_are_in_the_wheel(wheel):
    assert "palp_data/rig/default.toml" in wheel
    assert "palp_data/scenarios/default.toml" in wheel


def test_firmware_ships_as_plain_python_files(wheel):
    assert "palp_fw/board.py" in wheel
