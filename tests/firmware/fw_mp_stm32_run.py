# Runs under the WebAssembly MicroPython with fw_fake_pyb.py as /lib/pyb.py: the stm32 port end to
# end (timer IRQ -> micropython.schedule -> Board.tick, FDCAN set-points in, telemetry out).
from palp_fw import codec
from palp_fw.board import Board
from palp_fw.ports.stm32 import Stm32Port

port = Stm32Port()
board = Board(port, fd=port.fd)
board.set_param("sup_time_s", 10.0)  # the fake ADCs do not answer the valves: no supply-loss verdict
port.start_timer(1000, board.tick)
board.arm()
sp = bytearray(64)
ref = [25000] * 6
zero = [0] * 6
for k in range(300):
    codec.pack_setpoint6(sp, 0, k + 1, ref, zero, zero, codec.PALP_MODE_POSITION, 0, zero, 0, 0)
    port.can.rx.append((codec.make_id(codec.CLASS_SETPOINT, codec.MSG_ID_SETPOINT6, 1), bytes(sp[:48])))
    port.timer.cb(port.timer)  # the hard IRQ; the scheduled tick runs before the next bytecodes
    for _ in range(3):
        pass
print("applied", board.applied_seq, "sent", len(port.can.sent), "overruns", port.overruns, "status", board.status())
