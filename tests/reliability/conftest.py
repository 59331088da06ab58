import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import rig as _rig  # noqa: E402


@pytest.fixture
def make_rig():
    """``make_rig(faults, **session)`` builds a lockstep rig; every rig is closed afterwards."""
    made = []

    def make(*args, **kw):
        r = _rig.build(*args, **kw)
        made.append(r)
        return r

    yield make
    for r in made:
        r.close()
