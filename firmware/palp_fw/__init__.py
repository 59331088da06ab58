# palp_fw: the palp board firmware (MicroPython-compatible; see firmware/README.md).
#
# The core (board, control, safety, params, selftest stub) imports only MicroPython modules and
# its own; `palp_fw.ports.sim` (CPython) and `palp_fw.ports.stm32` (pyb) are the HALs.

FIRMWARE_VERSION = 0x000100  # 0.1.0 as major<<16 | minor<<8 | patch
FIRMWARE_VERSION_STR = "0.1.0"
BOARD_NAME_SIM = "palp-sim"
