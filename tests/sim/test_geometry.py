"""Rig geometry as the plant computes it: Eq. 14, inverse kinematics, the Jacobian."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import palp_sim
from palp_sim.geometry import leg_lengths, link_jacobian, matrix_rpy, rpy_matrix

from .conftest import quiet_cfg

EQ14_DIAG = np.array([1.5, 1.5, 2.9, 3.0e3, 1.4e3, 1.4e3])
"""Seed 1, Eq. 14: diagonal of JᵀJ at home, mm and rad."""

angles = st.floats(-0.6, 0.6)
small = st.floats(-0.3, 0.3)


def test_jtj_at_home_within_15_percent_of_eq14(rig):
    J = link_jacobian(np.zeros(6), rig.base_mm, rig.platform_mm)
    diag = np.diag(J.T @ J)
    assert np.all(np.abs(diag / EQ14_DIAG - 1.0) <= 0.15), diag


def test_jtj_at_home_is_nearly_diagonal(rig):
    JtJ = link_jacobian(np.zeros(6), rig.base_mm, rig.platform_mm).T @ (
        link_jacobian(np.zeros(6), rig.base_mm, rig.platform_mm))
    d = np.sqrt(np.outer(np.diag(JtJ), np.diag(JtJ)))
    off = np.abs(JtJ / d - np.eye(6))
    assert off.max() < 0.01  # "thoroughly small compared to the diagonal" (seed 1)


def test_home_legs_are_150_mm(rig):
    assert np.allclose(leg_lengths(np.zeros(6), rig.base_mm, rig.platform_mm), 150.0, atol=0.01)


@given(angles, small, small)
def test_rpy_round_trip(phi, theta, psi):
    assert np.allclose(matrix_rpy(rpy_matrix(phi, theta, psi)), (phi, theta, psi), atol=1e-12)


@given(angles, small, small)
def test_rpy_matrix_is_rz_ry_rx(phi, theta, psi):
    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    assert np.allclose(rpy_matrix(phi, theta, psi), rz(phi) @ ry(theta) @ rx(psi))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-5.0, 5.0), min_size=3, max_size=3), st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3))
def test_jacobian_matches_finite_differences_of_ik(rig, xyz, rpy):
    h = np.array(xyz + rpy)
    J = link_jacobian(h, rig.base_mm, rig.platform_mm)
    eps = 1e-6
    num = np.empty((6, 6))
    for k in range(6):
        dh = np.zeros(6)
        dh[k] = eps
        num[:, k] = (leg_lengths(h + dh, rig.base_mm, rig.platform_mm)
                     - leg_lengths(h - dh, rig.base_mm, rig.platform_mm)) / (2 * eps)
    assert np.allclose(J, num, atol=1e-5)


def test_truth_leg_lengths_agree_with_ik_of_truth_pose(rig):
    plant = palp_sim.Plant(quiet_cfg(), rig, seed=1)
    plant.write_valves([2600, 1800, 2300, 2048, 1500, 2400])  # move it somewhere off home
    for _ in range(80):
        plant.step(0.001)
    t = plant.truth()
    assert np.abs(t.pose[:3]).max() > 0.5  # it really moved
    assert np.allclose(t.leg_lengths, leg_lengths(t.pose, rig.base_mm, rig.platform_mm), atol=1e-9)
    assert np.allclose(t.link_mm, t.leg_lengths - rig.geometry.retracted_length_mm)
