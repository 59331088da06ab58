"""Pure metric functions of the experiments, on arrays (s, mm, rad, N, N/mm). No I/O.

Each takes the signals an experiment pulls out of its log and returns plain numbers, so the
tests can check them on synthetic data with known answers.
"""
from __future__ import annotations

import math

import numpy as np


def reference_model_step(t_s: np.ndarray, t_step_s: float, y0: float, y1: float,
                         a: float = 38.0, b: float = 410.0, c: float = 1400.0) -> np.ndarray:
    """Step response of G_r = C/(s³ + A s² + B s + C) (seed 1, Eq. 5) from y0 to y1 at t_step_s.

    Integrated exactly per sample interval (zero-order hold on the step input, which is exact for
    a step), independently of the host's ReferenceModel."""
    t = np.asarray(t_s, dtype=float)
    M = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-c, -b, -a]])
    # x = [y, y', y''] relative to y0; input u = (y1 - y0) after the step.
    x = np.zeros(3)
    out = np.empty_like(t)
    prev = t[0] if t.size else 0.0
    for i, ti in enumerate(t):
        if ti > t_step_s:
            x = _advance(M, c, x, ti - max(prev, t_step_s), y1 - y0)
        prev = ti
        out[i] = y0 + x[0]
    return out


def _advance(M: np.ndarray, c: float, x: np.ndarray, dt: float, u: float) -> np.ndarray:
    # x' = M x + [0, 0, c] u; with u constant: x(dt) = e^{M dt} (x - x_ss) + x_ss, x_ss = [u, 0, 0]
    from palp_host.control.refmodel import expm

    xss = np.array([u, 0.0, 0.0])
    return expm(M * dt) @ (x - xss) + xss


def step_metrics(y: np.ndarray, y_model: np.ndarray, y0: float, y1: float) -> dict:
    """Seed 1 Fig. 8: RMS deviation of a measured step response from the model, and overshoot,
    both in % of the step |y1 − y0|."""
    step = abs(y1 - y0)
    if step <= 0:
        raise ValueError("step size must be non-zero")
    y, y_model = np.asarray(y, float), np.asarray(y_model, float)
    ok = np.isfinite(y) & np.isfinite(y_model)
    rms = float(np.sqrt(np.mean((y[ok] - y_model[ok]) ** 2)))
    sign = 1.0 if y1 >= y0 else -1.0
    over = max(0.0, float(np.nanmax(sign * (y[ok] - y1))))
    model_over = max(0.0, float(np.nanmax(sign * (y_model[ok] - y1))))
    return {"rms_pct": 100.0 * rms / step, "overshoot_pct": 100.0 * over / step,
            "model_overshoot_pct": 100.0 * model_over / step}


def error_stats(est: np.ndarray, truth: np.ndarray) -> dict:
    """Max and RMS of the Euclidean error |est − truth| over rows where both are finite."""
    est, truth = np.atleast_2d(np.asarray(est, float)), np.atleast_2d(np.asarray(truth, float))
    ok = np.all(np.isfinite(est), axis=1) & np.all(np.isfinite(truth), axis=1)
    if not ok.any():
        return {"max": math.nan, "rms": math.nan, "mean": math.nan, "n": 0}
    e = np.linalg.norm(est[ok] - truth[ok], axis=1)
    return {"max": float(e.max()), "rms": float(np.sqrt(np.mean(e ** 2))), "mean": float(e.mean()), "n": int(ok.sum())}


def moving_median(x: np.ndarray, n: int) -> np.ndarray:
    """Centred running median over n samples (NaN-aware); n ≤ 1 returns a copy."""
    x = np.asarray(x, float)
    if n <= 1 or x.size == 0:
        return x.copy()
    h = n // 2
    pad = np.concatenate((np.full(h, np.nan), x, np.full(n - 1 - h, np.nan)))
    win = np.lib.stride_tricks.sliding_window_view(pad, n)
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmedian(win, axis=1)


def best_lag(t_s: np.ndarray, realized: np.ndarray, model: np.ndarray, max_lag_s: float = 1.0) -> float:
    """Delay (s, ≥ 0) of ``realized`` behind ``model``: the shift minimising their mean squared
    difference over the samples where both are finite (uniform sampling assumed)."""
    t, r, m = np.asarray(t_s, float), np.asarray(realized, float), np.asarray(model, float)
    if t.size < 3:
        return math.nan
    dt = float(np.median(np.diff(t)))
    best, best_err = math.nan, math.inf
    for k in range(0, int(max_lag_s / dt) + 1):
        a, b = r[k:], m[: m.size - k]
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.sum() < max(10, t.size // 4):
            break
        err = float(np.mean((a[ok] - b[ok]) ** 2))
        if err < best_err:
            best, best_err = k * dt, err
    return best


def relative_error(realized: np.ndarray, model: np.ndarray) -> dict:
    """RMS and mean of (realized − model)/model in %, over samples where both are finite."""
    r, m = np.asarray(realized, float), np.asarray(model, float)
    ok = np.isfinite(r) & np.isfinite(m) & (m > 0)
    if not ok.any():
        return {"rms_pct": math.nan, "mean_pct": math.nan, "n": 0}
    e = (r[ok] - m[ok]) / m[ok]
    return {"rms_pct": 100.0 * float(np.sqrt(np.mean(e ** 2))), "mean_pct": 100.0 * float(e.mean()), "n": int(ok.sum())}


def contrast(high: np.ndarray, low: np.ndarray) -> dict:
    """How clearly two stiffness levels are told apart: the difference of their medians over the
    pooled noise (the mean of their standard deviations). ≥ 2 means visible above the noise."""
    hi, lo = np.asarray(high, float), np.asarray(low, float)
    hi, lo = hi[np.isfinite(hi)], lo[np.isfinite(lo)]
    if hi.size < 2 or lo.size < 2:
        return {"difference": math.nan, "noise": math.nan, "contrast": math.nan}
    diff = float(np.median(hi) - np.median(lo))
    noise = 0.5 * (float(np.std(hi)) + float(np.std(lo)))
    return {"difference": diff, "noise": noise, "contrast": diff / noise if noise > 0 else math.inf}


def sine_fit(t_s: np.ndarray, x: np.ndarray, freq_hz: float) -> dict:
    """Least-squares x ≈ m + a sin(ωt) + b cos(ωt): mean, amplitude and phase (rad) at freq_hz."""
    t, x = np.asarray(t_s, float), np.asarray(x, float)
    ok = np.isfinite(t) & np.isfinite(x)
    w = 2.0 * math.pi * freq_hz
    A = np.column_stack((np.ones(ok.sum()), np.sin(w * t[ok]), np.cos(w * t[ok])))
    (m, a, b), *_ = np.linalg.lstsq(A, x[ok], rcond=None)
    return {"mean": float(m), "amplitude": float(math.hypot(a, b)), "phase_rad": float(math.atan2(b, a))}


def wrap_phase(p: float) -> float:
    """Phase in (−π, π]."""
    return float((p + math.pi) % (2.0 * math.pi) - math.pi)


def minus_3db_frequency(freqs_hz, gains) -> float:
    """First frequency where the gain falls below 1/√2 (log-linear interpolation between the
    measured points); NaN when it never does within the range, and NaN when a gain up to the
    crossing is NaN (a failed fit): the search cannot pass over a point it did not measure
    (``gains_measured`` tells the two NaNs apart)."""
    f, g = np.asarray(freqs_hz, float), np.asarray(gains, float)
    order = np.argsort(f)
    f, g = f[order], g[order]
    lim = 1.0 / math.sqrt(2.0)
    for i in range(len(f)):
        if not math.isfinite(g[i]):
            return math.nan
        if g[i] < lim:
            if i == 0:
                return float(f[0])
            lf0, lf1 = math.log(f[i - 1]), math.log(f[i])
            frac = (g[i - 1] - lim) / (g[i - 1] - g[i])
            return float(math.exp(lf0 + frac * (lf1 - lf0)))
    return math.nan


def gains_measured(gains) -> bool:
    """Every gain is a number (no failed fit): only then does a NaN −3 dB frequency mean that
    the gain never fell below 1/√2."""
    return bool(np.all(np.isfinite(np.asarray(gains, float)))) and len(gains) > 0


def steady_value(x: np.ndarray) -> dict:
    """Median and standard deviation of the finite samples of a steady signal."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"median": math.nan, "std": math.nan, "n": 0}
    return {"median": float(np.median(x)), "std": float(np.std(x)), "n": int(x.size)}


def told_apart(levels: list[dict], sigmas: float = 2.0) -> bool:
    """Stiffness levels (each ``steady_value``) are told apart when consecutive medians differ by
    more than ``sigmas`` × the larger of their standard deviations, in the right order."""
    for lo, hi in zip(levels, levels[1:], strict=False):
        if not (hi["median"] - lo["median"] > sigmas * max(lo["std"], hi["std"])):
            return False
    return True


def peak_over(x_mm: np.ndarray, k: np.ndarray, centre_mm: float, half_width_mm: float) -> dict:
    """Peak of k within ±half_width_mm of centre_mm along x, and where it is (x − centre)."""
    x, k = np.asarray(x_mm, float), np.asarray(k, float)
    ok = np.isfinite(x) & np.isfinite(k) & (np.abs(x - centre_mm) <= half_width_mm)
    if not ok.any():
        return {"peak": math.nan, "position_error_mm": math.nan}
    i = int(np.argmax(np.where(ok, k, -np.inf)))
    return {"peak": float(k[i]), "position_error_mm": float(x[i] - centre_mm)}


def segments(mask: np.ndarray, min_len: int = 1) -> list[tuple[int, int]]:
    """[start, stop) index ranges where ``mask`` is True, at least ``min_len`` long."""
    m = np.asarray(mask, bool).astype(np.int8)
    d = np.diff(np.concatenate(([0], m, [0])))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=False) if b - a >= min_len]


def gr_frequency_response(freq_hz: float, a: float = 38.0, b: float = 410.0, c: float = 1400.0) -> dict:
    """Gain and phase (deg) of G_r = C/(s³ + A s² + B s + C) (seed 1, Eq. 5) at freq_hz."""
    s = 2j * math.pi * freq_hz
    g = c / (s ** 3 + a * s ** 2 + b * s + c)
    return {"gain": abs(g), "phase_deg": math.degrees(math.atan2(g.imag, g.real))}


def error_percentile(errors: np.ndarray, pct: float) -> dict:
    """The ``pct``-th percentile (and the max, mean and count) of the finite samples of an error
    signal: a maximum over samples that one outlier cannot set alone, stated as a percentile."""
    e = np.asarray(errors, float)
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"percentile": float(pct), "value": math.nan, "max": math.nan, "mean": math.nan, "n": 0}
    return {"percentile": float(pct), "value": float(np.percentile(e, pct)), "max": float(e.max()),
            "mean": float(e.mean()), "n": int(e.size)}


def relative_rms_pct(est: np.ndarray, truth: np.ndarray) -> dict:
    """RMS of |est − truth| in % of the mean |truth| (rows where both are finite): a force
    error as a fraction of the push."""
    est, truth = np.atleast_2d(np.asarray(est, float)), np.atleast_2d(np.asarray(truth, float))
    ok = np.all(np.isfinite(est), axis=1) & np.all(np.isfinite(truth), axis=1)
    if not ok.any():
        return {"rms_pct": math.nan, "mean_truth": math.nan, "n": 0}
    e = np.linalg.norm(est[ok] - truth[ok], axis=1)
    mean_truth = float(np.linalg.norm(truth[ok], axis=1).mean())
    rms = float(np.sqrt(np.mean(e ** 2)))
    return {"rms_pct": 100.0 * rms / mean_truth if mean_truth > 0 else math.nan, "mean_truth": mean_truth,
            "n": int(ok.sum())}


def band_rms(x: np.ndarray, dt_s: float, lo_hz: float, hi_hz: float) -> np.ndarray:
    """RMS of each column of ``x`` (uniformly sampled every ``dt_s``) within [lo_hz, hi_hz), by an
    FFT mask after removing the mean: a vibration's size apart from the motion the script asks
    for. NaN for fewer than 32 finite rows."""
    x = np.asarray(x, float)
    x = x.reshape(len(x), -1)
    ok = np.all(np.isfinite(x), axis=1)
    if ok.sum() < 32:
        return np.full(x.shape[1], math.nan)
    x = x[ok] - x[ok].mean(axis=0)
    X = np.fft.rfft(x, axis=0)
    f = np.fft.rfftfreq(len(x), dt_s)
    X[(f < lo_hz) | (f >= hi_hz)] = 0.0
    return np.sqrt(np.mean(np.fft.irfft(X, n=len(x), axis=0) ** 2, axis=0))
