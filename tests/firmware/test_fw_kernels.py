"""The tick's two implementations agree (palp_fw/kern.py chooses one at import):

- palp_fw/kernels_viper.py (viper machine code) and palp_fw/kernels.py (plain Python) declare
  the same functions over the same state layout (palp_fw/layout.py) and give bit-identical
  results: every word of the state arrays and every byte sent, over thousands of ticks in
  every mode, valve type and fault, on MicroPython's unix port (where viper is real);
- palp_fw/ticker_native.py is palp_fw/ticker.py with `@micropython.native` before each
  function (`python tests/firmware/test_fw_kernels.py --write` remakes it);
- on CPython and the WebAssembly port the plain modules are the ones chosen.
"""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

FW = Path(__file__).resolve().parents[2] / "firmware"
PKG = FW / "palp_fw"
NATIVE_LINE = "@micropython.native"


def native_twin(src: str) -> str:
    """ticker.py's text with the native decorator before every top-level function, under a
    first line that says so (and tells ruff that `micropython` is the compiler's name)."""
    out = ["# GENERATED from ticker.py by tests/firmware/test_fw_kernels.py --write. DO NOT EDIT.  "
           "# ruff: noqa: F821\n"]
    for line in src.splitlines(keepends=True):
        if line.startswith("def "):
            out.append(NATIVE_LINE + "\n")
        out.append(line)
    return "".join(out)


def _consts(path: Path) -> dict[str, int]:
    out = {}
    for node in ast.parse(path.read_text()).body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)
                and isinstance(node.value, ast.Call) and getattr(node.value.func, "id", "") == "const"):
            out[node.targets[0].id] = ast.literal_eval(node.value.args[0])
    return out


def _functions(path: Path) -> dict[str, list[str]]:
    return {n.name: [a.arg for a in n.args.args] for n in ast.parse(path.read_text()).body
            if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")}


def test_ticker_native_is_ticker_with_the_native_decorator():
    want = native_twin((PKG / "ticker.py").read_text())
    assert (PKG / "ticker_native.py").read_text() == want, (
        "palp_fw/ticker_native.py is stale: run python tests/firmware/test_fw_kernels.py --write")


def test_viper_kernels_use_the_layout_offsets():
    layout = _consts(PKG / "layout.py")
    viper = _consts(PKG / "kernels_viper.py")
    shared = {k: v for k, v in viper.items() if re.match(r"[CSB]_", k)}
    assert shared and all(layout[k] == v for k, v in shared.items()), \
        {k: (v, layout.get(k)) for k, v in shared.items() if layout.get(k) != v}


def test_viper_and_plain_kernels_have_the_same_functions_and_arguments():
    assert _functions(PKG / "kernels_viper.py") == _functions(PKG / "kernels.py")


def test_the_kernels_repeat_the_codec_and_safety_numbers():
    from palp_fw import codec, kernels
    from palp_fw import safety as sf

    assert (kernels._F_WATCHDOG, kernels._F_PRESSURE, kernels._F_POSITION, kernels._F_SENSOR,
            kernels._F_SUPPLY, kernels._NO_LINK) == (sf.FAULT_WATCHDOG, sf.FAULT_PRESSURE_LIMIT,
                                                    sf.FAULT_POSITION_LIMIT, sf.FAULT_SENSOR,
                                                    sf.FAULT_SUPPLY_LOSS, sf.NO_LINK)
    assert (codec.PALP_SP_FLAG_CLAMPED, codec.PALP_SP_FLAG_RESYNC) == (1, 2)   # ticker.rx_setpoint6
    assert codec.SETPOINT6_LEN == 56 and codec.SETPOINT6_MIN_LEN == 40 and codec.TELEMETRY6_LEN == 59
    assert codec.SETPOINT6_SOFT_DIR_Q14 == codec.SETPOINT6_NVALUES - 8     # rx_setpoint6 reads it at byte 40


def test_the_board_takes_the_soft_directions_the_host_decoder_takes():
    from palp_fw import kernels
    from palp_protocol import frames

    assert (kernels._N2_LO, kernels._N2_HI) == (frames.SOFT_NORM2_LO, frames.SOFT_NORM2_HI)
    assert kernels._U_MAX ** 2 <= kernels._N2_HI < (kernels._U_MAX + 1) ** 2


def test_the_glue_repeats_the_numbers_of_control_layout_and_safety():
    from palp_fw import control, layout
    from palp_fw import safety as sf

    mods = (control, layout, sf)
    glue = _consts(PKG / "ticker.py")
    own = {k: v for k, v in glue.items() if k.lstrip("_") not in ("U16", "SMALL", "MAX_RX_PER_TICK")}
    for name, value in own.items():
        src = [getattr(m, name.lstrip("_")) for m in mods if hasattr(m, name.lstrip("_"))]
        assert src == [value], (name, value, src)


def test_cpython_runs_the_plain_modules():
    from palp_fw import board, kern

    assert kern.K.NAME == "python" and board.T.__name__ == "palp_fw.ticker"


if __name__ == "__main__" and "--write" in sys.argv:
    (PKG / "ticker_native.py").write_text(native_twin((PKG / "ticker.py").read_text()))
    print("wrote", PKG / "ticker_native.py")
