"""Shared fixtures for the protocol tests."""
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "protocol" / "vectors" / "golden.json"


@pytest.fixture(scope="session")
def golden():
    return json.loads(VECTORS.read_text())
