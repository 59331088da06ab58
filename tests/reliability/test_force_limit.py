"""The finger pressing too hard: the platform yields, it never pushes harder.

The compliance offset is capped at ``[control] max_offset_mm`` (35 mm) and the board clamps each
link's force reference at ``x_fmax_n``; at 0.5 N/mm a 30 N press asks for 60 mm, beyond both the
cap and the stroke, so the platform gives way to its soft limit and the board vents.
"""
import numpy as np
import pytest
from rig import build, with_faults

DURATION_S = 1.8  # approach ~1 s, 0.3 s ramp, then holding


def _press(force_n):
    rig = build(with_faults(finger_force_n=force_n), duration_s=DURATION_S)
    rec = {"fref_mn": [], "contact_n": [], "push_n": [], "z_mm": []}
    step = rig.simboard.step

    def recording_step():
        step()
        tr = rig.plant.truth()
        rec["fref_mn"].append(max(abs(x) for x in rig.board.ctl.fref_mn))
        rec["contact_n"].append(0.0 if tr.contact_point is None else float(np.linalg.norm(tr.contact_force)))
        rec["push_n"].append(rig.plant.finger.push_force_n)
        rec["z_mm"].append(float(tr.pose[2]))

    rig.simboard.step = recording_step
    try:
        summary = rig.session().run()
        safe = rig.in_safe_state()
        fmax_mn = rig.board.params.get("x_fmax_n") * 1000.0
    finally:
        rig.close()
    return summary, {k: np.asarray(v, float) for k, v in rec.items()}, safe, fmax_mn


@pytest.fixture(scope="module")
def presses():
    return {f: _press(f) for f in (1.0, 10.0, 30.0)}


def test_the_harder_the_press_the_further_the_platform_yields(presses):
    z_end = [presses[f][1]["z_mm"][-1] for f in (1.0, 10.0, 30.0)]
    assert z_end[0] > z_end[1] > z_end[2], z_end


@pytest.mark.parametrize("force_n", [1.0, 10.0, 30.0])
def test_no_link_force_reference_exceeds_the_boards_clamp(presses, force_n):
    _, rec, _, fmax_mn = presses[force_n]
    assert rec["fref_mn"].max() <= fmax_mn


@pytest.mark.parametrize("force_n", [1.0, 10.0, 30.0])
def test_the_platform_never_pushes_back_harder_than_the_finger(presses, force_n):
    _, rec, _, _ = presses[force_n]
    # 10 % for the finger's own dynamics (a 50 g pad meeting a yielding surface)
    assert rec["contact_n"].max() <= 1.1 * force_n, (rec["contact_n"].max(), force_n)


def test_a_press_beyond_the_travel_vents_the_board_and_reports_why(presses):
    summary, _, safe, _ = presses[30.0]
    assert safe
    texts = [f["text"] for f in summary["faults"] if f["source"] == "board"]
    assert any("soft position limits" in t for t in texts), texts


def test_a_press_within_the_travel_raises_no_fault(presses):
    summary, _, safe, _ = presses[10.0]
    assert summary["ok"] and not summary["faults"] and not safe
