"""The integrator: the default 1 ms sub-step against a 0.25 ms reference in a closed loop."""
from __future__ import annotations

import numpy as np

import palp_sim
from palp_sim.config import FingerConfig, FingerSegment


def _closed_loop_press(rig, substep_s):
    # a stiff per-link P-D position loop on the servo valves (standing in for the firmware) while
    # the finger presses seed 1's Fig. 9 point with 2 N
    script = [FingerSegment(kind="press", point_mm=[-21.4, 37.0, 74.0], force_n=2.0, ramp_s=0.2,
                            hold_s=0.3, release_s=0.2, standoff_mm=2.0)]
    plant = palp_sim.Plant(palp_sim.PlantConfig(substep_s=substep_s, noise=False), rig, seed=1,
                           finger=FingerConfig(script=script, start_mm=[-25.0, 43.0, 90.0]))
    plant.finger.start(0.0)
    prev, out = None, []
    for _ in range(1200):
        ell = plant.truth().link_mm
        prev = ell if prev is None else prev
        plant.write_valves([min(4095, max(0, int(2048 + 150 * (25 - ell[i]) - 6 * (ell[i] - prev[i]) / 1e-3)))
                            for i in range(6)])
        prev = ell
        plant.step(0.001)
        t = plant.truth()
        out.append(np.concatenate([t.pose[:3], t.contact_force, t.link_force_n]))
    return np.array(out)


def test_one_ms_substep_agrees_with_a_quarter_ms_reference(rig):
    ref = _closed_loop_press(rig, 0.00025)
    run = _closed_loop_press(rig, 0.001)
    assert np.abs(ref[:, 3:6]).max() > 1.5  # the press happened
    p99 = np.percentile(np.abs(run - ref), 99, axis=0)
    # pose within half an encoder count; contact and link forces within 2 % of their range for
    # 99 % of the samples (the touch instant itself can fall one step apart)
    assert np.all(p99[:3] < 0.005)
    scale = np.abs(ref[:, 3:]).max(axis=0)
    assert np.all(p99[3:] <= 0.02 * scale)  # measured: contact <= 0.7 %, link forces <= 1.3 %
