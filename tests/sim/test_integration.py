"""The integrator: the default 1 ms sub-step against a 0.25 ms reference in a closed loop."""
from __future__ import annotations

import numpy as np

import palp_sim
from palp_sim.config import FingerConfig, FingerSegment


def _controlled_press(rig, substep_s):
    # per link: a force loop on the measured p1·A1 − p2·A2 (26 counts/N, ~50 rad/s) under a soft
    # position loop (0.3 N/mm, 0.01 N·s/mm, ~34 rad/s), a stand-in for the firmware's, while the
    # finger presses seed 1's Fig. 9 point with 2 N
    script = [FingerSegment(kind="press", point_mm=[-21.4, 37.0, 74.0], force_n=2.0, ramp_s=0.2,
                            hold_s=0.3, release_s=0.2, standoff_mm=2.0)]
    plant = palp_sim.Plant(palp_sim.PlantConfig(substep_s=substep_s, noise=False), rig, seed=1,
                           finger=FingerConfig(script=script, start_mm=[-25.0, 43.0, 90.0]))
    plant.finger.start(0.0)
    hold = plant.truth().link_force_n.copy()
    prev, out = None, []
    for _ in range(1200):
        t = plant.truth()
        ell = t.link_mm
        prev = ell if prev is None else prev
        f_ref = hold + 0.3 * (25.0 - ell) - 0.01 * (ell - prev) / 1e-3
        prev = ell
        plant.write_valves([min(4095, max(0, int(2048 + 26.0 * (f_ref[i] - t.link_force_n[i])))) for i in range(6)])
        plant.step(0.001)
        t = plant.truth()
        out.append(np.concatenate([t.pose[:3], t.contact_force, t.link_force_n]))
    return np.array(out)


def test_one_ms_substep_agrees_with_a_quarter_ms_reference(rig):
    ref = _controlled_press(rig, 0.00025)
    run = _controlled_press(rig, 0.001)
    assert np.abs(ref[:, 3:6]).max() > 1.5  # the press happened
    p99 = np.percentile(np.abs(run - ref), 99, axis=0)
    scale = np.abs(ref).max(axis=0)
    # first-order convergence: against 0.1 ms the 1 ms error is ~2 % (pose, of ~2 mm of motion)
    # and ~1 % (forces) of each signal's range for 99 % of samples; 0.5 ms halves it
    assert np.all(p99 <= 0.03 * scale)
