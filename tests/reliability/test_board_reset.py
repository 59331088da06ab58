"""The board reboots mid-session: it comes back disarmed and vented, and stays so."""
from rig import with_faults

RESET_AT_S = 0.4
RESET = with_faults(board_reset_at_s=RESET_AT_S)


def test_a_rebooted_board_comes_back_disarmed_and_vented(make_rig):
    rig = make_rig(RESET)
    rig.session().run()
    assert rig.installed.resets, "the reset was not injected"
    b = rig.board
    assert not b.armed and b.mode == 0 and all(d == b.ctl.safe_dac() for d in b.ctl.dac)


def test_the_hosts_set_points_do_not_re_arm_a_rebooted_board(make_rig):
    rig = make_rig(RESET)
    rig.session().run()
    # the host kept streaming after the reset (the board received them) but applied none
    assert rig.board.sp_rx > 0
    assert rig.board.have_sp is False and rig.board.applied_seq == 0


def test_a_reboot_mid_session_raises_nothing_out_of_the_session(make_rig):
    rig = make_rig(RESET)
    summary = rig.session().run()
    assert summary["cycles"] > 0 and "faults" in summary


def test_the_host_notices_the_reboot_and_ends_the_session(make_rig):
    rig = make_rig(RESET)
    summary = rig.session().run()
    assert not summary["ok"]
