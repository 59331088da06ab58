"""Each experiment's verdicts and key numbers, pinned (quick mode), so that a change that moves a
result fails here rather than silently in docs/RESULTS.md.

The runs are the experiments' own quick variants, end to end (firmware on its sim port, the plant's
default non-nominal rig unit, the host, the log); each runs once per test session, ~5-170 s, ~6 min
in all on a shared 2-core machine. The sensorless ones run calibrated (the simulated unit is identified once per plant
configuration and cached, ~70 s each the first time; see palp_host.session.calibrate) and
uncalibrated. The
numbers are deterministic for a given code state (seeded noise, a seeded unit); the tolerances
allow for other platforms' libm and numba, not for a change of behaviour. When a change is meant
to move a result (a calibration, a better observer), update the pin here with the new number, and
regenerate docs/RESULTS.md.
"""
from __future__ import annotations

import pytest

from palp_host.analysis.experiments import run_experiment

# experiment -> {row metric: met}, for every row that has a target
VERDICTS = {
    "seed1-fig8": {"x step: RMS deviation from G_r": True, "ψ step: RMS deviation from G_r": True},
    "seed1-fig9": {"point error at ≥ 1 N, RMS": True},
    "seed1-fig11": {"sensorless, paper: peak realized stiffness (51 ms median)": False,
                    "sensorless, paper: lag of realized behind model": False,
                    "sensorless, fast: peak realized stiffness (51 ms median)": False,
                    "sensorless, fast: lag of realized behind model": True,
                    "sensorless, board: peak realized stiffness (51 ms median)": True,
                    "sensorless, board: lag of realized behind model": True,
                    "ft, paper: peak realized stiffness (51 ms median)": False,
                    "ft, paper: lag of realized behind model": False,
                    "ft, fast: peak realized stiffness (51 ms median)": False,
                    "ft, fast: lag of realized behind model": False,
                    "ft, board: peak realized stiffness (51 ms median)": True,
                    "ft, board: lag of realized behind model": True},
    "seed1-fig12": {"paper: contrast = difference / noise (plant truth)": False,
                    "fast: contrast = difference / noise (plant truth)": True,
                    "board: contrast = difference / noise (plant truth)": True},
    "seed2-fig7": {"F/T: lattice max (p99 of samples ≥ 1 N)": False,
                   "sensorless: lattice max (p99 of samples ≥ 1 N)": False,
                   "sensorless: force error while pushing, RMS % of the push": True},
    "seed2-fig10": {"realized at K_d = 0.01 N/mm (plant truth)": True,
                    "0.01 N/mm steps told apart (Δ > 2σ, plant truth)": True},
    # the rendering experiments, each mode on each sensing (issue 16): the board mode's
    # soft direction is what meets the stiffness-tracking targets
    "seed2-fig11": {"ft, paper: amplitude error at 0.5 Hz": False, "ft, paper: −3 dB frequency": False,
                    "ft, fast: amplitude error at 0.5 Hz": False, "ft, fast: −3 dB frequency": False,
                    "ft, board: amplitude error at 0.5 Hz": True, "ft, board: −3 dB frequency": True,
                    "sensorless, paper: amplitude error at 0.5 Hz": False,
                    "sensorless, paper: −3 dB frequency": False,
                    "sensorless, fast: amplitude error at 0.5 Hz": True,
                    "sensorless, fast: −3 dB frequency": False,
                    "sensorless, board: amplitude error at 0.5 Hz": True,
                    "sensorless, board: −3 dB frequency": True},
    "lump5": {"ft, paper: peak (worst pass)": False,
              "ft, paper: contrast = (peak − background) / noise": True,
              "ft, fast: peak (worst pass)": False,
              "ft, fast: contrast = (peak − background) / noise": True,
              "ft, board: peak (worst pass)": True,
              "ft, board: contrast = (peak − background) / noise": True,
              "sensorless, paper: peak (worst pass)": False,
              "sensorless, paper: contrast = (peak − background) / noise": True,
              "sensorless, fast: peak (worst pass)": False,
              "sensorless, fast: contrast = (peak − background) / noise": True,
              "sensorless, board: peak (worst pass)": True,
              "sensorless, board: contrast = (peak − background) / noise": True},
}

# experiment -> {row metric: (value, absolute tolerance)}; "uncalibrated: ..." rows are the same
# unit with [calibration] mode = "none"
NUMBERS = {
    "seed1-fig8": {"x step: RMS deviation from G_r": (1.28, 0.3),
                   "ψ step: RMS deviation from G_r": (4.69, 0.5)},
    "seed1-fig9": {"point error at ≥ 1 N, RMS": (0.75, 0.2),
                   "force error, RMS": (0.045, 0.012),
                   "uncalibrated: point error at ≥ 1 N, RMS": (2.52, 1.0)},
    # the board's stiffness along the push (control/board.py, stiffness_along_push): 0.89 before it
    "seed1-fig11": {"sensorless, board: peak realized stiffness (51 ms median)": (0.986, 0.03),
                    "ft, board: peak realized stiffness (51 ms median)": (0.986, 0.03),
                    "ft, board: cosine of Δ to R̂, median": (0.956, 0.01)},
    "seed1-fig12": {"paper: contrast = difference / noise (plant truth)": (-0.01, 0.5),
                    "paper: contrast, host's |f|/|Δ|": (0.08, 0.5),
                    "paper: contact point error, RMS": (1.78, 0.5),
                    "paper, uncalibrated: contrast (plant truth)": (-0.24, 0.5),
                    "fast: contrast = difference / noise (plant truth)": (2.95, 0.7),
                    "board: contrast = difference / noise (plant truth)": (6.16, 1.5),
                    "board: contact point error, RMS": (0.75, 0.3)},
    # quick Fig. 7: the hop between its three far-apart points drags the finger ~19 mm across the
    # model at >= 1 N (~76 mm/s), and the contact line's 20 ms filter lags that moving point
    "seed2-fig7": {"F/T: lattice max (p99 of samples ≥ 1 N)": (3.02, 0.5),
                   "F/T: max of per-point medians": (0.46, 0.15),
                   "sensorless: lattice max (p99 of samples ≥ 1 N)": (3.77, 0.6),
                   "sensorless: max of per-point medians": (0.46, 0.2),
                   "sensorless: force error while pushing, RMS % of the push": (3.94, 0.4),
                   "sensorless uncalibrated: lattice max (p99 of samples ≥ 1 N)": (5.77, 2.5),
                   "sensorless uncalibrated: force error while pushing, RMS % of the push": (17.0, 4.0)},
    "seed2-fig10": {"realized at K_d = 0.01 N/mm (plant truth)": (0.00973, 0.001),
                    "host's |f|/|Δ| at K_d = 0.01 N/mm": (0.00998, 0.001),
                    "realized at K_d = 0.02 N/mm (plant truth)": (0.0191, 0.002)},
    "seed2-fig11": {"ft, paper: amplitude error at 0.5 Hz": (26.3, 3.0),
                    "ft, fast: amplitude error at 0.5 Hz": (11.0, 2.0),
                    "ft, board: amplitude error at 0.5 Hz": (4.21, 1.5),
                    "sensorless, fast: amplitude error at 0.5 Hz": (8.53, 2.0),
                    "sensorless, board: amplitude error at 0.5 Hz": (2.56, 1.5)},
    "lump5": {"ft, board: peak (worst pass)": (119.6, 10.0),
              "ft, board: contrast = (peak − background) / noise": (44.9, 10.0),
              "sensorless, fast: peak (worst pass)": (37.9, 6.0),
              "sensorless, board: peak (worst pass)": (94.2, 12.0)},
}

_cache: dict[str, dict] = {}


@pytest.fixture(scope="module")
def quick_result(tmp_path_factory):
    def get(name: str) -> dict:
        if name not in _cache:
            _cache[name] = run_experiment(name, tmp_path_factory.mktemp(name), quick=True)
        return _cache[name]
    return get


def _rows(res: dict) -> dict:
    return {r["metric"]: r for r in res["rows"]}


@pytest.mark.parametrize("name", sorted(VERDICTS))
def test_experiment_verdicts_are_as_pinned(quick_result, name):
    rows = _rows(quick_result(name))
    got = {m: r["met"] for m, r in rows.items() if r["met"] is not None}
    assert got == VERDICTS[name]


@pytest.mark.parametrize("name", sorted(NUMBERS))
def test_experiment_key_numbers_are_as_pinned(quick_result, name):
    rows = _rows(quick_result(name))
    got = {m: rows[m]["palp"] for m in NUMBERS[name]}
    want = {m: pytest.approx(v, abs=tol) for m, (v, tol) in NUMBERS[name].items()}
    assert got == want
