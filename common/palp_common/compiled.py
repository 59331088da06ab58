"""The switch every numba-compiled hot path shares: ``auto`` (compiled where numba is installed),
``numba`` (compiled, or the import error) or ``python`` (the plain reference path), from one
environment variable per path (PALP_HOST_KERNEL, PALP_FW_KERNEL). The plant's PALP_SIM_KERNEL
(tools/palp_sim/kernel.py) reads the same three words with its own code: tools/palp_sim is one of
the inputs docs/RESULTS.md's --check watches, and a refactor there would mark every result stale.
"""
from __future__ import annotations

import os
from typing import Any, Callable

MODES = ("auto", "numba", "python")


def kernel_mode(env: str) -> str:
    """The mode ``env`` asks for ("auto" when unset); a ValueError naming ``env`` otherwise."""
    mode = os.environ.get(env, "auto").strip().lower()
    if mode not in MODES:
        raise ValueError(f"{env}={mode!r}: expected auto, numba or python")
    return mode


def load_compiled(env: str, loader: Callable[[], Any]) -> Any:
    """``loader()``, which imports or builds the compiled code, or None: ``env`` says python, or
    numba (an ImportError from ``loader``) is missing and ``env`` says auto."""
    mode = kernel_mode(env)
    if mode == "python":
        return None
    try:
        return loader()
    except ImportError:
        if mode == "numba":
            raise
        return None
