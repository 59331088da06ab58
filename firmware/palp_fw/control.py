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
# shapes the response.

from array import array

from palp_fw.compat import clamp, const, native, q

N_LINKS = const(6)
DAC_CENTRE = const(2048)
DAC_MAX = const(4095)

MODE_IDLE = const(0)
MODE_HOLD = const(1)
MODE_FORCE = const(2)
MODE_POSITION = const(3)

VALVE_SERVO = const(0)
VALVE_REGULATOR = const(1)

# operand clamps that keep every product a small int (see configure())
_E_POS_MAX = const(20000)      # um
_E_VEL_MAX = const(200000)     # um/s
_E_F_MAX = const(30000)        # mN
_V_MAX = const(400000)         # um/s


def _zeros():
    return array("i", [0] * N_LINKS)


class LinkControl:
    """Six links' loop state as fixed arrays (structure of arrays, as in C)."""

    def __init__(self):
        # measurements, updated by measure()
        self.pos_um = _zeros()
        self.prev_um = _zeros()
        self.dpos_um = _zeros()     # change since the last tick (plausibility check)
        self.vel_ums = _zeros()
        self.p1 = _zeros()          # 0.01 kPa
        self.p2 = _zeros()
        self.force_mn = _zeros()
        # references
        self.ref_um = _zeros()      # POSITION: l_ref
        self.vff_ums = _zeros()     # velocity feed-forward
        self.fff_mn = _zeros()      # force feed-forward (POSITION) or force set-point (FORCE)
        self.hold_um = _zeros()
        self.fref_mn = _zeros()     # what the force loop tracks (for telemetry and tests)
        # integrators
        self.xint = _zeros()        # position servo, mN << 16
        self.fint = _zeros()        # force loop: servo counts << 16, regulator 0.01 kPa << 12
        # outputs
        self.dac = array("i", [DAC_CENTRE] * N_LINKS)
        self.primed = False
        self.valve_type = VALVE_SERVO
        self.tick_hz = 1000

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
        self.ki_q16 = q(p("x_ki_n_mm_s") * dt, 16, 40000)           # mN per um per tick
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

    # ---------------------------------------------------------------- sensing
    @native
    def measure(self, enc, pres):
        """Raw counts -> um, 0.01 kPa, mN, filtered um/s. `enc` 6 counts, `pres` p1[0..5] p2[0..5]."""
        pos = self.pos_um
        prev = self.prev_um
        vel = self.vel_ums
        p1 = self.p1
        p2 = self.p2
        fm = self.force_mn
        hz = self.tick_hz
        va = self.va_q8
        dpos = self.dpos_um
        eq = self.enc_q8
        pq = self.pk_q12
        off = self.p_off
        a1 = self.a1c
        a2 = self.a2c
        primed = self.primed
        for i in range(N_LINKS):
            x = (enc[i] * eq) >> 8
            pos[i] = x
            if primed:
                d = x - prev[i]
                dpos[i] = d
                raw = d * hz
                if raw > _V_MAX:
                    raw = _V_MAX
                elif raw < -_V_MAX:
                    raw = -_V_MAX
                vel[i] += ((raw - vel[i]) * va) >> 8
            prev[i] = x
            a = ((pres[i] * pq) >> 12) + off
            b = ((pres[i + N_LINKS] * pq) >> 12) + off
            p1[i] = a
            p2[i] = b
            fm[i] = (a * a1 - b * a2) // 10000
        self.primed = True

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

    # The loops run over all six links in one call each, with the clamps written out inline:
    # under MicroPython a function call costs more than the arithmetic it would save.

    @native
    def position_servo(self, ref, vff, fff):
        """fref_mn[i] = force (mN) that makes link i track ref[i] (um) with the velocity (um/s)
        and force (mN) feed-forwards vff[i], fff[i]; vff/fff may be None (zero)."""
        pos = self.pos_um
        vel = self.vel_ums
        xint = self.xint
        out = self.fref_mn
        kp = self.kp_q10
        kd = self.kd_q12
        ki = self.ki_q16
        ilim = self.ilim_q16
        fmax = self.fmax
        for i in range(N_LINKS):
            e = ref[i] - pos[i]
            if e > _E_POS_MAX:
                e = _E_POS_MAX
            elif e < -_E_POS_MAX:
                e = -_E_POS_MAX
            ev = -vel[i] if vff is None else vff[i] - vel[i]
            if ev > _E_VEL_MAX:
                ev = _E_VEL_MAX
            elif ev < -_E_VEL_MAX:
                ev = -_E_VEL_MAX
            xi = xint[i] + ki * e
            if xi > ilim:
                xi = ilim
            elif xi < -ilim:
                xi = -ilim
            xint[i] = xi
            f = ((kp * e) >> 10) + ((kd * ev) >> 12) + (xi >> 16)
            if fff is not None:
                f += fff[i]
            if f > fmax:
                f = fmax
            elif f < -fmax:
                f = -fmax
            out[i] = f

    @native
    def force_servo_valve(self):
        """Fig. 4 force loop, 5/3 servo valve: dac[i] from fref_mn[i] (see the module header)."""
        fref = self.fref_mn
        fm = self.force_mn
        vel = self.vel_ums
        fint = self.fint
        dac = self.dac
        kp = self.fkp_q16
        ki = self.fki_q16
        kv = self.fkv_q20
        umax = self.umax
        lim = umax << 16
        for i in range(N_LINKS):
            e = fref[i] - fm[i]
            if e > _E_F_MAX:
                e = _E_F_MAX
            elif e < -_E_F_MAX:
                e = -_E_F_MAX
            fi = fint[i] + ki * e
            if fi > lim:
                fi = lim
            elif fi < -lim:
                fi = -lim
            fint[i] = fi
            u = ((kp * e) >> 16) + (fi >> 16) + ((kv * vel[i]) >> 20)
            if u > umax:
                u = umax
            elif u < -umax:
                u = -umax
            dac[i] = DAC_CENTRE + u

    @native
    def force_regulator(self):
        """Force loop, head-side pressure regulator: dac[i] = head pressure set-point for
        fref_mn[i] by the static inverse (Fref + p2 A2) / A1 plus a PI on the force error."""
        fref = self.fref_mn
        fm = self.force_mn
        vel = self.vel_ums
        p2 = self.p2
        fint = self.fint
        dac = self.dac
        a1 = self.a1c
        a2 = self.a2c
        kp = self.rkp_q8
        ki = self.rki_q12
        kv = self.rkv_q16
        lim = self.rint_lim
        g = self.rdac_q16
        for i in range(N_LINKS):
            f = fref[i]
            e = f - fm[i]
            if e > _E_F_MAX:
                e = _E_F_MAX
            elif e < -_E_F_MAX:
                e = -_E_F_MAX
            ri = fint[i] + ki * e
            if ri > lim:
                ri = lim
            elif ri < -lim:
                ri = -lim
            fint[i] = ri
            p_set = (f * 10000 + p2[i] * a2) // a1
            p_set += ((kp * e) >> 8) + (ri >> 12) + ((kv * vel[i]) >> 16)
            if p_set > 60000:
                p_set = 60000
            elif p_set < 0:
                p_set = 0
            c = (p_set * g + 32768) >> 16
            dac[i] = c if c < DAC_MAX else DAC_MAX

    def safe_dac(self):
        """Valve command of the vent / safe state: servo valve closed at centre (a 5/3
        closed-centre valve has no vent position), regulator set to 0 kPa (head side vented)."""
        return DAC_CENTRE if self.valve_type == VALVE_SERVO else 0

    def run(self, mode):
        """One tick of the loops for all links in `mode`; fills self.dac."""
        dac = self.dac
        if mode == MODE_IDLE:
            s = self.safe_dac()
            for i in range(N_LINKS):
                dac[i] = s
                self.xint[i] = 0
                self.fint[i] = 0
                self.fref_mn[i] = 0
            return
        if mode == MODE_FORCE:
            # the force set-points arrive in fff_mn (the FORCE-mode reference, mN)
            for i in range(N_LINKS):
                self.fref_mn[i] = clamp(self.fff_mn[i], -self.fmax, self.fmax)
        elif mode == MODE_HOLD:
            self.position_servo(self.hold_um, None, None)
        else:
            self.position_servo(self.ref_um, self.vff_ums, self.fff_mn)
        if self.valve_type == VALVE_SERVO:
            self.force_servo_valve()
        else:
            self.force_regulator()
