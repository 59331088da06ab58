"""The plant's sub-step hot path (legs, chambers, link forces, rigid body) compiled with numba.

``Plant._substep`` in plain Python floats is the reference: this kernel performs the same float
operations in the same order (no fast-math, so LLVM neither reassociates nor fuses them, and
``**``, ``tanh``, ``exp`` and ``sqrt`` go to the same libm as CPython's), so a run with the
kernel is bit-identical to a run without it (``tests/sim/test_kernel.py`` and
``benchmarks/bench_plant.py`` check this). The finger contact, the finger arm and everything
else stay in Python; only the 6-leg loop and the body integration, ~80 % of a sub-step, move.

State crosses the boundary in one float64 array (layout below, packed from and unpacked into
the plant's Python lists every sub-step, so the lists stay the plant's state for everything
else: truth, energy, faults, tests that kick ``plant.v``).

``PALP_SIM_KERNEL=python`` forces the reference path; without numba installed it is used too.
"""
from __future__ import annotations

import os

# state layout (float64 array S)
C, V, R, W, ACC = 0, 3, 6, 15, 18
P1, P2, SP, PIL, U, V1P, V2P, ELL = 21, 27, 33, 39, 45, 51, 57, 63
COSB, COSP = 69, 70
NSTATE = 71
# constants (float64 array K): Plant._consts in order (servo as 1/0), then mass, I, gravity
NCONSTS = 20
MASS, IX, GX = 20, 21, 24
NK = 27
# per-leg array LEG (6 rows): Plant._legc without its index: joint offset from the centre of mass
# (3), base joint (3), then this unit's cylinder
LA1, LA2, LA1E, LA2E, LFC, LFV, LFS, LKAP, LKC, LKL, LKR = range(6, 17)
NLEG = 17

_compiled = None
_tried = False
truth_fill = None  # the compiled Plant.truth() numbers, set with the kernel


def _mode() -> str:
    m = os.environ.get("PALP_SIM_KERNEL", "auto").strip().lower()
    if m not in ("auto", "numba", "python"):
        raise ValueError(f"PALP_SIM_KERNEL={m!r}: expected auto, numba or python")
    return m


def get():
    """The compiled kernel, or None (numba missing, or ``PALP_SIM_KERNEL=python``)."""
    global _compiled, _tried
    mode = _mode()
    if mode == "python":
        return None
    if not _tried:
        _tried = True
        try:
            import numba  # noqa: F401
        except ImportError:
            if mode == "numba":
                raise
            _compiled = None
        else:
            from . import _kernel_nb

            global truth_fill
            truth_fill = _kernel_nb.truth_fill
            _compiled = _kernel_nb.substep
    return _compiled
