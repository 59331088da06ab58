# Where the tick's state lives: one array('i') per object, like a C struct of fixed arrays.
#
# LinkControl keeps its per-link vectors and fixed-point gains in `ctl.st`, Safety its counters
# and thresholds in `saf.st`, Board its staged set-point in `board.sp`. The named attributes the
# rest of the firmware (and the tests) use, such as `ctl.pos_um`, are memoryviews of slices of
# those arrays, made once at construction, so `ctl.pos_um[i]` and the kernels' `c[C_POS + i]`
# are the same word. The kernels (palp_fw.kernels, palp_fw.kernels_viper) take the whole array
# as one pointer and index it with these offsets.
#
# palp_fw/kernels_viper.py repeats these numbers as its own const()s (a const is folded only in
# the module that declares it); tests/firmware/test_fw_kernels.py checks that they agree.

from palp_fw.compat import const

N_LINKS = const(6)

# ---- LinkControl.st: per-link vectors (6 words each), then scalars
C_POS = const(0)       # um
C_PREV = const(6)      # um, last tick's position
C_DPOS = const(12)     # um, change since the last tick
C_VEL = const(18)      # um/s, filtered
C_P1 = const(24)       # 0.01 kPa gauge
C_P2 = const(30)
C_FM = const(36)       # mN, p1 A1 - p2 A2
C_REF = const(42)      # um, POSITION reference
C_VFF = const(48)      # um/s, velocity feed-forward
C_FFF = const(54)      # mN, force feed-forward (POSITION) or set-point (FORCE)
C_HOLD = const(60)     # um, HOLD position
C_FREF = const(66)     # mN, what the force loop tracks
C_XINT = const(72)     # position integrator, mN << 16
C_FINT = const(78)     # force integrator: servo counts << 16, regulator 0.01 kPa << 12
C_DAC = const(84)      # valve commands, DAC counts
C_PRIMED = const(90)   # 1 once measure() has run
C_HZ = const(91)       # tick rate
C_VA = const(92)       # velocity low-pass alpha, Q8
C_EQ = const(93)       # um per encoder count, Q8
C_PQ = const(94)       # 0.01 kPa per ADC count, Q12
C_POFF = const(95)     # pressure offset, 0.01 kPa
C_A1 = const(96)       # head area, 0.01 mm^2
C_A2 = const(97)       # rod-side area
C_KP = const(98)       # position servo: kp Q10, kd Q12, ki Q16, integrator limit Q16, force limit
C_KD = const(99)
C_KI = const(100)
C_ILIM = const(101)
C_FMAX = const(102)
C_FKP = const(103)     # force loop, servo valve: kp Q16, ki Q16, k_air Q20, opening limit
C_FKI = const(104)
C_FKV = const(105)
C_UMAX = const(106)
C_RKP = const(107)     # force loop, regulator: kp Q8, ki Q12, kv Q16, integrator limit, DAC gain Q16
C_RKI = const(108)
C_RKV = const(109)
C_RLIM = const(110)
C_RDAC = const(111)
C_VALVE = const(112)   # VALVE_SERVO / VALVE_REGULATOR
C_SOFT_LO = const(113)  # um
C_SOFT_HI = const(114)
C_SDIR = const(115)    # 6: POSITION's soft direction u in link space, Q14 (SETPOINT6 extension); 0 = none
C_KS = const(121)      # stiffness along u, 0.1 N/m = 1e-4 mN/um (0..65535)
C_DS = const(122)      # damping along u, 0.01 N*s/m = 1e-5 mN per um/s (0..65535)
C_SON = const(123)     # 1 when u is not all zero (apply_sp sets it): the servo's soft branch
C_XREF = const(124)    # 6: the soft branch's inputs to the servo (kernels._soft_split): um,
C_XVFF = const(130)    # 6: um/s,
C_XFFF = const(136)    # 6: mN
C_N = const(142)

# ---- Safety.st: counters (12 channels or 6 links), thresholds, then the trip events a kernel
# found (code, link, value; Safety.flush() trips them in order)
S_RAIL = const(0)      # 12: ticks at the ADC's top rail
S_STUCK = const(12)    # 12: ticks frozen while the driver moved
S_LAST = const(24)     # 12: last raw reading (-1 at start)
S_LO = const(36)       # 12: the driver's range during a frozen streak
S_HI = const(48)       # 12
S_SUPC = const(60)     # 6: supply-loss streak length
S_SUPR = const(66)     # 6: fed chamber's pressure when the streak began
S_INSIDE = const(72)   # 6: link has been inside its soft limits since arming
S_WD = const(78)       # ticks since the last valid set-point
S_WDLIM = const(79)
S_PMAX = const(80)     # 0.01 kPa
S_SOFT_LO = const(81)  # um
S_SOFT_HI = const(82)
S_POS_LO = const(83)
S_POS_HI = const(84)
S_JUMP = const(85)     # um
S_RAILT = const(86)    # ticks
S_STUCKT = const(87)
S_SUPOPEN = const(88)  # counts
S_SUPERR = const(89)   # 0.01 kPa
S_SUPMAX = const(90)
S_SUPRISE = const(91)
S_SUPT = const(92)     # ticks
S_SUPVMAX = const(93)  # um/s
S_REGQ12 = const(94)   # regulator counts -> 0.01 kPa, Q12
S_HZ = const(95)
S_NEV = const(96)      # events found by the last kernel call
S_EV = const(97)       # S_EVMAX events of 3 words
S_EVMAX = const(20)
S_N = const(157)

# ---- Board.sp: the staged set-point (the SETPOINT6 decoder writes it whole)
B_REF = const(0)       # um (POSITION/HOLD) or mN (FORCE)
B_VEL = const(6)       # um/s
B_FF = const(12)       # mN
B_SEQ = const(18)      # header of the last decoded SETPOINT6
B_MODE = const(19)
B_FLAGS = const(20)
B_SDIR = const(21)     # 6: soft direction, Q14, checked by the decoder (a unit vector or all zero)
B_KS = const(27)       # 0.1 N/m
B_DS = const(28)       # 0.01 N*s/m
B_N = const(29)

# ---- the board's states and the parts of the tick (PALP_FAULT_INTERNAL's value is
# step << 8 | exception kind; safety.INTERNAL_STEP_NAMES names them); board.py re-exports them
STATE_BOOT = const(0)
STATE_DISARMED = const(1)
STATE_ARMED = const(2)
STATE_FAULT = const(3)
STEP_SENSE = const(1)
STEP_RECEIVE = const(2)
STEP_SETPOINT = const(3)
STEP_SAFETY = const(4)
STEP_CONTROL = const(5)
STEP_VALVES = const(6)
STEP_REPORT = const(7)


def view(arr, at, n):
    """A memoryview of arr[at:at + n] (made once; slicing a memoryview allocates)."""
    return memoryview(arr)[at:at + n]
