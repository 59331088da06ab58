# The board: one timer tick = read sensors, apply the newest valid set-point, run the per-link
# loops, check safety, write the valves, and every `telemetry_every` ticks send one telemetry
# frame. The firmware is the clock master: set-points are never queued; the newest one that
# arrived since the last tick is applied and the others are counted.
#
# Steady state allocates nothing (selftest.py proves it under MicroPython): every buffer is made
# here, the tick does integer arithmetic only, the CAN frames are packed into fixed bytearrays.

from array import array

from palp_fw import safety as sf
from palp_fw.comms import Comms
from palp_fw.compat import clamp, const
from palp_fw.control import (
    MODE_FORCE,
    MODE_HOLD,
    MODE_IDLE,
    MODE_POSITION,
    N_LINKS,
    LinkControl,
)
from palp_fw.params import Params

STATE_BOOT = const(0)
STATE_DISARMED = const(1)
STATE_ARMED = const(2)
STATE_FAULT = const(3)

_U16 = const(0xFFFF)
_SMALL = const(0x3FFFFFFF)  # counters wrap here: MicroPython small ints on 32-bit ports


def seq_delta(new, old):
    """new - old for 16-bit wrapping sequence numbers, in -32768..32767."""
    return ((new - old + 0x8000) & _U16) - 0x8000


class Board:
    """The firmware core on a HAL `port` (see palp_fw/hal.py)."""

    def __init__(self, port, node=1, tick_hz=1000, telemetry_every=1, fd=True, secret_key=None):
        if tick_hz < 100 or tick_hz > 2000:
            raise ValueError("tick_hz must be 100..2000")
        if telemetry_every < 1:
            raise ValueError("telemetry_every must be >= 1")
        self.port = port
        self.node = node
        self.tick_hz = tick_hz
        self.telemetry_every = telemetry_every
        self.fd = fd
        self.params = Params()
        self.ctl = LinkControl()
        self.safety = sf.Safety()
        # raw sensor buffers (HAL fills them in place)
        self.enc = array("i", [0] * N_LINKS)
        self.pres = array("i", [0] * 12)
        self.ft = array("i", [0] * 6)
        self.ft_present = False
        # staged set-point: filled by the CAN decoder, applied at the start of the next tick
        self.sp_ref = array("i", [0] * N_LINKS)     # um (POSITION/HOLD) or mN (FORCE)
        self.sp_vel = array("i", [0] * N_LINKS)     # um/s
        self.sp_ff = array("i", [0] * N_LINKS)      # mN
        self.sp_staged = False
        self.sp_seq = 0
        self.sp_mode = MODE_POSITION
        self.sp_flags = 0
        self.have_sp = False          # a set-point was applied since arming
        self.applied_seq = 0
        self.sp_in_period = False
        # counters reported in status (telemetry bits, heartbeat)
        self.sp_rx = 0
        self.sp_late = 0
        self.sp_missing = 0
        self.sp_out_of_order = 0
        self.sp_superseded = 0
        self.sp_clamped = 0
        self.sp_rejected = 0
        self.rx_errors = 0
        self.signing_rejects = 0
        self.tx_fail = 0
        # state
        self.state = STATE_DISARMED
        self.armed = False
        self.mode = MODE_IDLE          # mode running this tick
        self.req_mode = MODE_POSITION  # mode requested by the newest set-point
        self.ticks = 0
        self.tlm_seq = 0
        self.period_tick = 0
        self.status_extra = 0          # transient bits for the next telemetry frame
        self.t_us = 0
        self.t0_us = port.ticks_us()
        self.uptime_ms = 0
        self._uptime_rem = 0
        # a port with a hardware timer counts ticks it had to skip (the tick ran too long)
        self.has_overruns = hasattr(port, "overruns")
        self.overrun_base = port.overruns if self.has_overruns else 0
        self.overrun_tripped = False
        self.apply_params()
        self.comms = Comms(self, secret_key)

    # ------------------------------------------------------------------ parameters
    def apply_params(self):
        """Recompute the fixed-point gains and thresholds from the parameter table."""
        self.ctl.configure(self.params, self.tick_hz)
        self.safety.configure(self.params, self.tick_hz, self.ctl)
        self.overrun_max = int(self.params.get("overrun_max"))
        hb = self.params.get("hb_rate_hz")
        self.hb_every = int(self.tick_hz / hb + 0.5)

    def set_param(self, name, value):
        """Returns 0 ok, 1 unknown, 2 out of range (as Params.set); applies the change."""
        r = self.params.set(name, value)
        if r == 0:
            self.apply_params()
        return r

    def params_count(self):
        return self.params.count()

    # ------------------------------------------------------------------ commands
    def set_mode(self, mode):
        """PALP_CMD_SET_MODE: the mode to run until the next set-point says otherwise."""
        if mode == MODE_HOLD and self.req_mode != MODE_HOLD:
            self.ctl.latch_hold()
        self.req_mode = mode

    def arm(self):
        """Returns 0 armed, or the status bits that prevent it (a latched fault)."""
        if self.safety.latched:
            return self.safety.latched
        if not self.armed:
            if not self.ctl.primed:  # arming before the first tick: measure now
                self.port.read_encoders(self.enc)
                self.port.read_pressures(self.pres)
                self.ctl.measure(self.enc, self.pres)
            self.armed = True
            self.state = STATE_ARMED
            self.have_sp = False
            self.safety.arm_reset()
            self.ctl.bumpless()
            self.ctl.latch_hold()
            # until the host's first set-point the links hold where they are
            for i in range(N_LINKS):
                self.ctl.ref_um[i] = self.ctl.pos_um[i]
                self.ctl.vff_ums[i] = 0
                self.ctl.fff_mn[i] = 0
            self.req_mode = MODE_HOLD
        return 0

    def disarm(self):
        self.armed = False
        self.state = STATE_FAULT if self.safety.latched else STATE_DISARMED

    def clear_fault(self):
        """CLEAR_FAULT: unlatch; the board stays disarmed until armed again."""
        self.safety.clear()
        if self.has_overruns:
            self.overrun_base = self.port.overruns
        self.overrun_tripped = False
        self.armed = False
        self.state = STATE_DISARMED
        return 0

    # ------------------------------------------------------------------ set-points
    def stage_setpoint(self, seq, mode, flags, resync=0):
        """A decoded, valid set-point is in sp_ref/sp_vel/sp_ff: keep it if it is the newest.

        Returns False (and counts) when it is older than, or the same as, the last one; a
        RESYNC set-point (a restarted host) is taken whatever its sequence number."""
        if mode > MODE_POSITION:
            self.sp_rejected = (self.sp_rejected + 1) & _SMALL
            self.status_extra |= sf.ST_SETPOINT_REJECTED
            return False
        if (self.have_sp or self.sp_staged) and not resync:
            last = self.sp_seq if self.sp_staged else self.applied_seq
            d = seq_delta(seq, last)
            if d <= 0:
                self.sp_out_of_order = (self.sp_out_of_order + 1) & _SMALL
                return False
            if self.sp_staged:
                self.sp_superseded = (self.sp_superseded + 1) & _SMALL
            if d > 1:
                self.sp_missing = (self.sp_missing + d - 1) & _SMALL
                self.status_extra |= sf.ST_SETPOINT_MISSING
        self.sp_staged = True
        self.sp_seq = seq
        self.sp_mode = mode
        self.sp_flags = flags
        self.sp_rx = (self.sp_rx + 1) & _SMALL
        return True

    def _apply_setpoint(self):
        ctl = self.ctl
        lo = ctl.soft_lo_um
        hi = ctl.soft_hi_um
        clamped = self.sp_flags & 1
        force = self.sp_mode == MODE_FORCE
        for i in range(N_LINKS):
            r = self.sp_ref[i]
            if force:
                ctl.fff_mn[i] = r
            else:
                if r < lo or r > hi:
                    clamped = 1
                    r = clamp(r, lo, hi)
                ctl.ref_um[i] = r
                ctl.vff_ums[i] = self.sp_vel[i]
                ctl.fff_mn[i] = self.sp_ff[i]
        if clamped:
            self.sp_clamped = (self.sp_clamped + 1) & _SMALL
            self.status_extra |= sf.ST_SETPOINT_CLAMPED
        if self.sp_mode == MODE_HOLD and self.req_mode != MODE_HOLD:
            ctl.latch_hold()
        self.req_mode = self.sp_mode
        self.applied_seq = self.sp_seq
        self.have_sp = True
        self.sp_staged = False
        self.sp_in_period = True
        self.safety.feed()

    # ------------------------------------------------------------------ the tick
    def status(self):
        s = self.safety.latched | self.status_extra
        if self.armed:
            s |= sf.ST_ARMED
        if self.ft_present:
            s |= sf.ST_FT_PRESENT
        if self.comms.signing_active():
            s |= sf.ST_SIGNING_ACTIVE
        return s

    def tick(self):
        """One timer tick (see the module comment)."""
        port = self.port
        ctl = self.ctl
        saf = self.safety
        now = port.ticks_us()
        self.t_us = now
        # uptime in ms without floats: accumulate tick periods in us
        self._uptime_rem += 1000000 // self.tick_hz
        while self._uptime_rem >= 1000:
            self._uptime_rem -= 1000
            self.uptime_ms = (self.uptime_ms + 1) & _SMALL  # stays a small int (no heap on a board)
        # 1. sensors
        port.read_encoders(self.enc)
        port.read_pressures(self.pres)
        self.ft_present = port.read_ft(self.ft)
        ctl.measure(self.enc, self.pres)
        saf.check_sensors(ctl.dpos_um, self.pres)
        # 2. receive: set-points are staged, control-plane messages handled
        self.comms.poll()
        # 3. the newest valid set-point
        if self.sp_staged:
            if self.armed:
                self._apply_setpoint()
            else:
                self.sp_staged = False
        # 4. safety
        if self.has_overruns and not self.overrun_tripped and port.overruns - self.overrun_base > self.overrun_max:
            self.overrun_tripped = True  # the loops no longer run at tick_hz: lower it
            saf.trip(sf.FAULT_OVERRUN, sf.NO_LINK, port.overruns - self.overrun_base)
        if self.armed:
            saf.check_watchdog()
            saf.check_pressure(ctl.p1, ctl.p2)
            saf.check_position(ctl.pos_um)
        # 5. mode: a fault puts the board in the configured safe state until CLEAR_FAULT
        if saf.latched:
            if self.armed:  # the fault hit this tick
                self.armed = False
                if saf.hold_on_fault and self.mode != MODE_IDLE:
                    ctl.latch_hold()
                    self.mode = MODE_HOLD
                else:
                    self.mode = MODE_IDLE
            self.state = STATE_FAULT
        elif self.armed:
            self.mode = self.req_mode
        else:
            self.mode = MODE_IDLE
        # 6. loops and valves
        ctl.run(self.mode)
        if self.mode != MODE_IDLE:
            saf.check_supply(ctl.dac, ctl.p1, ctl.p2, ctl.vel_ums, ctl.valve_type != 0)
        saf.check_stuck(ctl.dac, self.pres, ctl.valve_type != 0)
        port.write_valves(ctl.dac)
        # 7. telemetry every host period; count periods without a set-point
        self.ticks = (self.ticks + 1) & _SMALL
        self.period_tick += 1
        if self.period_tick >= self.telemetry_every:
            self.period_tick = 0
            if self.armed and self.have_sp and not self.sp_in_period:
                self.sp_late = (self.sp_late + 1) & _SMALL
                self.status_extra |= sf.ST_SETPOINT_LATE
            self.sp_in_period = False
            self.comms.send_telemetry()
            self.tlm_seq = (self.tlm_seq + 1) & _U16
            self.status_extra = 0
        if self.ticks % self.hb_every == 0:
            self.comms.send_heartbeat()
        self.comms.send_fault_reports()
