"""Fixtures for the firmware tests: real MicroPython (npm wasm port under node) and the
simulated closed loop (palp_fw.ports.sim on palp_sim's plant over python-can's virtual bus).

MicroPython tests skip when node or the npm package is missing, unless PALP_REQUIRE_MICROPYTHON=1
(CI), in which case they fail and say what to install.
"""
from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# the suite runs with --import-mode=importlib: make this folder's helper modules (fw_*.py) importable
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fw_paths import MP_PACKAGE, ROOT, RUNNER  # noqa: E402

_channels = itertools.count()


class MicroPython:
    """Runs code under the npm MicroPython with the firmware on its path (see mp_runner.mjs)."""

    def __init__(self, node: str):
        self.node = node

    def run(self, *, code: str | None = None, file: Path | None = None,
            data: dict[Path, str] | None = None, timeout: float = 120.0) -> subprocess.CompletedProcess:
        cmd = [self.node, str(RUNNER)]
        cmd += ["--code", code] if code is not None else ["--file", str(file)]
        for host_path, fs_path in (data or {}).items():
            cmd += ["--data", f"{host_path}={fs_path}"]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.fixture(scope="session")
def micropython() -> MicroPython:
    node = shutil.which("node")
    missing = None
    if node is None:
        missing = "node (Node.js >= 18) is not on PATH"
    elif not MP_PACKAGE.is_file():
        missing = ("the npm package @micropython/micropython-webassembly-pyscript is not installed: "
                   f"run `npm install @micropython/micropython-webassembly-pyscript` in {ROOT}")
    if missing:
        if os.environ.get("PALP_REQUIRE_MICROPYTHON") == "1":
            pytest.fail(f"PALP_REQUIRE_MICROPYTHON=1 but {missing}")
        pytest.skip(missing)
    return MicroPython(node)


@pytest.fixture
def virtual_channel() -> str:
    """A fresh python-can virtual channel name per test (no cross-talk between tests)."""
    return f"palp-fw-test-{os.getpid()}-{next(_channels)}"
