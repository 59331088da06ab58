"""Record builders produce schema-valid, JSON-safe records in the documented units and frames."""
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
import sample
from hypothesis import given
from hypothesis import strategies as st

from palp_host.log import topics
from palp_host.log.reader import check_record

finite = st.floats(-1e6, 1e6, allow_nan=False)
angles = st.floats(-math.pi, math.pi, allow_nan=False)
poses = st.tuples(finite, finite, finite, angles, angles, angles).map(np.array)


def _valid(topic: str, rec: dict) -> list[str]:
    json.dumps(rec, allow_nan=False)  # raises on NaN/inf or non-JSON types
    return check_record(topics.TOPICS[topic].schema, rec)


def test_every_topic_has_a_named_object_schema():
    for t in topics.TOPICS.values():
        assert t.schema["type"] == "object" and t.schema["title"] == t.schema_name


def test_topic_constants_are_registered():
    for name in (topics.CAN_FRAMES, topics.TELEMETRY, topics.SETPOINT, topics.CYCLE, topics.TRUTH,
                 topics.EVENTS, topics.SCENE, topics.TF, *topics.CYCLE_TOPICS):
        assert name in topics.TOPICS


@given(st.integers(0, 0x1FFFFFFF), st.binary(max_size=64), st.booleans(), st.sampled_from(["tx", "rx"]))
def test_can_frame_record_keeps_id_flags_and_bytes(can_id, data, fd, direction):
    import can

    msg = can.Message(timestamp=1.5, arbitration_id=can_id, is_extended_id=True, is_fd=fd,
                      bitrate_switch=fd, data=data if fd else data[:8])
    rec = topics.can_frame_record(direction, msg)
    assert _valid(topics.CAN_FRAMES, rec) == []
    assert (rec["id"], rec["fd"], bytes.fromhex(rec["data"]), rec["t_s"]) == (can_id, fd, bytes(msg.data), 1.5)


def test_can_frame_record_rejects_unknown_direction():
    with pytest.raises(ValueError, match="direction"):
        topics.can_frame_record("up", sample.can_msg(0))


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=6, max_size=6))
def test_non_finite_values_become_null(values):
    tel = sample.telemetry(1)
    tel.link_mm = np.array(values)
    rec = topics.telemetry_record(tel)
    assert _valid(topics.TELEMETRY, rec) == []
    assert [v is None for v in rec["link_mm"]] == [not math.isfinite(v) for v in values]


def test_telemetry_record_names_status_bits():
    rec = topics.telemetry_record(sample.telemetry(1), flag_names={1: "armed", 4: "fault"})
    assert rec["status_flags"] == ["armed", "fault"]


def test_status_bits_default_to_the_dialects_flag_names():
    assert topics.status_flag_names(0b101) == ["armed", "watchdog"]


def test_unnamed_status_bits_are_numbered():
    assert topics.status_flag_names(1 << 20, names={}) == ["bit20"]


def test_telemetry_without_wrench_logs_null():
    assert topics.telemetry_record(sample.telemetry(1, wrench=False))["wrench"] is None


def test_telemetry_with_wrong_link_count_is_refused():
    tel = sample.telemetry(1)
    tel.link_mm = np.zeros(5)
    with pytest.raises(ValueError, match="expected 6"):
        topics.telemetry_record(tel)


@pytest.mark.parametrize("contact", [True, False])
def test_cycle_records_match_their_schemas(contact):
    for topic, rec in topics.cycle_records(sample.cycle(3, contact=contact)):
        assert _valid(topic, rec) == [], topic


def test_no_contact_gives_empty_contact_and_null_realized_stiffness():
    recs = dict(topics.cycle_records(sample.cycle(3, contact=False)))
    assert recs[topics.CONTACT]["in_contact"] is False and recs[topics.CONTACT]["point_mm"] is None
    assert recs[topics.STIFFNESS]["k_realized_n_mm"] is None


def test_contact_world_point_follows_the_platform_pose():
    cyc = sample.cycle(0)
    cyc.h = np.array([1.0, 2.0, 3.0, math.pi / 2, 0.0, 0.0])  # 90 deg about z
    rec = topics.contact_record(cyc)
    assert rec["point_world_mm"] == pytest.approx([1.0 - 5.0, 2.0 + 10.0, 33.0])


def test_contact_with_scalar_force_keeps_the_magnitude():
    cyc = sample.cycle(0)
    cyc.contact.force_n = 1.25
    rec = topics.contact_record(cyc)
    assert rec["force_n"] is None and rec["force_mag_n"] == 1.25


def test_stiffness_allocation_matrix_is_logged_as_its_diagonal():
    cyc = sample.cycle(0)
    cyc.k_alloc = np.diag([0.1, 0.2, 0.3, 0, 0, 0])
    assert topics.stiffness_record(cyc)["k_alloc_n_mm"] == pytest.approx([0.1, 0.2, 0.3])


def test_truth_setpoint_cycle_event_records_match_their_schemas():
    assert _valid(topics.TRUTH, topics.truth_record(sample.truth(2))) == []
    assert _valid(topics.SETPOINT, topics.setpoint_record(sample.setpoint(2))) == []
    assert _valid(topics.CYCLE, topics.cycle_accounting_record(1, 12.5, True, 2, 3, 4)) == []
    assert _valid(topics.EVENTS, topics.event_record("warn", "host", "x", "y")) == []


def test_the_sessions_minimal_cycle_record_is_valid():
    assert _valid(topics.CYCLE, {"compute_us": 80.0, "late": False, "missed_telemetry": 0}) == []


def test_unknown_event_level_is_logged_as_error():
    rec = topics.event_record("catastrophic", "a", "b", "c")
    assert rec["severity"] == "error" and rec["level"] == 4  # foxglove.LogLevel ERROR


@given(poses)
def test_quaternion_reproduces_the_rotation_matrix(h):
    R = topics.rotation_matrix(h)
    x, y, z, w = topics.quaternion_xyzw(R)
    Q = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    assert np.allclose(Q, R, atol=1e-9)


def test_rotation_is_rz_ry_rx_in_pauls_convention():
    # phi rotates about z first in the product: x axis -> y axis for phi = 90 deg
    R = topics.rotation_matrix([0, 0, 0, math.pi / 2, 0, 0])
    assert R @ np.array([1.0, 0, 0]) == pytest.approx([0, 1, 0])
    R = topics.rotation_matrix([0, 0, 0, 0, 0, math.pi / 2])  # psi about x: y -> z
    assert R @ np.array([0, 1.0, 0]) == pytest.approx([0, 0, 1])


@given(poses)
def test_tf_record_is_valid_and_in_metres(h):
    rec = topics.tf_record(5, h)
    assert _valid(topics.TF, rec) == []
    assert rec["translation"]["x"] == pytest.approx(h[0] * 1e-3)


forces = st.floats(-100.0, 100.0, allow_nan=False)


@given(st.tuples(forces, forces, forces).filter(lambda f: np.linalg.norm(f) > 1e-3))
def test_force_arrow_points_along_the_force_and_ends_at_the_contact(f):
    f = np.array(f)
    rec = topics.scene_contact_record(0, [10.0, 0.0, 5.0], f)
    assert _valid(topics.SCENE, rec) == []
    arrow = rec["entities"][0]["arrows"][0]
    q = arrow["pose"]["orientation"]
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    x_axis = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)])
    assert np.allclose(x_axis, f / np.linalg.norm(f), atol=1e-6)
    p = arrow["pose"]["position"]
    tip = np.array([p["x"], p["y"], p["z"]]) + x_axis * (arrow["shaft_length"] + arrow["head_length"])
    assert np.allclose(tip, [0.010, 0.0, 0.005], atol=1e-9)  # 1 nm


def test_lost_contact_deletes_the_contact_entity():
    rec = topics.scene_contact_record(0, None, None)
    assert rec["entities"] == [] and rec["deletions"][0]["id"] == topics.CONTACT_ENTITY_ID


def test_scene_mesh_record_is_a_valid_indexed_triangle_list():
    rec = topics.scene_mesh_record(0, sample.Mesh.vertices, sample.Mesh.faces)
    assert _valid(topics.SCENE, rec) == []
    tri = rec["entities"][0]["triangles"][0]
    assert len(tri["points"]) == 4 and len(tri["indices"]) == 12
    assert rec["entities"][0]["frame_id"] == topics.PLATFORM_FRAME


def test_scene_mesh_record_refuses_faces_outside_the_vertices():
    with pytest.raises(ValueError, match="outside"):
        topics.scene_mesh_record(0, sample.Mesh.vertices, [[0, 1, 9]])


def test_surface_triangles_draws_a_sphere_surface():
    v, f = topics.surface_triangles(SimpleNamespace(radius_mm=85.4, centre_mm=(0.0, 0.0, -60.0)))
    assert np.allclose(np.linalg.norm(v - [0, 0, -60.0], axis=1), 85.4) and f.shape[1] == 3


def test_scene_deriver_decimates_to_its_rate():
    d = topics.SceneDeriver(hz=50)
    out = []
    for i in range(100):  # 100 ms at 1 kHz
        t = i * 1_000_000
        cyc = sample.cycle(i)
        d.feed(topics.POSE, t, topics.pose_record(cyc))
        out += d.feed(topics.CONTACT, t, topics.contact_record(cyc))
    assert sum(1 for topic, _, _ in out if topic == topics.TF) == 5


def test_scene_deriver_deletes_the_contact_once_when_it_ends():
    d = topics.SceneDeriver(hz=1000)
    d.feed(topics.POSE, 0, topics.pose_record(sample.cycle(0)))
    d.feed(topics.CONTACT, 0, topics.contact_record(sample.cycle(0, contact=True)))
    first = d.feed(topics.CONTACT, 1_000_000, topics.contact_record(sample.cycle(1, contact=False)))
    second = d.feed(topics.CONTACT, 2_000_000, topics.contact_record(sample.cycle(2, contact=False)))
    assert [t for t, _, _ in first] == [topics.TF, topics.SCENE] and [t for t, _, _ in second] == [topics.TF]


def test_the_protocols_own_frames_build_valid_records():
    from palp_protocol import frames
    tel = frames.Telemetry(seq=3, setpoint_seq=2, t_us=3000, status=1, mode=1, link_mm=np.full(6, 25.0),
                           p1_kpa=np.full(6, 200.0), p2_kpa=np.full(6, 190.0), wrench=None)
    sp = frames.Setpoint(seq=4, mode=1, ref=np.full(6, 25.0), vel_mm_s=np.zeros(6), force_ff_n=np.zeros(6))
    assert _valid(topics.TELEMETRY, topics.telemetry_record(tel)) == []
    assert _valid(topics.SETPOINT, topics.setpoint_record(sp)) == []


def test_a_board_mode_setpoint_carries_its_soft_direction_and_the_others_do_not():
    from types import SimpleNamespace
    base = dict(seq=4, mode=1, ref=np.full(6, 25.0), vel_mm_s=np.zeros(6), force_ff_n=np.zeros(6), flags=0)
    plain = topics.setpoint_record(SimpleNamespace(**base, soft_dir=None, k_soft_n_mm=float("nan"),
                                                   d_soft_n_s_mm=float("nan")))
    assert "soft_dir" not in plain and "k_soft_n_mm" not in plain
    u = np.array([0.4, 0.4, 0.4, 0.4, 0.4, np.sqrt(0.2)])
    rec = topics.setpoint_record(SimpleNamespace(**base, soft_dir=u, k_soft_n_mm=0.01, d_soft_n_s_mm=0.002))
    assert rec["soft_dir"] == u.tolist() and rec["k_soft_n_mm"] == 0.01 and rec["d_soft_n_s_mm"] == 0.002
    assert _valid(topics.SETPOINT, rec) == []
