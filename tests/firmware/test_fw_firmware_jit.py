"""The sim port's kernels (palp_host/session/firmware_jit.py: palp_fw/kernels.py compiled by numba) give
the plain kernels' results bit for bit: the twin check that MicroPython's unix port runs for the
viper kernels (fw_mp_twins.py: thousands of ticks of two boards side by side through every mode,
fault and frame kind, and random kernel inputs across their ranges), here on CPython."""
import runpy
import sys
from pathlib import Path

import pytest

pytest.importorskip("numba")

HERE = Path(__file__).resolve().parent


def test_the_compiled_kernels_equal_the_plain_ones_word_for_word(monkeypatch, capsys):
    from palp_fw import board, kern
    from palp_host.session import firmware_jit

    jit = firmware_jit.compile_kernels()
    monkeypatch.setattr(kern, "K", jit)
    monkeypatch.setattr(board, "K", jit)
    monkeypatch.setattr(sys, "path", [str(HERE), *sys.path])
    runpy.run_path(str(HERE / "fw_mp_twins.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "twins numba palp_fw.ticker" in out and out.rstrip().endswith("mismatches 0"), out


def test_the_sim_port_takes_the_compiled_kernels_unless_told_not_to(monkeypatch):
    from palp_host.session import firmware_jit

    assert firmware_jit.get().NAME == "numba"
    monkeypatch.setenv("PALP_FW_KERNEL", "python")
    assert firmware_jit.get() is None
    monkeypatch.setenv("PALP_FW_KERNEL", "fast")
    with pytest.raises(ValueError, match="PALP_FW_KERNEL"):
        firmware_jit.get()


def test_an_index_past_a_buffer_is_an_index_error_as_in_cpython():
    from array import array

    from palp_host.session import firmware_jit

    jit = firmware_jit.get()
    with pytest.raises(IndexError):
        jit.copy32(array("i", [0] * 4), array("i", [0] * 8), 8)
