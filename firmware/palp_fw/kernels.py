# The tick's arithmetic, in plain Python: the reference the viper kernels must equal bit for bit.
#
# Every function here has a twin of the same name and arguments in palp_fw/kernels_viper.py,
# compiled to machine code by MicroPython's viper emitter where the port has one (a board, the
# unix port); palp_fw.kern picks the module at import. This one runs on CPython (the sim port)
# and on ports without a native emitter (the WebAssembly port). Both are written as C would be:
# fixed arrays indexed with the offsets of palp_fw.layout, integer fixed point, no allocation.
# All intermediate values stay inside 32-bit signed range (the viper twin wraps silently): the
# bounds are the clamps of control.configure().
#
# tests/firmware/test_fw_kernels.py runs both over many ticks and compares every word.

from palp_fw.layout import (
    B_DS,
    B_FF,
    B_FLAGS,
    B_KS,
    B_MODE,
    B_REF,
    B_SDIR,
    B_SEQ,
    B_VEL,
    C_A1,
    C_A2,
    C_DAC,
    C_DPOS,
    C_DS,
    C_EQ,
    C_FFF,
    C_FINT,
    C_FKI,
    C_FKP,
    C_FKV,
    C_FM,
    C_FMAX,
    C_FREF,
    C_HOLD,
    C_HZ,
    C_ILIM,
    C_KD,
    C_KI,
    C_KP,
    C_KS,
    C_P1,
    C_P2,
    C_POFF,
    C_POS,
    C_PQ,
    C_PREV,
    C_PRIMED,
    C_RDAC,
    C_REF,
    C_RKI,
    C_RKP,
    C_RKV,
    C_RLIM,
    C_SDIR,
    C_SOFT_HI,
    C_SOFT_LO,
    C_SON,
    C_UMAX,
    C_VA,
    C_VALVE,
    C_VEL,
    C_VFF,
    C_XFFF,
    C_XINT,
    C_XREF,
    C_XVFF,
    S_EV,
    S_EVMAX,
    S_HI,
    S_HZ,
    S_INSIDE,
    S_JUMP,
    S_LAST,
    S_LO,
    S_NEV,
    S_PMAX,
    S_POS_HI,
    S_POS_LO,
    S_RAIL,
    S_RAILT,
    S_REGQ12,
    S_SOFT_HI,
    S_SOFT_LO,
    S_STUCK,
    S_STUCKT,
    S_SUPC,
    S_SUPERR,
    S_SUPMAX,
    S_SUPOPEN,
    S_SUPR,
    S_SUPRISE,
    S_SUPT,
    S_SUPVMAX,
    S_WD,
    S_WDLIM,
)

NAME = "python"

# fault codes and modes (safety.FAULT_*, control.MODE_*), repeated to keep this module a leaf
_F_WATCHDOG = 1
_F_PRESSURE = 2
_F_POSITION = 3
_F_SENSOR = 4
_F_SUPPLY = 5
_NO_LINK = 255
_IDLE = 0
_HOLD = 1
_FORCE = 2
_V_MAX = 400000      # um/s
_E_POS_MAX = 20000   # um
_E_VEL_MAX = 200000  # um/s
_E_F_MAX = 30000     # mN
_CENTRE = 2048
_DAC_MAX = 4095
_FORCE_OFFSET = 32768
# the soft direction u (SETPOINT6's extension), Q14: the decoder takes u = 0 or sum(u_i^2)
# within 1 % of 2**28, so |u_i| <= 16465 (16466**2 > _N2_HI) and |u| <= 1.005
_U_MAX = 16465
_N2_LO = 265751102   # 2**28 - 2**28 // 100
_N2_HI = 271119810   # 2**28 + 2**28 // 100
_P_MAX = 60000       # um: |u.e| <= 1.005 * sqrt(6) * _E_POS_MAX = 49,240 (clamped all the same)
_PV_MAX = 40000      # 16 um/s: |u.ev| / 16 <= 1.005 * sqrt(6) * _E_VEL_MAX / 16 = 30,775
_G_IN_MAX = 16383    # the operands of k_soft and d_soft (<= 65535): 65535 * 16383 < 2**30


# ------------------------------------------------------------------ HAL helpers
def copy32(dst, src, n):
    """dst[0:n] = src[0:n] for int arrays, without a slice."""
    for i in range(n):
        dst[i] = src[i]


def copy8(dst, src, n):
    """dst[0:n] = src[0:n] for byte buffers, without a slice."""
    for i in range(n):
        dst[i] = src[i]


# ------------------------------------------------------------------ the stub port's copies
class StubIO:
    """palp_fw.stub.StubPort's sensor, valve and CAN copies (a board's DMA buffers and CAN
    FIFOs in a real port). StubPort holds: _enc, _pres, _valves (the stub plant's count
    arrays), rx_meta (array('i'): head, count, 16 ids, 16 lengths), rx_buf (16 frames of 64
    bytes), tx_meta (array('i'): frames sent, last id, last length), tx_last (64 bytes: the
    last frame sent), _ret."""

    def read_encoders(self, buf):
        src = self._enc
        for i in range(6):
            buf[i] = src[i]

    def read_pressures(self, buf):
        src = self._pres
        for i in range(12):
            buf[i] = src[i]

    def write_valves(self, buf):
        dst = self._valves
        for i in range(6):
            dst[i] = buf[i]

    def can_recv(self, buf):
        m = self.rx_meta
        if m[1] == 0:
            return None
        j = m[0]
        n = m[18 + j]
        d = self.rx_buf
        o = j * 64
        for k in range(n):
            buf[k] = d[o + k]
        m[0] = (j + 1) & 15
        m[1] = m[1] - 1
        r = self._ret
        r[0] = m[2 + j]
        r[1] = n
        return r

    def can_send(self, can_id, data, length, fd):
        # like a board's FIFO write: the frame copied out, no attribute written (StubPort has
        # properties, so every attribute store on it would search its classes first)
        m = self.tx_meta
        m[0] = m[0] + 1
        m[1] = can_id
        m[2] = length
        d = self.tx_last
        for k in range(length):
            d[k] = data[k]
        return True


# ------------------------------------------------------------------ control
def measure(c, enc, pres):
    """Raw counts -> um, 0.01 kPa, mN and filtered um/s (LinkControl.measure)."""
    hz = c[C_HZ]
    va = c[C_VA]
    eq = c[C_EQ]
    pq = c[C_PQ]
    off = c[C_POFF]
    a1 = c[C_A1]
    a2 = c[C_A2]
    primed = c[C_PRIMED]
    for i in range(6):
        x = (enc[i] * eq) >> 8
        c[C_POS + i] = x
        if primed:
            d = x - c[C_PREV + i]
            c[C_DPOS + i] = d
            raw = d * hz
            if raw > _V_MAX:
                raw = _V_MAX
            elif raw < -_V_MAX:
                raw = -_V_MAX
            v = c[C_VEL + i]
            c[C_VEL + i] = v + (((raw - v) * va) >> 8)
        c[C_PREV + i] = x
        a = ((pres[i] * pq) >> 12) + off
        b = ((pres[i + 6] * pq) >> 12) + off
        c[C_P1 + i] = a
        c[C_P2 + i] = b
        c[C_FM + i] = (a * a1 - b * a2) // 10000
    c[C_PRIMED] = 1


def _position_servo(c, ref, vff, fff):
    """fref = the force (mN) that makes each link track c[ref + i] with the feed-forwards at
    c[vff + i] (um/s) and c[fff + i] (mN); an offset < 0 is no feed-forward."""
    kp = c[C_KP]
    kd = c[C_KD]
    ki = c[C_KI]
    ilim = c[C_ILIM]
    fmax = c[C_FMAX]
    for i in range(6):
        e = c[ref + i] - c[C_POS + i]
        if e > _E_POS_MAX:
            e = _E_POS_MAX
        elif e < -_E_POS_MAX:
            e = -_E_POS_MAX
        ev = (c[vff + i] if vff >= 0 else 0) - c[C_VEL + i]
        if ev > _E_VEL_MAX:
            ev = _E_VEL_MAX
        elif ev < -_E_VEL_MAX:
            ev = -_E_VEL_MAX
        xi = c[C_XINT + i] + ki * e
        if xi > ilim:
            xi = ilim
        elif xi < -ilim:
            xi = -ilim
        c[C_XINT + i] = xi
        f = ((kp * e) >> 10) + ((kd * ev) >> 12) + (xi >> 16)
        if fff >= 0:
            f += c[fff + i]
        if f > fmax:
            f = fmax
        elif f < -fmax:
            f = -fmax
        c[C_FREF + i] = f


def _soft_split(c):
    """POSITION with a soft direction u (c[C_SDIR + i], Q14, a unit vector): the inputs that
    make _position_servo soft along u. With e = ref - pos and ev = vff - vel (clamped as the
    servo clamps them), p = u.e and pv = u.ev, it writes for each link
        C_XREF = pos + (e - u_i p)          the servo then sees the error across u only:
        C_XVFF = vel + (ev - u_i pv)        kp, kd and the integrator act across u
        C_XFFF = fff + u_i (k_soft p + d_soft pv)    the force along u, k_soft in 1e-4 mN/um
                                                     (C_KS), d_soft in 1e-5 mN per um/s (C_DS)
    so the integrator keeps what it holds (the weight) but gains nothing along u. Fixed point:
    p in um (2 um into k_soft), pv in 16 um/s, each split rounded to the nearest; every
    product's bound is beside it."""
    pq = 0
    vq = 0
    for i in range(6):
        x = c[C_POS + i]
        e = c[C_REF + i] - x
        if e > _E_POS_MAX:
            e = _E_POS_MAX
        elif e < -_E_POS_MAX:
            e = -_E_POS_MAX
        ev = c[C_VFF + i] - c[C_VEL + i]
        if ev > _E_VEL_MAX:
            ev = _E_VEL_MAX
        elif ev < -_E_VEL_MAX:
            ev = -_E_VEL_MAX
        c[C_XREF + i] = e
        c[C_XVFF + i] = ev
        u = c[C_SDIR + i]
        pq += (u * e) >> 10             # 16465 * 2e4 = 3.3e8; the sum is um in Q4
        vq += (u * (ev >> 4)) >> 10     # 16465 * 12500 = 2.1e8; the sum is um/s
    p = (pq + 8) >> 4                   # um
    if p > _P_MAX:
        p = _P_MAX
    elif p < -_P_MAX:
        p = -_P_MAX
    pv = (vq + 8) >> 4                  # 16 um/s
    if pv > _PV_MAX:
        pv = _PV_MAX
    elif pv < -_PV_MAX:
        pv = -_PV_MAX
    pk = p >> 1                         # 2 um: 32.8 mm before it clamps
    if pk > _G_IN_MAX:
        pk = _G_IN_MAX
    elif pk < -_G_IN_MAX:
        pk = -_G_IN_MAX
    pd = pv                             # 262 mm/s before it clamps
    if pd > _G_IN_MAX:
        pd = _G_IN_MAX
    elif pd < -_G_IN_MAX:
        pd = -_G_IN_MAX
    # mN along u: 1e-4 mN/um * 2 um = 1/5000 mN, 1e-5 mN/(um/s) * 16 um/s = 1/6250 mN, rounded
    fs = (c[C_KS] * pk + 2500) // 5000 + (c[C_DS] * pd + 3125) // 6250    # 65535 * 16383 + 3125 < 2**30
    if fs > _E_F_MAX:
        fs = _E_F_MAX
    elif fs < -_E_F_MAX:
        fs = -_E_F_MAX
    for i in range(6):
        u = c[C_SDIR + i]
        e = c[C_XREF + i] - ((u * p + 8192) >> 14)      # 16465 * 6e4 = 9.9e8
        if e > _E_POS_MAX:
            e = _E_POS_MAX
        elif e < -_E_POS_MAX:
            e = -_E_POS_MAX
        c[C_XREF + i] = c[C_POS + i] + e
        ev = c[C_XVFF + i] - ((u * pv + 512) >> 10)     # 16465 * 4e4 = 6.6e8; um/s
        if ev > _E_VEL_MAX:
            ev = _E_VEL_MAX
        elif ev < -_E_VEL_MAX:
            ev = -_E_VEL_MAX
        c[C_XVFF + i] = c[C_VEL + i] + ev
        c[C_XFFF + i] = c[C_FFF + i] + ((u * fs + 8192) >> 14)   # 16465 * 3e4 = 4.9e8


def _force_servo_valve(c):
    """Fig. 4 force loop, 5/3 servo valve: dac from fref (control.py's header)."""
    kp = c[C_FKP]
    ki = c[C_FKI]
    kv = c[C_FKV]
    umax = c[C_UMAX]
    lim = umax << 16
    for i in range(6):
        e = c[C_FREF + i] - c[C_FM + i]
        if e > _E_F_MAX:
            e = _E_F_MAX
        elif e < -_E_F_MAX:
            e = -_E_F_MAX
        fi = c[C_FINT + i] + ki * e
        if fi > lim:
            fi = lim
        elif fi < -lim:
            fi = -lim
        c[C_FINT + i] = fi
        u = ((kp * e) >> 16) + (fi >> 16) + ((kv * c[C_VEL + i]) >> 20)
        if u > umax:
            u = umax
        elif u < -umax:
            u = -umax
        c[C_DAC + i] = _CENTRE + u


def _force_regulator(c):
    """Force loop, head-side regulator: static inverse (Fref + p2 A2) / A1 plus a PI."""
    a1 = c[C_A1]
    a2 = c[C_A2]
    kp = c[C_RKP]
    ki = c[C_RKI]
    kv = c[C_RKV]
    lim = c[C_RLIM]
    g = c[C_RDAC]
    for i in range(6):
        f = c[C_FREF + i]
        e = f - c[C_FM + i]
        if e > _E_F_MAX:
            e = _E_F_MAX
        elif e < -_E_F_MAX:
            e = -_E_F_MAX
        ri = c[C_FINT + i] + ki * e
        if ri > lim:
            ri = lim
        elif ri < -lim:
            ri = -lim
        c[C_FINT + i] = ri
        p_set = (f * 10000 + c[C_P2 + i] * a2) // a1
        p_set += ((kp * e) >> 8) + (ri >> 12) + ((kv * c[C_VEL + i]) >> 16)
        if p_set > 60000:
            p_set = 60000
        elif p_set < 0:
            p_set = 0
        d = (p_set * g + 32768) >> 16
        c[C_DAC + i] = d if d < _DAC_MAX else _DAC_MAX


def run(c, mode):
    """One tick of the loops for all links in `mode`; fills the DAC commands."""
    if mode == _IDLE:
        s = _CENTRE if c[C_VALVE] == 0 else 0
        for i in range(6):
            c[C_DAC + i] = s
            c[C_XINT + i] = 0
            c[C_FINT + i] = 0
            c[C_FREF + i] = 0
        return
    if mode == _FORCE:
        fmax = c[C_FMAX]
        for i in range(6):
            f = c[C_FFF + i]
            if f < -fmax:
                f = -fmax
            elif f > fmax:
                f = fmax
            c[C_FREF + i] = f
    elif mode == _HOLD:
        _position_servo(c, C_HOLD, -1, -1)    # a stiff hold: the soft direction is POSITION's
    elif c[C_SON]:
        _soft_split(c)
        _position_servo(c, C_XREF, C_XVFF, C_XFFF)
    else:
        _position_servo(c, C_REF, C_VFF, C_FFF)
    if c[C_VALVE] == 0:
        _force_servo_valve(c)
    else:
        _force_regulator(c)


def apply_sp(c, sp, force):
    """The staged set-point sp into the loops' references; 1 if a reference was clamped."""
    lo = c[C_SOFT_LO]
    hi = c[C_SOFT_HI]
    clamped = 0
    for i in range(6):
        r = sp[B_REF + i]
        if force:
            c[C_FFF + i] = r
        else:
            if r < lo:
                clamped = 1
                r = lo
            elif r > hi:
                clamped = 1
                r = hi
            c[C_REF + i] = r
            c[C_VFF + i] = sp[B_VEL + i]
            c[C_FFF + i] = sp[B_FF + i]
    on = 0
    for i in range(6):      # the soft direction (POSITION's; the decoder checked it)
        u = sp[B_SDIR + i]
        c[C_SDIR + i] = u
        if u:
            on = 1
    c[C_SON] = on
    c[C_KS] = sp[B_KS]
    c[C_DS] = sp[B_DS]
    return clamped


# ------------------------------------------------------------------ safety
def _ev(s, code, link, value):
    k = s[S_NEV]
    if k < S_EVMAX:
        j = S_EV + 3 * k
        s[j] = code
        s[j + 1] = link
        s[j + 2] = value
        s[S_NEV] = k + 1


def sensors(s, c, pres):
    """ADC at its top rail for rail_ticks; an encoder step larger than enc_jump. Returns the
    number of trip events found (Safety.flush trips them)."""
    s[S_NEV] = 0
    railt = s[S_RAILT]
    for i in range(12):
        p = pres[i]
        if p >= 4095:
            r = s[S_RAIL + i] + 1
            s[S_RAIL + i] = r
            if r >= railt:
                _ev(s, _F_SENSOR, i % 6, p)
        elif s[S_RAIL + i]:
            s[S_RAIL + i] = 0
    jump = s[S_JUMP]
    for i in range(6):
        d = c[C_DPOS + i]
        if d > jump or d < -jump:
            _ev(s, _F_SENSOR, i, d)
    return s[S_NEV]


def armed_checks(s, c):
    """Armed only: the watchdog, chamber pressures, soft position limits. Returns the events."""
    s[S_NEV] = 0
    wd = s[S_WD] + 1
    s[S_WD] = wd
    if wd > s[S_WDLIM]:  # feed() then this check run in the same tick
        _ev(s, _F_WATCHDOG, _NO_LINK, (wd * 1000) // s[S_HZ])
    pmax = s[S_PMAX]
    for i in range(6):
        p = c[C_P1 + i]
        if p > pmax:
            _ev(s, _F_PRESSURE, i, p)
        p = c[C_P2 + i]
        if p > pmax:
            _ev(s, _F_PRESSURE, i, p)
    lo = s[S_SOFT_LO]
    hi = s[S_SOFT_HI]
    plo = s[S_POS_LO]
    phi = s[S_POS_HI]
    for i in range(6):
        x = c[C_POS + i]
        if x >= lo and x <= hi:
            s[S_INSIDE + i] = 1
        elif s[S_INSIDE + i] and (x < plo or x > phi):
            _ev(s, _F_POSITION, i, x)
    return s[S_NEV]


def after_checks(s, c, pres, flags):
    """After the loops: supply loss (flags & 1: the loops ran), stuck sensors (flags & 2: the
    valve is a regulator). Returns the events. safety.py's docstrings say what each judges."""
    s[S_NEV] = 0
    regulator = flags & 2
    if flags & 1:
        opening = s[S_SUPOPEN]
        pmax = s[S_SUPMAX]
        rise = s[S_SUPRISE]
        vmax = s[S_SUPVMAX]
        err = s[S_SUPERR]
        q12 = s[S_REGQ12]
        st = s[S_SUPT]
        for i in range(6):
            p = -1
            v = c[C_VEL + i]
            d = c[C_DAC + i]
            if regulator:
                if ((d * q12) >> 12) - c[C_P1 + i] > err and v < vmax:
                    p = c[C_P1 + i]
            else:
                u = d - 2048
                if u >= opening and v < vmax:
                    p = c[C_P1 + i]        # head side fed; it expands when the link extends
                elif u <= -opening and v > -vmax:
                    p = c[C_P2 + i]        # rod side fed; it expands when the link retracts
            if p < 0 or p > pmax:
                s[S_SUPC + i] = 0
                continue
            n = s[S_SUPC + i]
            if n == 0 or p > s[S_SUPR + i] + rise:
                s[S_SUPR + i] = p       # a new streak, or the chamber is filling
                s[S_SUPC + i] = 1
                continue
            n += 1
            s[S_SUPC + i] = n
            if n > st:
                _ev(s, _F_SUPPLY, i, p)
    pmax_cnt = (s[S_SUPMAX] * 4095) // 50000
    stt = s[S_STUCKT]
    for k in range(12):
        x = pres[k]
        if regulator:
            if k >= 6:
                continue
            d = c[C_DAC + k]
        else:
            d = pres[k + 6] if k < 6 else pres[k - 6]
        if x != s[S_LAST + k] or x < 80 or x > pmax_cnt:
            s[S_LAST + k] = x
            s[S_STUCK + k] = 0
            s[S_LO + k] = d
            s[S_HI + k] = d
            continue
        if d < s[S_LO + k]:
            s[S_LO + k] = d
        elif d > s[S_HI + k]:
            s[S_HI + k] = d
        if s[S_HI + k] - s[S_LO + k] >= 40:  # count from when the driver has moved
            n = s[S_STUCK + k] + 1
            s[S_STUCK + k] = n
            if n >= stt:
                _ev(s, _F_SENSOR, k % 6, x)
    return s[S_NEV]


# ------------------------------------------------------------------ real-time frames
def rx_setpoint6(rx, n, sp):
    """One received SETPOINT6 frame (n bytes in rx) into sp. A frame of 1..64 bytes whose bytes
    past the 56-byte payload are zero (zero-truncated, FD-padded); missing bytes read as zero
    (they are zeroed in rx), so a frame of the 40 bytes before the soft-direction extension
    has none. Returns seq | mode << 16 | flags << 18, or -1 refused (bad length, mode not a
    PALP_MODE, a flag bit PALP_SP_FLAG does not define, a soft direction that is neither zero
    nor a unit vector: sum(u_i^2) off 2**28 by more than 1 %): then sp is untouched."""
    if n < 1 or n > 64:
        return -1
    for k in range(56, n):
        if rx[k] != 0:
            return -1
    for k in range(n, 56):
        rx[k] = 0
    mode = rx[38]
    if mode > 3 or rx[39] > 3:      # a PALP_MODE; flags only PALP_SP_FLAG's CLAMPED | RESYNC
        return -1
    n2 = 0
    for i in range(6):
        k = 40 + 2 * i
        v = rx[k] | (rx[k + 1] << 8)
        if v & 0x8000:
            v -= 0x10000
        if v > _U_MAX or v < -_U_MAX:
            return -1
        n2 += v * v                 # < 2**28 * 1.01 + 16465**2 < 2**30: it stops above _N2_HI
        if n2 > _N2_HI:
            return -1
    if n2 != 0 and n2 < _N2_LO:
        return -1
    force = mode == _FORCE
    for i in range(6):
        k = 2 + 2 * i
        r = rx[k] | (rx[k + 1] << 8)
        sp[B_REF + i] = r - _FORCE_OFFSET if force else r
        k = 14 + 2 * i
        v = rx[k] | (rx[k + 1] << 8)
        if v & 0x8000:
            v -= 0x10000
        sp[B_VEL + i] = v * 10
        k = 26 + 2 * i
        v = rx[k] | (rx[k + 1] << 8)
        if v & 0x8000:
            v -= 0x10000
        sp[B_FF + i] = v
    for i in range(6):
        k = 40 + 2 * i
        v = rx[k] | (rx[k + 1] << 8)
        if v & 0x8000:
            v -= 0x10000
        sp[B_SDIR + i] = v
    sp[B_KS] = rx[52] | (rx[53] << 8)
    sp[B_DS] = rx[54] | (rx[55] << 8)
    sp[B_SEQ] = rx[0] | (rx[1] << 8)
    sp[B_MODE] = mode
    sp[B_FLAGS] = rx[39]
    return sp[B_SEQ] | (mode << 16) | (rx[39] << 18)


def _u16(t, k, v):
    if v < 0:
        v = 0
    elif v > 65535:
        v = 65535
    t[k] = v & 0xFF
    t[k + 1] = v >> 8


def tlm6(t, c, w, t_us, seq, sp_seq, status, mode):
    """TELEMETRY6 into t (64 bytes): the header fields, positions and pressures from c,
    clamped to u16, wrench w (6 int16); returns the CAN FD length of the zero-truncated
    payload. t_us < 2**30, the others u16 (mode u8)."""
    t[0] = t_us & 0xFF
    t[1] = (t_us >> 8) & 0xFF
    t[2] = (t_us >> 16) & 0xFF
    t[3] = (t_us >> 24) & 0xFF
    t[4] = seq & 0xFF
    t[5] = (seq >> 8) & 0xFF
    t[6] = sp_seq & 0xFF
    t[7] = (sp_seq >> 8) & 0xFF
    t[8] = status & 0xFF
    t[9] = (status >> 8) & 0xFF
    for i in range(6):
        _u16(t, 10 + 2 * i, c[C_POS + i])
        _u16(t, 22 + 2 * i, c[C_P1 + i])
        _u16(t, 34 + 2 * i, c[C_P2 + i])
    t[46] = mode & 0xFF
    for i in range(6):
        v = w[i]
        t[47 + 2 * i] = v & 0xFF
        t[48 + 2 * i] = (v >> 8) & 0xFF
    n = 59
    while n > 1 and t[n - 1] == 0:
        n -= 1
    if n <= 8:
        return n
    if n <= 24:
        return (n + 3) & ~3
    if n <= 32:
        return 32
    if n <= 48:
        return 48
    return 64
