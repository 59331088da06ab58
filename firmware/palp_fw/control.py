# Per-link control at the tick rate: the force-generation loop of seed 1 Fig. 4 inside a link
# position servo with velocity and force feed-forward.
#
# Everything in the tick is integer fixed point, as a C program on a small MCU would do it,
# because float arithmetic allocates under MicroPython. Internal units:
#   position um, velocity um/s, pressure 0.01 kPa gauge, force mN, valve command DAC counts.
# All products are bounded below 2**30 (MicroPython's small-int range on 32-bit ports) by
# clamping their operands; the bounds are stated next to each gain in `configure()`.
#
# Force loop, servo valve (both chambers): with the valve closed at centre the chamber pressures
# integrate the valve flow, so near an operating point Fg = p1 A1 - p2 A2 obeys
#     dFg/dt = r * u' - k_air * dl/dt                          (Eq. 3 combined over both chambers)
# with u' the opening from centre (counts), r the force rate per count and k_air the air-spring
# stiffness (the k_v term of Eq. 3: piston velocity is a disturbance on the pressures).
# The Fig. 4 controller inverts this nominal model:
#     u' = (Fref - Fg) / (r T_pn) + (k_air / r) dl/dt + integral
# so that Fg follows Fref with time constant T_pn and the velocity disturbance is cancelled by
# feed-forward; the integral absorbs the leakage term (-p/T_p of Eq. 3) and the model mismatch.
#
# Force loop, pressure regulator on the head side, rod side at constant pressure: the static
# inverse p1_set = (Fref + p2 A2) / A1 is exact, a PI on the force error corrects the
# regulator's droop and friction.
#
# Position servo: Fref = F_ff + kp (l_ref - l) + kd (v_ff - v) + ki * integral(l_ref - l),
# stiff enough (tens of rad/s) that the host's reference model G_r (Eq. 5), not the servo,
# shapes the response. With a soft direction u (a unit vector in link space, SETPOINT6's
# extension, POSITION only) the servo is an impedance along u at the tick rate: with
# e_s = u u.e and ev_s = u u.ev,
#     Fref = F_ff + kp (e - e_s) + kd (ev - ev_s) + k_soft e_s + d_soft ev_s + I,
#     I += ki (e - e_s)        (no integral along u; what I holds, the weight, it keeps)
# (palp_fw/kernels.py, _soft_split). u = 0 is the servo above, bit for bit.

from array import array

from palp_fw import layout as L
from palp_fw.compat import clamp, const, q
from palp_fw.kern import K

N_LINKS = const(6)
DAC_CENTRE = const(2048)
DAC_MAX = const(4095)

MODE_IDLE = const(0)
MODE_HOLD = const(1)
MODE_FORCE = const(2)
MODE_POSITION = const(3)

VALVE_SERVO = const(0)
VALVE_REGULATOR = const(1)

# operand clamps that keep every product inside 32 bits (see configure()); the kernels repeat them
_E_POS_MAX = const(20000)      # um
_E_VEL_MAX = const(200000)     # um/s
_E_F_MAX = const(30000)        # mN
_V_MAX = const(400000)         # um/s


class LinkControl:
    """Six links' loop state as fixed arrays (structure of arrays, as in C).

    All of it is one array('i'), `self.st` (layout.C_*); the per-link vectors below are views
    of it, and the gains configure() computes are copied into it, so that one kernel call
    (palp_fw.kern.K) gets the whole state as one pointer. `kernels` overrides the module the
    port chose (tests compare the two)."""

    def __init__(self, kernels=None):
        self.k = kernels or K
        st = array("i", [0] * L.C_N)
        self.st = st
        v = L.view
        # measurements, updated by measure()
        self.pos_um = v(st, L.C_POS, N_LINKS)
        self.prev_um = v(st, L.C_PREV, N_LINKS)
        self.dpos_um = v(st, L.C_DPOS, N_LINKS)     # change since the last tick (plausibility check)
        self.vel_ums = v(st, L.C_VEL, N_LINKS)
        self.p1 = v(st, L.C_P1, N_LINKS)            # 0.01 kPa
        self.p2 = v(st, L.C_P2, N_LINKS)
        self.force_mn = v(st, L.C_FM, N_LINKS)
        # references
        self.ref_um = v(st, L.C_REF, N_LINKS)       # POSITION: l_ref
        self.vff_ums = v(st, L.C_VFF, N_LINKS)      # velocity feed-forward
        self.fff_mn = v(st, L.C_FFF, N_LINKS)       # force feed-forward (POSITION) or force set-point (FORCE)
        self.hold_um = v(st, L.C_HOLD, N_LINKS)
        self.soft_dir = v(st, L.C_SDIR, N_LINKS)    # POSITION's soft direction, Q14 (0: none)
        self.fref_mn = v(st, L.C_FREF, N_LINKS)     # what the force loop tracks (for telemetry and tests)
        # integrators
        self.xint = v(st, L.C_XINT, N_LINKS)        # position servo, mN << 16
        self.fint = v(st, L.C_FINT, N_LINKS)        # force loop: servo counts << 16, regulator 0.01 kPa << 12
        # outputs
        self.dac = v(st, L.C_DAC, N_LINKS)
        for i in range(N_LINKS):
            self.dac[i] = DAC_CENTRE
        self.valve_type = VALVE_SERVO
        self.tick_hz = 1000

    @property
    def primed(self):
        """measure() has run at least once (the velocity filter has a previous position)."""
        return self.st[L.C_PRIMED] != 0

    # ---------------------------------------------------------------- parameters -> fixed point
    def configure(self, params, tick_hz):
        """Convert the float parameter table into integer gains (not called per tick)."""
        p = params.get
        dt = 1.0 / tick_hz
        self.tick_hz = tick_hz
        self.valve_type = VALVE_REGULATOR if p("valve_type") >= 0.5 else VALVE_SERVO
        # sensor scalings: counts * g >> 12; 4095 counts * 2**26 limit stays < 2**30 for <= 2e6 units/count
        self.enc_q8 = q(p("enc_mm_per_cnt") * 1000.0, 8, 1 << 18)            # um per count
        self.pk_q12 = q(p("p_kpa_per_cnt") * 100.0, 12, 1 << 18)             # 0.01 kPa per count
        self.p_off = int(p("p_offset_kpa") * 100.0)
        self.a1c = int(p("area1_mm2") * 100.0 + 0.5)                          # 0.01 mm^2
        self.a2c = int(p("area2_mm2") * 100.0 + 0.5)
        self.a1c = clamp(self.a1c, 1, 20000)  # p (<= 5e4) * A (<= 2e4) = 1e9
        self.a2c = clamp(self.a2c, 1, 20000)
        self.stroke_um = int(p("stroke_mm") * 1000.0)
        margin = int(p("soft_margin_mm") * 1000.0)
        self.soft_lo_um = margin
        self.soft_hi_um = self.stroke_um - margin
        # velocity low-pass, Q8: alpha = dt / (tau + dt)
        self.va_q8 = q(dt / (p("x_vtau_s") + dt), 8, 256)
        # position servo
        self.kp_q10 = q(p("x_kp_n_mm"), 10, 40000)                  # mN/um; * 2e4 um < 8.2e8
        self.kd_q12 = q(p("x_kd_n_mm_s"), 12, 4096)                 # mN per um/s; * 2e5 < 8.2e8
        self.ki_q16 = q(p("x_ki_n_mm_s") * dt, 16, 4000)            # mN per um per tick; * 2e4 um = 8e7
        # ...so the integrator's sum, xint (<= 15 N << 16 = 9.8e8) + ki * e, stays under 2^30 (a
        # small int on a 32-bit port: with the old 40000 it reached 1.78e9 and allocated in the
        # tick); 4000 is 61 N/(mm s) at 1 kHz, 120 times the default
        self.ilim_q16 = q(p("x_ilim_n") * 1000.0, 16, 15000 << 16)  # <= 15 N
        self.fmax = int(p("x_fmax_n") * 1000.0)
        self.fmax = clamp(self.fmax, 0, _E_F_MAX)
        # force loop, servo valve (Fig. 4 inverted nominal model, see header)
        rate = p("f_rate_n_s_cnt")                                   # N/s per count
        kp = 1.0 / (rate * p("f_tpn_s")) / 1000.0                   # counts per mN
        self.fkp_q16 = q(kp, 16, 30000)                              # * 3e4 mN < 9e8
        self.fki_q16 = q(kp * p("f_ki_per_s") * dt, 16, 30000)
        self.fkv_q20 = q(p("f_kair_n_mm") / rate / 1000.0, 20, 2500)  # counts per um/s; * 4e5 < 1e9
        self.umax = int(p("f_umax_cnt"))
        self.umax = clamp(self.umax, 0, 2047)
        # force loop, regulator
        self.rkp_q8 = q(p("r_kp_kpa_n") * 0.1, 8, 8000)             # 0.01 kPa per mN
        self.rki_q12 = q(p("r_ki_kpa_n_s") * 0.1 * dt, 12, 8000)     # 0.01 kPa per mN per tick
        self.rkv_q16 = q(p("r_kv_kpa_mm_s") * 0.1, 16, 2500)        # 0.01 kPa per um/s
        self.rdac_q16 = q(1.0 / (p("reg_kpa_per_cnt") * 100.0), 16, 1 << 14)  # counts per 0.01 kPa; * 6e4 < 1e9
        self.rint_lim = 50000 << 12
        st = self.st
        for at, x in ((L.C_HZ, tick_hz), (L.C_VA, self.va_q8), (L.C_EQ, self.enc_q8), (L.C_PQ, self.pk_q12),
                      (L.C_POFF, self.p_off), (L.C_A1, self.a1c), (L.C_A2, self.a2c), (L.C_KP, self.kp_q10),
                      (L.C_KD, self.kd_q12), (L.C_KI, self.ki_q16), (L.C_ILIM, self.ilim_q16),
                      (L.C_FMAX, self.fmax), (L.C_FKP, self.fkp_q16), (L.C_FKI, self.fki_q16),
                      (L.C_FKV, self.fkv_q20), (L.C_UMAX, self.umax), (L.C_RKP, self.rkp_q8),
                      (L.C_RKI, self.rki_q12), (L.C_RKV, self.rkv_q16), (L.C_RLIM, self.rint_lim),
                      (L.C_RDAC, self.rdac_q16), (L.C_VALVE, self.valve_type),
                      (L.C_SOFT_LO, self.soft_lo_um), (L.C_SOFT_HI, self.soft_hi_um)):
            st[at] = x

    # ---------------------------------------------------------------- sensing
    def measure(self, enc, pres):
        """Raw counts -> um, 0.01 kPa, mN, filtered um/s. `enc` 6 counts, `pres` p1[0..5] p2[0..5]
        (the kernel: palp_fw/kernels.py, measure)."""
        self.k.measure(self.st, enc, pres)

    # ---------------------------------------------------------------- loops
    def reset_integrators(self):
        for i in range(N_LINKS):
            self.xint[i] = 0
            self.fint[i] = 0

    def bumpless(self):
        """Start the position servo from the force a link carries now, so that arming under
        load (gravity) does not sag. Only a link at rest inside its soft limits carries its
        holding force; any other (vented, on an end stop, moving) starts from zero."""
        for i in range(N_LINKS):
            x = self.pos_um[i]
            v = self.vel_ums[i]
            f = 0
            if x >= self.soft_lo_um and x <= self.soft_hi_um and v < 5000 and v > -5000:
                f = self.force_mn[i]
            self.xint[i] = clamp(f << 16, -self.ilim_q16, self.ilim_q16)
            self.fint[i] = 0

    def latch_hold(self):
        for i in range(N_LINKS):
            self.hold_um[i] = self.pos_um[i]

    def safe_dac(self):
        """Valve command of the vent / safe state: servo valve closed at centre (a 5/3
        closed-centre valve has no vent position), regulator set to 0 kPa (head side vented)."""
        return DAC_CENTRE if self.valve_type == VALVE_SERVO else 0

    def run(self, mode):
        """One tick of the loops for all links in `mode`; fills self.dac (the kernel:
        palp_fw/kernels.py, run: position servo, then the servo-valve or regulator force loop)."""
        self.k.run(self.st, mode)
