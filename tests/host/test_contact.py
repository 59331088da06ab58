"""Contact: Eq. 9's line, the sphere of Eq. 10–11, meshes (entry side, grazing, none), thresholds."""
import math

import numpy as np
import pytest
import trimesh
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from palp_host.control.contact import (
    ContactConfig,
    ContactDetector,
    MeshSurface,
    SphereSurface,
    every_polygon_intersect,
    to_platform_frame,
    wrench_line,
)
from palp_host.control.kinematics import rotation_rpy

R_SHELL = 85.4  # seed 1's shell radius


@pytest.fixture(scope="module")
def sphere_mesh():
    return trimesh.creation.icosphere(subdivisions=4, radius=R_SHELL)


@pytest.fixture(scope="module")
def sphere_surface(sphere_mesh):
    return MeshSurface(sphere_mesh)


vec3 = st.tuples(*[st.floats(-1, 1) for _ in range(3)]).map(np.array)


def eq11(f, tau, r):
    """Seed 1's Eq. 11 as printed (f is the reaction there)."""
    f = np.asarray(f, float)
    x1 = np.cross(f, tau) / (f @ f)
    return x1 + f * math.sqrt((r * r - x1 @ x1) / (f @ f))


@settings(max_examples=80, deadline=None)
@given(vec3, vec3)
def test_eq9_line_passes_through_the_point_of_application(point, force):
    assume(np.linalg.norm(force) > 0.1)
    point = 50 * point
    foot, d = wrench_line(force, np.cross(point, force))
    off = point - foot
    np.testing.assert_allclose(np.cross(off, d), 0.0, atol=1e-9)
    assert abs(foot @ d) < 1e-9  # the foot is the closest point to the origin


def test_wrench_line_rejects_zero_force():
    with pytest.raises(ValueError, match="force is zero"):
        wrench_line([0, 0, 0], [1, 2, 3])


@settings(max_examples=80, deadline=None)
@given(st.floats(0.05, 1.4), st.floats(-math.pi, math.pi), vec3)
def test_sphere_entry_point_is_eq11_with_the_reaction_force(polar, azimuth, jitter):
    point = R_SHELL * np.array([math.sin(polar) * math.cos(azimuth), math.sin(polar) * math.sin(azimuth), math.cos(polar)])
    normal = point / R_SHELL
    force = -normal + 0.5 * jitter  # pushing into the shell, not necessarily along the normal
    assume(force @ normal < -0.2)
    tau = np.cross(point, force)
    foot, d = wrench_line(force, tau)
    got, n, face = SphereSurface(R_SHELL).intersect(foot, d)
    np.testing.assert_allclose(got, point, atol=1e-9)
    np.testing.assert_allclose(got, eq11(-force, -tau, R_SHELL), atol=1e-9)
    assert face is None and n @ d < 0


def test_sphere_reports_no_contact_when_the_line_misses():
    foot, d = wrench_line([0, 0, -1.0], np.cross([100.0, 0, 0], [0, 0, -1.0]))
    assert SphereSurface(R_SHELL).intersect(foot, d) is None


def test_upper_hemisphere_ignores_entries_through_the_open_bottom():
    foot, d = wrench_line([0, 0, 1.0], np.cross([10.0, 0, 0], [0, 0, 1.0]))
    assert SphereSurface(R_SHELL, upper_only=True).intersect(foot, d) is None
    assert SphereSurface(R_SHELL).intersect(foot, d) is not None


@settings(max_examples=60, deadline=None)
@given(st.floats(0.05, 2.8), st.floats(-math.pi, math.pi), vec3)
def test_mesh_contact_on_a_sphere_mesh_is_on_the_sphere(sphere_surface, polar, azimuth, jitter):
    point = R_SHELL * np.array([math.sin(polar) * math.cos(azimuth), math.sin(polar) * math.sin(azimuth), math.cos(polar)])
    force = -point / R_SHELL + 0.3 * jitter
    assume(force @ point < -0.3 * R_SHELL)
    foot, d = wrench_line(force, np.cross(point, force))
    got, n, face = sphere_surface.intersect(foot, d)
    # an icosphere of level 4 lies within 0.1 % of r inside the true sphere
    assert np.linalg.norm(got) == pytest.approx(R_SHELL, rel=2e-3)
    exact, _, _ = SphereSurface(R_SHELL).intersect(foot, d)
    assert np.linalg.norm(got - exact) < 1.0
    assert n @ d < 0


@settings(max_examples=60, deadline=None)
@given(vec3, vec3)
def test_embree_and_every_polygon_agree(sphere_surface, point, force):
    assume(np.linalg.norm(force) > 0.2)
    foot, d = wrench_line(force, np.cross(60 * point, force))
    a = sphere_surface.intersect(foot, d)
    b = every_polygon_intersect(sphere_surface.triangles, foot, d, sphere_surface.face_normals)
    assert (a is None) == (b is None)
    if a is not None:
        np.testing.assert_allclose(a[0], b[0], atol=1e-7)


def test_mesh_entry_side_flips_with_the_force_direction(sphere_surface):
    # the same line through the centre: pushing down enters at the top, pushing up at the bottom
    down = sphere_surface.intersect(np.zeros(3), np.array([0.0, 0.0, -1.0]))
    up = sphere_surface.intersect(np.zeros(3), np.array([0.0, 0.0, 1.0]))
    assert down[0][2] == pytest.approx(R_SHELL, rel=1e-3)
    assert up[0][2] == pytest.approx(-R_SHELL, rel=1e-3)


def test_grazing_line_just_inside_hits_and_just_outside_misses(sphere_surface, sphere_mesh):
    # along x at height z: the mesh's silhouette is inside the true sphere; probe around the top vertex
    top = sphere_mesh.vertices[np.argmax(sphere_mesh.vertices[:, 2])][2]
    d = np.array([1.0, 0.0, 0.0])
    assert sphere_surface.intersect(np.array([0.0, 0.0, top - 1e-3]), d) is not None
    assert sphere_surface.intersect(np.array([0.0, 0.0, top + 1e-3]), d) is None


def test_mesh_line_that_misses_is_no_contact(sphere_surface):
    assert sphere_surface.intersect(np.array([0.0, 200.0, 0.0]), np.array([0.0, 0.0, -1.0])) is None


def test_open_shell_pressed_from_inside_is_no_contact():
    # an upper hemisphere shell (open), normals out: a line pushing outward from below hits only back faces
    full = trimesh.creation.icosphere(subdivisions=3, radius=50.0)
    keep = full.triangles_center[:, 2] > 0
    shell = full.submesh([np.flatnonzero(keep)], append=True)
    s = MeshSurface(shell)
    assert s.intersect(np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])) is None
    hit = s.intersect(np.array([5.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]))
    assert hit is not None and hit[0][2] > 45.0


def test_back_faces_before_the_entry_are_skipped():
    # a sheet facing down (normal −z) above a plate facing up: pushing down, the ray meets the
    # sheet's back first; the contact is the plate's top, where the force pushes in
    sheet = trimesh.Trimesh(
        vertices=[[-30, -30, 30], [30, -30, 30], [30, 30, 30], [-30, 30, 30]], faces=[[0, 2, 1], [0, 3, 2]]
    )
    assert sheet.face_normals[0][2] < 0
    plate = trimesh.creation.box(extents=[40, 40, 2])
    s = MeshSurface(trimesh.util.concatenate([sheet, plate]))
    hit = s.intersect(np.array([1.0, 2.0, 0.0]), np.array([0.0, 0.0, -1.0]))
    assert hit[0][2] == pytest.approx(1.0)
    assert hit[1] @ [0, 0, 1] == pytest.approx(1.0)
    slow = every_polygon_intersect(s.triangles, np.array([1.0, 2.0, 0.0]), np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(slow[0], hit[0], atol=1e-9)


def test_detector_needs_the_on_threshold_and_keeps_contact_down_to_the_off_threshold():
    det = ContactDetector(SphereSurface(R_SHELL), ContactConfig(on_threshold_n=0.3, off_threshold_n=0.1))
    p = np.array([0.0, 0.0, R_SHELL])

    def push(mag):
        f = np.array([0.0, 0.0, -mag])
        return det.update(f, np.cross(p, f))

    assert push(0.2) is None
    assert push(0.35) is not None
    assert push(0.2) is not None  # hysteresis keeps it
    assert push(0.05) is None
    assert push(0.2) is None


def test_detector_contact_carries_point_normal_and_force():
    det = ContactDetector(SphereSurface(R_SHELL), ContactConfig())
    p = np.array([-21.4, 37.0, 74.0])  # seed 1's test point (on r ≈ 88 mm, scaled to the shell)
    p = p / np.linalg.norm(p) * R_SHELL
    f = -p / R_SHELL * 2.0
    c = det.update(f, np.cross(p, f))
    np.testing.assert_allclose(c.point_mm, p, atol=1e-9)
    np.testing.assert_allclose(c.normal, p / R_SHELL, atol=1e-12)
    np.testing.assert_allclose(c.force_n, f)


def test_mesh_moves_with_the_platform_pose():
    # world-frame wrench at a tilted pose, rotated into the platform frame, finds the platform-frame point
    h = np.array([0.0, 0.0, 0.0, 0.2, 0.1, -0.05])
    R = rotation_rpy(*h[3:])
    p_platform = np.array([10.0, -20.0, math.sqrt(R_SHELL**2 - 500.0)])
    p_world = R @ p_platform
    f_world = -p_world / R_SHELL
    f_p, tau_p = to_platform_frame(R, f_world, np.cross(p_world, f_world))
    c = ContactDetector(SphereSurface(R_SHELL)).update(f_p, tau_p)
    np.testing.assert_allclose(c.point_mm, p_platform, atol=1e-9)


def test_unknown_engine_is_a_clear_error(sphere_mesh):
    with pytest.raises(ValueError, match="unknown mesh engine"):
        MeshSurface(sphere_mesh, engine="rtree")


def test_every_polygon_engine_gives_the_same_contact(sphere_mesh, sphere_surface):
    slow = MeshSurface(sphere_mesh, engine="every-polygon")
    foot, d = np.array([3.0, -4.0, 0.0]), np.array([0.0, 0.6, -0.8])
    np.testing.assert_allclose(slow.intersect(foot, d)[0], sphere_surface.intersect(foot, d)[0], atol=1e-7)


def test_contact_config_rejects_off_above_on():
    from palp_common.config import ConfigError, from_dict

    with pytest.raises(ConfigError, match="contact.off_threshold_n"):
        from_dict(ContactConfig, {"on_threshold_n": 0.2, "off_threshold_n": 0.5}, "contact")


def test_missing_embree_warns_loudly_and_still_answers(monkeypatch, sphere_mesh):
    import sys

    monkeypatch.setitem(sys.modules, "embreex", None)
    monkeypatch.setitem(sys.modules, "embreex.rtcore_scene", None)
    monkeypatch.setitem(sys.modules, "embreex.mesh_construction", None)
    with pytest.warns(RuntimeWarning, match="embreex is not installed"):
        s = MeshSurface(sphere_mesh)
    assert s.engine == "every-polygon"
    assert s.intersect(np.zeros(3), np.array([0.0, 0.0, -1.0]))[0][2] == pytest.approx(R_SHELL, rel=1e-3)


def test_line_filter_keeps_a_fixed_point_while_the_force_ramps():
    # f and τ = r × f through the same linear filter stay a wrench of the same point r: the line
    # filter must not move a stationary contact, however fast the push changes
    det = ContactDetector(SphereSurface(R_SHELL), ContactConfig(line_filter_time_constant_s=0.02))
    p = np.array([-21.4, 37.0, 74.0])
    p = p / np.linalg.norm(p) * R_SHELL
    n = p / R_SHELL
    for k in range(400):
        mag = min(2.0, 0.01 * k) * (1.0 + 0.3 * math.sin(0.2 * k))
        c = det.update(-n * mag, np.cross(p, -n * mag), 1e-3)
        if c is not None:
            np.testing.assert_allclose(c.point_mm, p, atol=1e-9)
            np.testing.assert_allclose(c.force_n, -n * mag)  # the reported force is unfiltered
    assert c is not None


def test_line_filter_is_the_first_order_low_pass_of_the_wrench():
    cfg = ContactConfig(line_filter_time_constant_s=0.01)
    det = ContactDetector(None, cfg)
    rng = np.random.default_rng(3)
    w = rng.normal(size=(50, 6))
    alpha = math.exp(-1e-3 / 0.01)
    ref = w[0].copy()
    for k in range(50):
        f, tau = det._line_wrench(w[k, :3], w[k, 3:], 1e-3)
        if k:
            ref = alpha * ref + (1.0 - alpha) * w[k]
        np.testing.assert_allclose(np.concatenate((f, tau)), ref, rtol=1e-12, atol=1e-15)
    det.reset()  # forgets the filter: the next wrench starts it afresh
    f, tau = det._line_wrench(w[7, :3], w[7, 3:], 1e-3)
    np.testing.assert_allclose(np.concatenate((f, tau)), w[7])
    # without a time step (or with the filter off) the line is drawn from the wrench as given
    f, tau = ContactDetector(None, ContactConfig(line_filter_time_constant_s=0.0))._line_wrench(w[1, :3], w[1, 3:], 1e-3)
    np.testing.assert_allclose(np.concatenate((f, tau)), w[1])
    f, tau = det._line_wrench(w[2, :3], w[2, 3:], None)
    np.testing.assert_allclose(np.concatenate((f, tau)), w[2])


def test_line_filter_takes_noise_out_of_the_point():
    # torque noise of σ moves the line by ~σ/|f|; the filter averages it down
    rng = np.random.default_rng(5)
    p = np.array([0.0, 0.0, R_SHELL])
    f = np.array([0.0, 0.0, -1.0])
    errs = {}
    for tc in (0.0, 0.02):
        det = ContactDetector(SphereSurface(R_SHELL), ContactConfig(line_filter_time_constant_s=tc))
        e = []
        for k in range(2000):
            c = det.update(f, np.cross(p, f) + rng.normal(0.0, 1.0, 3), 1e-3)
            if k > 200:
                e.append(np.linalg.norm(c.point_mm - p))
        errs[tc] = float(np.sqrt(np.mean(np.square(e))))
    assert errs[0.02] < 0.25 * errs[0.0]


def test_a_bad_line_filter_time_constant_names_the_key():
    from palp_common.config import ConfigError, from_dict
    from palp_host.control.pipeline import PipelineConfig

    with pytest.raises(ConfigError, match="contact.line_filter_time_constant_s"):
        from_dict(PipelineConfig, {"contact": {"line_filter_time_constant_s": -0.02}}, "pipeline")
