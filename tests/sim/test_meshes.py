"""The shipped meshes: shapes, seed 2's lattice, and regeneration by make_meshes."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

import palp_data
from palp_tools import make_meshes


def _top_z(mesh, x, y):
    """Height and face index of the mesh's top surface above (x, y), by a downward ray."""
    x, y = np.atleast_1d(x), np.atleast_1d(y)
    origins = np.column_stack([x, y, np.full(x.shape, 500.0)])
    dirs = np.tile([0.0, 0.0, -1.0], (len(x), 1))
    tri, ray, locs = mesh.ray.intersects_id(origins, dirs, multiple_hits=False, return_locations=True)
    z, face = np.full(len(x), np.nan), np.zeros(len(x), dtype=int)
    z[ray] = locs[:, 2]
    face[ray] = tri
    return z, face


@pytest.fixture(scope="module")
def lattice():
    return json.loads(palp_data.path("meshes", "breast_lattice.json").read_text())


def test_hemisphere_has_radius_85_4_and_seed1_point_on_it():
    m = trimesh.load(palp_data.path("meshes", "hemisphere.stl"))
    assert m.is_watertight
    assert np.allclose(m.bounds, [[-85.4, -85.4, 0.0], [85.4, 85.4, 85.4]], atol=0.01)
    dome = m.vertices[m.vertices[:, 2] > 1e-6]
    assert np.allclose(np.linalg.norm(dome, axis=1), 85.4, atol=1e-6)
    # seed 1, Fig. 9: (−21.4, 37.0, 74.0) is on the shell (|p| = 85.46 mm)
    z = _top_z(m, -21.4, 37.0)[0]
    assert abs(z - 74.0) < 0.2


def test_breast_is_about_100_mm_across_and_closed():
    m = trimesh.load(palp_data.path("meshes", "breast.stl"))
    assert m.is_watertight and m.is_winding_consistent
    size = m.bounds[1] - m.bounds[0]
    assert np.allclose(size[:2], 100.0, atol=0.5)
    assert 35.0 < size[2] < 45.0


def test_lattice_is_10_mm_with_the_seed2_points_and_sensor(lattice):
    xy = {(p["x"], p["y"]) for p in lattice["points"]}
    assert lattice["pitch_mm"] == 10.0
    assert {(40.0, 60.0), (20.0, 60.0), (60.0, 20.0)} <= xy  # seed 2, Fig. 7 (b)-(d)
    assert lattice["sensor_mm"][:2] == [40.0, 50.0]
    assert all(x % 10 == 0 and y % 10 == 0 for x, y in xy)


def test_lattice_points_lie_on_the_mesh_with_outward_normals(lattice):
    m = trimesh.load(palp_data.path("meshes", "breast.stl"))
    pts = np.array([[p["x"], p["y"], p["z"]] for p in lattice["points"]])
    normals = np.array([p["normal"] for p in lattice["points"]])
    z, tri = _top_z(m, pts[:, 0], pts[:, 1])
    assert np.abs(z - pts[:, 2]).max() < 0.1
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    assert np.all(np.einsum("ij,ij->i", normals, m.face_normals[tri]) > math.cos(math.radians(5.0)))


def test_make_meshes_regenerates_the_shipped_files(tmp_path):
    make_meshes.main(["--out", str(tmp_path)])
    for name in ("hemisphere.stl", "breast.stl", "breast.dxf", "breast_lattice.json"):
        assert (tmp_path / name).read_bytes() == palp_data.path("meshes", name).read_bytes(), name
