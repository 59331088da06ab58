# Shims so the same firmware source runs under MicroPython (board, wasm) and CPython (sim port).
#
# `native` is micropython.native where the port has a native emitter (STM32), else a no-op: the
# WebAssembly port and CPython have none, and the plain bytecode is the fallback.

try:
    import micropython

    const = micropython.const
    native = getattr(micropython, "native", None)
    if native is None:
        def native(f):
            return f
    IS_MICROPYTHON = True
except ImportError:  # CPython
    def const(x):
        return x

    def native(f):
        return f

    IS_MICROPYTHON = False

try:
    from time import ticks_add, ticks_diff, ticks_us  # noqa: F401  (MicroPython)
except ImportError:  # CPython: the same wrap-around arithmetic on a 30-bit microsecond clock
    import time as _time

    _TICKS_PERIOD = 1 << 30
    _TICKS_HALF = 1 << 29

    def ticks_us():
        return (_time.perf_counter_ns() // 1000) & (_TICKS_PERIOD - 1)

    def ticks_diff(a, b):
        return ((a - b + _TICKS_HALF) & (_TICKS_PERIOD - 1)) - _TICKS_HALF

    def ticks_add(a, d):
        return (a + d) & (_TICKS_PERIOD - 1)


def clamp(x, lo, hi):
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


def q(value, shift, limit):
    """Float `value` as a fixed-point integer with `shift` fraction bits, clamped to +-limit.

    Called only when parameters change (float maths allocates under MicroPython)."""
    v = int(value * (1 << shift) + (0.5 if value >= 0 else -0.5))
    return clamp(v, -limit, limit)
