"""The optional 6-axis F/T sensor under the tissue model (seed 2)."""
from __future__ import annotations

import numpy as np

import palp_sim
from palp_sim.config import FingerConfig, FingerSegment

from .conftest import ground_cfg, quiet_cfg

MOUNT = [0.0, 0.0, -5.0]


def _read(plant):
    out = [0] * 6
    assert plant.read_ft(out) is True
    return np.array(out[:3]) * 1e-3, np.array(out[3:]) * 0.1  # N, N·mm


def test_tared_sensor_reads_zero_at_rest(rig):
    plant = palp_sim.Plant(quiet_cfg(ft_fitted=True, ft_mount_mm=MOUNT), rig, seed=1)
    plant.step(0.001)
    f, t = _read(plant)
    assert np.abs(f).max() <= 0.001 and np.abs(t).max() <= 0.1


def test_untared_sensor_carries_the_model_weight(rig):
    cfg = quiet_cfg(ft_fitted=True, ft_tare=False, model_mass_kg=0.15)
    plant = palp_sim.Plant(cfg, rig, seed=1)
    f, _ = _read(plant)
    assert abs(f[2] - (-0.15 * 9.81)) < 0.002


def test_sensor_reads_the_finger_force_and_its_moment_about_the_mount(rig):
    script = [FingerSegment(kind="press", point_mm=[-21.4, 37.0, 74.0], force_n=2.0, ramp_s=0.1,
                            hold_s=0.3, release_s=0.1, standoff_mm=2.0)]
    plant = palp_sim.Plant(ground_cfg(ft_fitted=True, ft_mount_mm=MOUNT), rig, seed=1,
                           finger=FingerConfig(script=script, start_mm=[-25.0, 43.0, 90.0]))
    plant.finger.start(0.0)
    best = None
    for _ in range(1500):
        plant.step(0.001)
        t = plant.truth()
        if t.contact_point is not None and np.linalg.norm(t.contact_force) > 1.9:
            best = t
            break
    assert best is not None
    f, tau = _read(plant)
    assert np.allclose(f, best.contact_force, atol=0.002)  # platform axes = world on the ground
    expect = np.cross(best.contact_point - np.array(MOUNT), best.contact_force)
    assert np.allclose(tau, expect, atol=0.2)


def test_sensor_noise_is_a_few_mN(rig):
    plant = palp_sim.Plant(palp_sim.PlantConfig(ft_fitted=True, ft_force_noise_n=0.003), rig, seed=4)
    reads = np.array([_read(plant)[0] for _ in range(500)])
    sd = reads.std(axis=0)
    assert np.all((sd > 0.002) & (sd < 0.004))
