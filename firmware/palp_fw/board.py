# The board: one timer tick = read sensors, apply the newest valid set-point, run the per-link
# loops, check safety, write the valves, and every `telemetry_every` ticks send one telemetry
# frame. The firmware is the clock master: set-points are never queued; the newest one that
# arrived since the last tick is applied and the others are counted.
#
# Steady state allocates nothing (selftest.py proves it under MicroPython): every buffer is made
# here, the tick does integer arithmetic only, the CAN frames are packed into fixed bytearrays.

from array import array

from palp_fw import layout as L
from palp_fw import safety as sf
from palp_fw.comms import Comms
from palp_fw.compat import IS_MICROPYTHON, const
from palp_fw.control import (
    DAC_CENTRE,
    MODE_HOLD,
    MODE_IDLE,
    MODE_POSITION,
    N_LINKS,
    VALVE_SERVO,
    LinkControl,
)
from palp_fw.kern import K

# the states and the parts of the tick (for PALP_FAULT_INTERNAL's value, step << 8 |
# exception kind; safety.INTERNAL_STEP_NAMES names them) are layout's
from palp_fw.layout import (  # noqa: F401
    STATE_ARMED,
    STATE_BOOT,
    STATE_DISARMED,
    STATE_FAULT,
    STEP_CONTROL,
    STEP_RECEIVE,
    STEP_REPORT,
    STEP_SAFETY,
    STEP_SENSE,
    STEP_SETPOINT,
    STEP_VALVES,
)
from palp_fw.params import Params
from palp_fw.ticker import seq_delta  # noqa: F401

# the tick's glue: ticker.py's @micropython.native twin where the port has a native emitter
T = None
if IS_MICROPYTHON:
    try:
        from palp_fw import ticker_native as T
    except (SyntaxError, ImportError, NotImplementedError):
        T = None
if T is None:
    from palp_fw import ticker as T  # noqa: F811

INTERNAL_WATCHDOG_RESET = const(0x800)   # PALP_FAULT_INTERNAL value: the tick stopped, the IWDG reset the chip
_U16 = const(0xFFFF)
_SMALL = const(0x3FFFFFFF)  # counters wrap here: MicroPython small ints on 32-bit ports


class Board:
    """The firmware core on a HAL `port` (see palp_fw/hal.py). `kernels` and `ticker` override
    the kernel and glue modules the port chose (palp_fw.kern; tests run the viper and native
    ones beside the plain ones)."""

    def __init__(self, port, node=1, tick_hz=1000, telemetry_every=1, fd=True, secret_key=None, kernels=None,
                 ticker=None):
        if tick_hz < 100 or tick_hz > 2000:
            raise ValueError("tick_hz must be 100..2000")
        if telemetry_every < 1:
            raise ValueError("telemetry_every must be >= 1")
        self.port = port
        self.node = node
        self.tick_hz = tick_hz
        self.telemetry_every = telemetry_every
        self.fd = fd
        self.k = kernels or K
        self.t = ticker or T
        self.params = Params()
        self.ctl = LinkControl(self.k)
        self.safety = sf.Safety(self.k)
        # raw sensor buffers (HAL fills them in place)
        self.enc = array("i", [0] * N_LINKS)
        self.pres = array("i", [0] * 12)
        self.ft = array("i", [0] * 6)
        self.ft_present = False
        # staged set-point: filled by the CAN decoder, applied at the start of the next tick
        # (one array, layout.B_*, that the SETPOINT6 kernel fills whole; the three are views)
        self.sp = array("i", [0] * L.B_N)
        self.sp_ref = L.view(self.sp, L.B_REF, N_LINKS)     # um (POSITION/HOLD) or mN (FORCE)
        self.sp_vel = L.view(self.sp, L.B_VEL, N_LINKS)     # um/s
        self.sp_ff = L.view(self.sp, L.B_FF, N_LINKS)       # mN
        self.sp_soft = L.view(self.sp, L.B_SDIR, N_LINKS)   # soft direction, Q14 (0: none)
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
        self.tick_us = 1000000 // tick_hz
        self.uptime_ms = 0
        self._uptime_rem = 0
        # a port with a hardware timer counts ticks it had to skip (the tick ran too long)
        self.has_overruns = hasattr(port, "overruns")
        self.overrun_base = port.overruns if self.has_overruns else 0
        self.overrun_tripped = False
        # exceptions caught around the tick (_fail_safe): how many, the newest code, and
        # whether PALP_FAULT_INTERNAL is latched for them
        self.internal_errors = 0
        self.internal_last = 0
        self.internal_tripped = False
        self.apply_params()
        self.comms = Comms(self, secret_key)
        self.bind_port()

    def bind_port(self):
        """Take the port's tick-time methods once, as a C firmware takes function pointers: a
        method looked up on the port at every call costs hundreds of instructions on a board.
        Call it again after replacing one of the port's methods."""
        port = self.port
        self.hal_ticks_us = port.ticks_us
        self.hal_read_encoders = port.read_encoders
        self.hal_read_pressures = port.read_pressures
        self.hal_read_ft = port.read_ft
        self.hal_write_valves = port.write_valves
        self.comms.hal_recv = port.can_recv
        self.comms.hal_send = port.can_send

    # ------------------------------------------------------------------ parameters
    def apply_params(self):
        """Recompute the fixed-point gains and thresholds from the parameter table."""
        self.ctl.configure(self.params, self.tick_hz)
        self.safety.configure(self.params, self.tick_hz, self.ctl)
        self.overrun_max = int(self.params.get("overrun_max"))
        hb = self.params.get("hb_rate_hz")
        self.hb_every = int(self.tick_hz / hb + 0.5)
        self.regulator_flag = 2 if self.ctl.valve_type != VALVE_SERVO else 0  # kernels' after_checks flags

    def set_param(self, name, value):
        """Returns 0 ok, 1 unknown, 2 out of range (as Params.set); applies the change.

        Each value is checked against its own range by the table; a value that is in range
        but does not fit the others (soft limits that cross: soft_margin_mm above half of
        stroke_mm) or that the fixed-point conversion cannot take (it raised) is refused the
        same way and the old value restored, so one PARAM_SET cannot leave a table that clamps
        every reference to nonsense or that every later apply_params() trips over."""
        i = self.params.index(name)
        if i < 0:
            return 1
        old = self.params.values[i]
        r = self.params.set_index(i, value)
        if r != 0:
            return r
        try:
            self.apply_params()
            ok = self.ctl.soft_lo_um < self.ctl.soft_hi_um
        except Exception:  # noqa: BLE001  (restore, refuse, carry on)
            ok = False
        if not ok:
            self.params.values[i] = old
            self.apply_params()
            return 2
        return 0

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
            # the hardware watchdog runs from the first ARM on (ports/stm32.py says why not
            # from boot); a port without one has no start_watchdog
            start_watchdog = getattr(self.port, "start_watchdog", None)
            if start_watchdog is not None:
                start_watchdog()
            self.armed = True
            self.state = STATE_ARMED
            self.have_sp = False
            self.safety.arm_reset()
            self.ctl.bumpless()
            self.ctl.latch_hold()
            # until the host's first set-point the links hold where they are
            st = self.ctl.st
            for i in range(N_LINKS):
                self.ctl.ref_um[i] = self.ctl.pos_um[i]
                self.ctl.vff_ums[i] = 0
                self.ctl.fff_mn[i] = 0
                st[L.C_SDIR + i] = 0      # and stiff: no soft direction from an earlier session
            st[L.C_SON] = 0
            self.req_mode = MODE_HOLD
        return 0

    def note_watchdog_reset(self):
        """At boot, after the hardware watchdog reset the chip: latch PALP_FAULT_INTERNAL
        (value INTERNAL_WATCHDOG_RESET), so the board stays disarmed until the host has seen
        the report and sent CLEAR_FAULT."""
        self.internal_tripped = True
        self.state = STATE_FAULT
        self.safety.trip(sf.FAULT_INTERNAL, sf.NO_LINK, INTERNAL_WATCHDOG_RESET)

    def disarm(self):
        self.armed = False
        self.state = STATE_FAULT if self.safety.latched else STATE_DISARMED

    def clear_fault(self):
        """CLEAR_FAULT: unlatch; the board stays disarmed until armed again."""
        self.safety.clear()
        if self.has_overruns:
            self.overrun_base = self.port.overruns
        self.overrun_tripped = False
        self.internal_tripped = False
        self.armed = False
        self.state = STATE_DISARMED
        return 0

    # ------------------------------------------------------------------ set-points
    def stage_setpoint(self, seq, mode, flags, resync=0):
        """A decoded, valid set-point is in sp_ref/sp_vel/sp_ff: keep it if it is the newest.

        Returns False (and counts) when it is older than, or the same as, the last one; a
        RESYNC set-point (a restarted host) is taken whatever its sequence number
        (palp_fw/ticker.py, stage_setpoint)."""
        return self.t.stage_setpoint(self, seq, mode, flags, resync)

    def _apply_setpoint(self):
        """The staged set-point into the loops' references (palp_fw/ticker.py, apply_setpoint)."""
        self.t.apply_setpoint(self)

    # ------------------------------------------------------------------ the tick
    def status(self):
        """The PALP_STATUS bits (palp_fw/ticker.py, status)."""
        return self.t.status(self)

    def tick(self):
        """One timer tick (see the module comment and palp_fw/ticker.py, tick). Does not raise
        (see _fail_safe)."""
        self.t.tick(self)

    def _fail_safe(self, exc, step):
        """An exception escaped `step` of the tick: a firmware bug, or a port that failed.

        The board vents (IDLE outputs, whatever `safe_state` says: holding needs the loops,
        and the loops may be what failed), disarms, latches PALP_FAULT_INTERNAL with
        value = step << 8 | exception kind (STEP_* here, safety.INTERNAL_EXC), and the tick
        goes on: the next ticks read the sensors, report and feed the watchdog as usual.
        Allocates nothing of its own (the exception object was made by whoever raised it).

        Only a port that cannot write the vent outputs makes this raise, and so Board.tick: a
        board that cannot reach its safe state must not feed the hardware watchdog."""
        kind = 0
        for k in range(len(sf.INTERNAL_EXC)):
            if isinstance(exc, sf.INTERNAL_EXC[k]):
                kind = k + 1
                break
        code = (step << 8) | kind
        self.internal_errors = (self.internal_errors + 1) & _SMALL
        self.internal_last = code
        self.armed = False
        self.sp_staged = False
        self.mode = MODE_IDLE
        self.state = STATE_FAULT
        if not self.internal_tripped:  # one report per latch: a bug that fires every tick
            self.internal_tripped = True     # must not flood the fault queue or the bus
            self.safety.trip(sf.FAULT_INTERNAL, sf.NO_LINK, code)
        ctl = self.ctl
        s = DAC_CENTRE if ctl.valve_type == VALVE_SERVO else 0   # ctl.safe_dac(), inline
        dac = ctl.dac
        for i in range(N_LINKS):
            dac[i] = s
        self.port.write_valves(dac)
