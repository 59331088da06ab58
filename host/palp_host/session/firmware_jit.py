"""The firmware's kernels for the CPython sim port, compiled by numba from their own code.

On a board the tick's arithmetic runs as viper machine code (palp_fw/kernels_viper.py). On the
sim port, CPython ran the plain kernels (palp_fw/kernels.py) as bytecode: ~45 µs of every
simulated millisecond, the largest single cost of a lockstep session (docs/PERFORMANCE.md).
Here the very function objects of palp_fw/kernels.py, their code unchanged, are compiled by
numba with their module's constants frozen in and their calls to each other bound to the
compiled twins. Nothing is rewritten, so there is no third copy of the maths to keep in step.

Why the results are the plain kernels' bit for bit: the kernels use only integer arithmetic on
``array('i')`` and ``bytearray`` buffers, which numba reads through the buffer protocol. numba
widens every integer operation to 64 bits and keeps Python's floor division, modulo and
arithmetic right shift, and the kernels keep every intermediate below 2**30 (their comments
give each bound), so no value ever differs from CPython's exact integers. A store out of a
buffer's range, which CPython would refuse with OverflowError, would wrap here as it does in
viper; the bounds say it never happens. An index past a buffer's end raises IndexError, as in
CPython (numba's bounds check, which cost nothing measurable here), so the board's catch-all
around the tick still sees the bug instead of memory being overwritten.
``tests/firmware/test_fw_firmware_jit.py`` runs the
MicroPython twin check (fw_mp_twins.py: thousands of ticks through every mode, fault and
frame kind, every word and every byte sent compared) with these kernels against the plain ones.

``PALP_FW_KERNEL=python`` keeps the plain kernels (the benchmarks' baseline); without numba they
are used too. It lives in the host, beside the simulated board it serves (session/simboard.py),
not in firmware/: the firmware imports nothing outside itself, and MicroPython never sees this.
"""
from __future__ import annotations

import types

from palp_common.compiled import load_compiled

_compiled = None


def compile_kernels(source=None):
    """A module of ``source``'s (default palp_fw.kernels) functions compiled by numba, beside its
    constants and classes unchanged; ``NAME`` is "numba". Functions compile on first call (or load
    from numba's cache)."""
    import numba

    if source is None:
        from palp_fw import kernels as source
    mod = types.ModuleType("palp_fw.kernels_numba", "palp_fw.kernels compiled by numba (sim port)")
    space = dict(vars(source))
    funcs = {name: f for name, f in space.items()
             if isinstance(f, types.FunctionType) and f.__module__ == source.__name__}
    for name, f in funcs.items():
        # the same code object over a namespace where the sibling kernels are the compiled ones
        twin = types.FunctionType(f.__code__, space, name, f.__defaults__, f.__closure__)
        twin.__qualname__, twin.__doc__, twin.__module__ = f.__qualname__, f.__doc__, source.__name__
        space[name] = numba.njit(cache=True, boundscheck=True)(twin)
    space["NAME"] = "numba"
    space["__name__"] = mod.__name__
    vars(mod).update(space)
    return mod


def get():
    """The compiled kernels for the sim port, or None (numba missing, or ``PALP_FW_KERNEL=python``)."""
    return load_compiled("PALP_FW_KERNEL", _cached)


def _cached():
    global _compiled
    if _compiled is None:
        _compiled = compile_kernels()
    return _compiled
