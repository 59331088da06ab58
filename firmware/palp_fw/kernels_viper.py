# ruff: noqa: F821  (ptr8, ptr32: viper's types, known to the MicroPython compiler only)
# The tick's arithmetic as viper machine code: the twin of palp_fw/kernels.py (same functions,
# same arguments, same results bit for bit; tests/firmware/test_fw_kernels.py checks it).
#
# Only a port with a native emitter compiles this module: on the WebAssembly port the decorator
# lines are a SyntaxError, and palp_fw.kern then takes palp_fw.kernels. mpy-cross compiles it
# ahead of time for a board (-march=armv7emsp, armv7emdp, x64).
#
# Viper ints are machine words (32 bits on a Cortex-M) that wrap silently: every product here is
# bounded below 2**31 by the clamps of control.configure(). ptr8 loads zero-extend (int16 fields
# are sign-extended by hand); `//` floors as in Python. No kernel calls another (a pointer passed
# through a Python call becomes an int object, which could allocate): each is one flat loop.
# The offsets below are palp_fw/layout.py's (a const is folded only where it is declared).

import micropython
from micropython import const

NAME = "viper"

C_POS = const(0)
C_PREV = const(6)
C_DPOS = const(12)
C_VEL = const(18)
C_P1 = const(24)
C_P2 = const(30)
C_FM = const(36)
C_REF = const(42)
C_VFF = const(48)
C_FFF = const(54)
C_HOLD = const(60)
C_FREF = const(66)
C_XINT = const(72)
C_FINT = const(78)
C_DAC = const(84)
C_PRIMED = const(90)
C_HZ = const(91)
C_VA = const(92)
C_EQ = const(93)
C_PQ = const(94)
C_POFF = const(95)
C_A1 = const(96)
C_A2 = const(97)
C_KP = const(98)
C_KD = const(99)
C_KI = const(100)
C_ILIM = const(101)
C_FMAX = const(102)
C_FKP = const(103)
C_FKI = const(104)
C_FKV = const(105)
C_UMAX = const(106)
C_RKP = const(107)
C_RKI = const(108)
C_RKV = const(109)
C_RLIM = const(110)
C_RDAC = const(111)
C_VALVE = const(112)
C_SOFT_LO = const(113)
C_SOFT_HI = const(114)
C_SDIR = const(115)
C_KS = const(121)
C_DS = const(122)
C_SON = const(123)
C_XREF = const(124)
C_XVFF = const(130)
C_XFFF = const(136)
S_RAIL = const(0)
S_STUCK = const(12)
S_LAST = const(24)
S_LO = const(36)
S_HI = const(48)
S_SUPC = const(60)
S_SUPR = const(66)
S_INSIDE = const(72)
S_WD = const(78)
S_WDLIM = const(79)
S_PMAX = const(80)
S_SOFT_LO = const(81)
S_SOFT_HI = const(82)
S_POS_LO = const(83)
S_POS_HI = const(84)
S_JUMP = const(85)
S_RAILT = const(86)
S_STUCKT = const(87)
S_SUPOPEN = const(88)
S_SUPERR = const(89)
S_SUPMAX = const(90)
S_SUPRISE = const(91)
S_SUPT = const(92)
S_SUPVMAX = const(93)
S_REGQ12 = const(94)
S_HZ = const(95)
S_NEV = const(96)
S_EV = const(97)
S_EVMAX = const(20)
B_REF = const(0)
B_VEL = const(6)
B_FF = const(12)
B_SEQ = const(18)
B_MODE = const(19)
B_FLAGS = const(20)
B_SDIR = const(21)
B_KS = const(27)
B_DS = const(28)

_F_WATCHDOG = const(1)
_F_PRESSURE = const(2)
_F_POSITION = const(3)
_F_SENSOR = const(4)
_F_SUPPLY = const(5)
_NO_LINK = const(255)
_V_MAX = const(400000)
_E_POS_MAX = const(20000)
_E_VEL_MAX = const(200000)
_E_F_MAX = const(30000)
_CENTRE = const(2048)
_DAC_MAX = const(4095)
_FORCE_OFFSET = const(32768)
_U_MAX = const(16465)
_N2_LO = const(265751102)
_N2_HI = const(271119810)
_P_MAX = const(60000)
_PV_MAX = const(40000)
_G_IN_MAX = const(16383)


# ------------------------------------------------------------------ HAL helpers
@micropython.viper
def copy32(dst: ptr32, src: ptr32, n: int):
    for i in range(n):
        dst[i] = src[i]


@micropython.viper
def copy8(dst: ptr8, src: ptr8, n: int):
    for i in range(n):
        dst[i] = src[i]


# ------------------------------------------------------------------ the stub port's copies
class StubIO:
    @micropython.viper
    def read_encoders(self, buf: ptr32):
        src = ptr32(self._enc)
        for i in range(6):
            buf[i] = src[i]

    @micropython.viper
    def read_pressures(self, buf: ptr32):
        src = ptr32(self._pres)
        for i in range(12):
            buf[i] = src[i]

    @micropython.viper
    def write_valves(self, buf: ptr32):
        dst = ptr32(self._valves)
        for i in range(6):
            dst[i] = buf[i]

    @micropython.viper
    def can_recv(self, buf: ptr8):
        m = ptr32(self.rx_meta)
        if m[1] == 0:
            return None
        j = m[0]
        n = m[18 + j]
        d = ptr8(self.rx_buf)
        o = j * 64
        for k in range(n):
            buf[k] = d[o + k]
        m[0] = (j + 1) & 15
        m[1] = m[1] - 1
        r = self._ret
        r[0] = m[2 + j]
        r[1] = n
        return r

    @micropython.viper
    def can_send(self, can_id: int, data: ptr8, length: int, fd) -> bool:
        m = ptr32(self.tx_meta)
        m[0] = m[0] + 1
        m[1] = can_id
        m[2] = length
        d = ptr8(self.tx_last)
        for k in range(length):
            d[k] = data[k]
        return True


# ------------------------------------------------------------------ control
@micropython.viper
def measure(c: ptr32, enc: ptr32, pres: ptr32):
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


@micropython.viper
def run(c: ptr32, mode: int):
    if mode == 0:       # IDLE
        s = _CENTRE if c[C_VALVE] == 0 else 0
        for i in range(6):
            c[C_DAC + i] = s
            c[C_XINT + i] = 0
            c[C_FINT + i] = 0
            c[C_FREF + i] = 0
        return
    if mode == 2:       # FORCE
        fmax = c[C_FMAX]
        for i in range(6):
            f = c[C_FFF + i]
            if f < 0 - fmax:
                f = 0 - fmax
            elif f > fmax:
                f = fmax
            c[C_FREF + i] = f
    else:               # HOLD (no feed-forwards, no soft direction) or POSITION
        ref = C_REF
        vo = C_VFF
        fo = C_FFF
        ff = mode != 1
        if not ff:
            ref = C_HOLD
        elif c[C_SON]:      # soft along u: kernels._soft_split, the servo then on its outputs
            pq = 0
            vq = 0
            for i in range(6):
                e = c[C_REF + i] - c[C_POS + i]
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
                pq += (u * e) >> 10
                vq += (u * (ev >> 4)) >> 10
            p = (pq + 8) >> 4
            if p > _P_MAX:
                p = _P_MAX
            elif p < -_P_MAX:
                p = -_P_MAX
            pv = (vq + 8) >> 4
            if pv > _PV_MAX:
                pv = _PV_MAX
            elif pv < -_PV_MAX:
                pv = -_PV_MAX
            pk = p >> 1
            if pk > _G_IN_MAX:
                pk = _G_IN_MAX
            elif pk < -_G_IN_MAX:
                pk = -_G_IN_MAX
            pd = pv
            if pd > _G_IN_MAX:
                pd = _G_IN_MAX
            elif pd < -_G_IN_MAX:
                pd = -_G_IN_MAX
            fs = (c[C_KS] * pk + 2500) // 5000 + (c[C_DS] * pd + 3125) // 6250
            if fs > _E_F_MAX:
                fs = _E_F_MAX
            elif fs < -_E_F_MAX:
                fs = -_E_F_MAX
            for i in range(6):
                u = c[C_SDIR + i]
                e = c[C_XREF + i] - ((u * p + 8192) >> 14)
                if e > _E_POS_MAX:
                    e = _E_POS_MAX
                elif e < -_E_POS_MAX:
                    e = -_E_POS_MAX
                c[C_XREF + i] = c[C_POS + i] + e
                ev = c[C_XVFF + i] - ((u * pv + 512) >> 10)
                if ev > _E_VEL_MAX:
                    ev = _E_VEL_MAX
                elif ev < -_E_VEL_MAX:
                    ev = -_E_VEL_MAX
                c[C_XVFF + i] = c[C_VEL + i] + ev
                c[C_XFFF + i] = c[C_FFF + i] + ((u * fs + 8192) >> 14)
            ref = C_XREF
            vo = C_XVFF
            fo = C_XFFF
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
            ev = 0 - c[C_VEL + i]
            if ff:
                ev += c[vo + i]
            if ev > _E_VEL_MAX:
                ev = _E_VEL_MAX
            elif ev < -_E_VEL_MAX:
                ev = -_E_VEL_MAX
            xi = c[C_XINT + i] + ki * e
            if xi > ilim:
                xi = ilim
            elif xi < 0 - ilim:
                xi = 0 - ilim
            c[C_XINT + i] = xi
            f = ((kp * e) >> 10) + ((kd * ev) >> 12) + (xi >> 16)
            if ff:
                f += c[fo + i]
            if f > fmax:
                f = fmax
            elif f < 0 - fmax:
                f = 0 - fmax
            c[C_FREF + i] = f
    if c[C_VALVE] == 0:     # servo valve, Fig. 4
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
            elif fi < 0 - lim:
                fi = 0 - lim
            c[C_FINT + i] = fi
            u = ((kp * e) >> 16) + (fi >> 16) + ((kv * c[C_VEL + i]) >> 20)
            if u > umax:
                u = umax
            elif u < 0 - umax:
                u = 0 - umax
            c[C_DAC + i] = _CENTRE + u
    else:                   # head-side regulator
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
            elif ri < 0 - lim:
                ri = 0 - lim
            c[C_FINT + i] = ri
            p_set = (f * 10000 + c[C_P2 + i] * a2) // a1
            p_set += ((kp * e) >> 8) + (ri >> 12) + ((kv * c[C_VEL + i]) >> 16)
            if p_set > 60000:
                p_set = 60000
            elif p_set < 0:
                p_set = 0
            d = (p_set * g + 32768) >> 16
            c[C_DAC + i] = d if d < _DAC_MAX else _DAC_MAX


@micropython.viper
def apply_sp(c: ptr32, sp: ptr32, force: int) -> int:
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
    for i in range(6):
        u = sp[B_SDIR + i]
        c[C_SDIR + i] = u
        if u:
            on = 1
    c[C_SON] = on
    c[C_KS] = sp[B_KS]
    c[C_DS] = sp[B_DS]
    return clamped


# ------------------------------------------------------------------ safety
# A trip event is three words at S_EV + 3 * k (code, link, value), written inline each time.

@micropython.viper
def sensors(s: ptr32, c: ptr32, pres: ptr32) -> int:
    s[S_NEV] = 0
    railt = s[S_RAILT]
    for i in range(12):
        p = pres[i]
        if p >= 4095:
            r = s[S_RAIL + i] + 1
            s[S_RAIL + i] = r
            if r >= railt:
                k = s[S_NEV]
                if k < S_EVMAX:
                    j = S_EV + 3 * k
                    s[j] = _F_SENSOR
                    s[j + 1] = i % 6
                    s[j + 2] = p
                    s[S_NEV] = k + 1
        elif s[S_RAIL + i]:
            s[S_RAIL + i] = 0
    jump = s[S_JUMP]
    for i in range(6):
        d = c[C_DPOS + i]
        if d > jump or d < 0 - jump:
            k = s[S_NEV]
            if k < S_EVMAX:
                j = S_EV + 3 * k
                s[j] = _F_SENSOR
                s[j + 1] = i
                s[j + 2] = d
                s[S_NEV] = k + 1
    return s[S_NEV]


@micropython.viper
def armed_checks(s: ptr32, c: ptr32) -> int:
    s[S_NEV] = 0
    wd = s[S_WD] + 1
    s[S_WD] = wd
    if wd > s[S_WDLIM]:
        s[S_EV] = _F_WATCHDOG
        s[S_EV + 1] = _NO_LINK
        s[S_EV + 2] = (wd * 1000) // s[S_HZ]
        s[S_NEV] = 1
    pmax = s[S_PMAX]
    for i in range(12):     # p1 of links 0..5 then p2: the order of the pairs below
        li = i >> 1
        p = c[C_P1 + li] if (i & 1) == 0 else c[C_P2 + li]
        if p > pmax:
            k = s[S_NEV]
            if k < S_EVMAX:
                j = S_EV + 3 * k
                s[j] = _F_PRESSURE
                s[j + 1] = li
                s[j + 2] = p
                s[S_NEV] = k + 1
    lo = s[S_SOFT_LO]
    hi = s[S_SOFT_HI]
    plo = s[S_POS_LO]
    phi = s[S_POS_HI]
    for i in range(6):
        x = c[C_POS + i]
        if x >= lo and x <= hi:
            s[S_INSIDE + i] = 1
        elif s[S_INSIDE + i] and (x < plo or x > phi):
            k = s[S_NEV]
            if k < S_EVMAX:
                j = S_EV + 3 * k
                s[j] = _F_POSITION
                s[j + 1] = i
                s[j + 2] = x
                s[S_NEV] = k + 1
    return s[S_NEV]


@micropython.viper
def after_checks(s: ptr32, c: ptr32, pres: ptr32, flags: int) -> int:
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
                    p = c[C_P1 + i]
                elif u <= 0 - opening and v > 0 - vmax:
                    p = c[C_P2 + i]
            if p < 0 or p > pmax:
                s[S_SUPC + i] = 0
                continue
            n = s[S_SUPC + i]
            if n == 0 or p > s[S_SUPR + i] + rise:
                s[S_SUPR + i] = p
                s[S_SUPC + i] = 1
                continue
            n += 1
            s[S_SUPC + i] = n
            if n > st:
                k = s[S_NEV]
                if k < S_EVMAX:
                    j = S_EV + 3 * k
                    s[j] = _F_SUPPLY
                    s[j + 1] = i
                    s[j + 2] = p
                    s[S_NEV] = k + 1
    pmax_cnt = (s[S_SUPMAX] * 4095) // 50000
    stt = s[S_STUCKT]
    for q in range(12):
        if regulator:
            if q >= 6:
                break
            d = c[C_DAC + q]
        else:
            d = pres[q + 6] if q < 6 else pres[q - 6]
        x = pres[q]
        if x != s[S_LAST + q] or x < 80 or x > pmax_cnt:
            s[S_LAST + q] = x
            s[S_STUCK + q] = 0
            s[S_LO + q] = d
            s[S_HI + q] = d
            continue
        if d < s[S_LO + q]:
            s[S_LO + q] = d
        elif d > s[S_HI + q]:
            s[S_HI + q] = d
        if s[S_HI + q] - s[S_LO + q] >= 40:
            n = s[S_STUCK + q] + 1
            s[S_STUCK + q] = n
            if n >= stt:
                k = s[S_NEV]
                if k < S_EVMAX:
                    j = S_EV + 3 * k
                    s[j] = _F_SENSOR
                    s[j + 1] = q % 6
                    s[j + 2] = x
                    s[S_NEV] = k + 1
    return s[S_NEV]


# ------------------------------------------------------------------ real-time frames
@micropython.viper
def rx_setpoint6(rx: ptr8, n: int, sp: ptr32) -> int:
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
    n2 = 0                          # the soft direction: zero or a unit vector (kernels.py)
    for i in range(6):
        k = 40 + 2 * i
        v = rx[k] | (rx[k + 1] << 8)
        if v & 0x8000:
            v -= 0x10000
        if v > _U_MAX or v < -_U_MAX:
            return -1
        n2 += v * v
        if n2 > _N2_HI:
            return -1
    if n2 != 0 and n2 < _N2_LO:
        return -1
    off = _FORCE_OFFSET if mode == 2 else 0
    for i in range(6):
        k = 2 + 2 * i
        sp[B_REF + i] = (rx[k] | (rx[k + 1] << 8)) - off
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


@micropython.viper
def tlm6(t: ptr8, c: ptr32, w: ptr32, t_us: int, seq: int, sp_seq: int, status: int, mode: int) -> int:
    t[0] = t_us
    t[1] = t_us >> 8
    t[2] = t_us >> 16
    t[3] = t_us >> 24
    t[4] = seq
    t[5] = seq >> 8
    t[6] = sp_seq
    t[7] = sp_seq >> 8
    t[8] = status
    t[9] = status >> 8
    for i in range(18):     # link[6], p1[6], p2[6], each clamped to u16
        v = c[C_POS + i] if i < 6 else (c[C_P1 + i - 6] if i < 12 else c[C_P2 + i - 12])
        if v < 0:
            v = 0
        elif v > 65535:
            v = 65535
        k = 10 + 2 * i
        t[k] = v
        t[k + 1] = v >> 8
    t[46] = mode
    for i in range(6):
        v = w[i]
        t[47 + 2 * i] = v
        t[48 + 2 * i] = v >> 8
    n = 59
    while n > 1:
        if t[n - 1] != 0:
            break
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
