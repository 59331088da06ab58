"""Every shipped scenario's [plant] and [finger] tables load, and its script stays on its model."""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import palp_data
from palp_common.config import from_dict
from palp_sim import FingerConfig, PlantConfig
from palp_sim.finger import VirtualFinger
from palp_sim.surfaces import Sphere, from_mesh_file

SCENARIOS = sorted(Path(palp_data.path("scenarios")).glob("*.toml"))


def _surface(data: dict, where: Path):
    m = data.get("model", {})
    if m.get("surface", "sphere") == "sphere":
        return Sphere(m.get("sphere_radius_mm", 85.4), m.get("sphere_centre_mm", [0.0, 0.0, 0.0]))
    mesh = Path(m["mesh"])
    path = where.parent / mesh if (where.parent / mesh).is_file() else palp_data.path(*mesh.parts)
    return from_mesh_file(path, m.get("mesh_offset_mm", [0.0, 0.0, 0.0]))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_scenario_plant_and_finger_tables_are_valid(path):
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    from_dict(PlantConfig, data.get("plant", {}), "plant")
    finger = from_dict(FingerConfig, data.get("finger", {}), "finger")
    f = VirtualFinger(finger, _surface(data, path))
    for seg in finger.script:
        for p in ([seg.point_mm] if seg.point_mm else []) + list(seg.points_mm or []):
            f.surface_point(p)  # raises, naming the point, when it is off the model


def test_the_board_scenario_is_the_default_session_rendered_by_the_board():
    default, board = (tomllib.loads(Path(palp_data.path("scenarios", n)).read_text(encoding="utf-8"))
                      for n in ("default.toml", "board.toml"))
    assert board.pop("control") == {"render_mode": "board"}
    drop = ("name", "description")
    assert {k: v for k, v in board.items() if k not in drop} == {k: v for k, v in default.items() if k not in drop}
