"""The render modes the experiments compare, as the ``[control]`` table of a scenario.

``paper`` is seed 1's Eq. 5 G_r (A = 38, B = 410, C = 1400), the host's default. ``fast`` is the
scheduled second-order model of docs/RENDERING.md with its feed-forward terms. The numbers of
the fast preset come from the Z-width experiment (``zwidth``): the lightest virtual mass whose
whole stiffness range held without a sustained oscillation on both rigs. ``board`` is the
board-side impedance (control/board.py): the board's servo renders the stiffness along one soft
link direction; its damping ζ and mass and the cap on k_soft come from the Z-width too.
"""
from __future__ import annotations

import numpy as np

MODES = ("paper", "fast", "board")

FAST_OMEGA_MAX_RAD_S = 80.0
FAST_MASS_KG = 0.3
FAST_ZETA = 1.0
FAST_K_INV_TIME_CONSTANT_S = 0.005
BOARD_ZETA = 0.3
BOARD_MASS_KG = 0.3
BOARD_FRICTION_COMP = 0.7
BOARD_K_SOFT_MAX_N_MM = 0.6
BOARD_K_INV_TIME_CONSTANT_S = 0.005
BOARD_DIRECTION_TIME_CONSTANT_S = 0.1
BOARD_SENSORLESS_DIRECTION_TIME_CONSTANT_S = 0.25
BOARD_CROSS_TIME_CONSTANT_S = 0.1
MODEL_MASS_KG = 0.13
"""Seed 2's breast model, which rides above the F/T sensor: the F/T reading carries its inertia."""


def _table(mode: str, **keys) -> str:
    """A ``[control]`` table: render_mode, then the keys in order (numbers as Python prints them)."""
    return f"[control]\nrender_mode = \"{mode}\"\n" + "".join(f"{k} = {v}\n" for k, v in keys.items())


def control_table(mode: str, ft_model_mass_kg: float = 0.0, zeta: float = FAST_ZETA,
                  mass_kg: float = FAST_MASS_KG) -> str:
    """The scenario's ``[control]`` table for ``mode``; ``ft_model_mass_kg`` is the mass above an
    F/T sensor (its inertia is compensated in the fast mode)."""
    if mode == "paper":
        return _table("paper")
    if mode == "board":
        return board_table()
    if mode != "fast":
        raise ValueError(f"render mode {mode!r} is not one of {', '.join(MODES)}")
    return _table("fast", render_omega_rad_s=FAST_OMEGA_MAX_RAD_S, render_mass_kg=mass_kg, render_zeta=zeta,
                  k_inv_time_constant_s=FAST_K_INV_TIME_CONSTANT_S, inertia_comp_kg=ft_model_mass_kg)


def board_table(zeta: float = BOARD_ZETA, mass_kg: float = BOARD_MASS_KG,
                k_soft_max_n_mm: float = BOARD_K_SOFT_MAX_N_MM, friction_comp: float = BOARD_FRICTION_COMP) -> str:
    """The board mode's ``[control]`` table: the damping along the soft direction b = 2ζ√(K m),
    the cap on the link-space k_soft and the friction compensation (the F/T rig's model inertia
    is not compensated: the finger feels the moving mass in an impedance display)."""
    return _table("board", board_zeta=zeta, board_mass_kg=mass_kg, board_k_soft_max_n_mm=k_soft_max_n_mm,
                  k_inv_time_constant_s=BOARD_K_INV_TIME_CONSTANT_S, board_friction_comp=friction_comp,
                  board_direction_time_constant_s=BOARD_DIRECTION_TIME_CONSTANT_S,
                  board_sensorless_direction_time_constant_s=BOARD_SENSORLESS_DIRECTION_TIME_CONSTANT_S,
                  board_cross_time_constant_s=BOARD_CROSS_TIME_CONSTANT_S)


MODE_COLOURS = {"paper": "C0", "fast": "C3", "board": "C2"}


def uniform_press(top_mm, k_n_per_mm: float, force_n: float, ramp_s: float, hold_s: float) -> str:
    """The tables of a press along the normal at ``top_mm`` into uniform tissue of stiffness k,
    with K_x = K_y = K_z (the ``[contact]``, ``[tissue]``, ``[stiffness]`` and ``[finger]`` of a
    scenario): seed 2 Fig. 11's set-up, also the Z-width's."""
    t = top_mm
    return f"""
[contact]
on_threshold_n = 0.1
off_threshold_n = 0.05
[tissue]
background_n_per_mm = {k_n_per_mm}
[stiffness]
mode = "eq16"
ratio_xyz = [1.0, 1.0, 1.0]
[finger]
start_mm = [{t[0]}, {t[1]}, {t[2] + 8.0}]
[[finger.script]]
kind = "press"
point_mm = [{t[0]}, {t[1]}]
force_n = {force_n}
ramp_s = {ramp_s}
hold_s = {hold_s}
release_s = 0.3
standoff_mm = 3.0
"""


def true_home_mm(s, log) -> np.ndarray:
    """Where the platform of the log's rig unit truly rests unloaded (x, y, z mm): the scenario's
    H_d plus the unit's forward-kinematics bias (``common.true_home``), the home every experiment
    measures the plant's realized stiffness from."""
    from palp_host.analysis.experiments import common

    return common.true_home(s, common.read_scenario(log).pipeline.control.home_mm_rad)["home_mm"]


def truth_stiffness(true_force_n: np.ndarray, true_h: np.ndarray, home_mm: np.ndarray | None = None,
                    eps_mm: float = 0.05) -> np.ndarray:
    """The plant's realized stiffness |f| / |Δ| (N/mm) per sample: the finger's true force over the
    platform's true displacement from ``home_mm`` (``true_home_mm``; the origin when None); NaN
    where |Δ| < eps_mm."""
    h0 = np.zeros(3) if home_mm is None else np.asarray(home_mm, float)[:3]
    d = np.linalg.norm(np.asarray(true_h, float)[:, :3] - h0, axis=1)
    f = np.linalg.norm(np.asarray(true_force_n, float), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(d >= eps_mm, f / d, np.nan)
