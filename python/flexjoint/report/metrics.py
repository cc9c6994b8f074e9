"""Metrics of a run, each defined once here (the report quotes DEFINITIONS).

All functions take plain arrays; rows at and after a stop (divergence) must
be excluded by the caller (`valid`), so no metric ever sees NaN.
"""
from __future__ import annotations

import functools
import math

import numpy as np

DEFINITIONS = {
    "max_abs_position_error": "max over the run of abs(q1 - y_ref) [rad]",
    "max_abs_position_error_second_half": "max of abs(q1 - y_ref) over the second half of the run [rad]",
    "max_abs_velocity_error": "max over the run of abs(q1' - y_ref') [rad/s]",
    "settling_time_position_0.01": "time after which abs(q1 - y_ref) stays <= 0.01 rad [s] "
                                   "(null if it never does, or the run stopped)",
    "max_abs_u": "max over the run of abs(u) [N m]",
    "max_abs_u_5_10": "max of abs(u) over 5 <= t <= 10 s (the paper's 'steady input') [N m]",
    "control_energy": "integral of u^2 dt over the run (trapezoidal) [N^2 m^2 s]",
    "u_chatter_rms": "RMS over t >= 1 s (full windows) of u minus its 20 ms centred moving average, the "
                     "high-frequency part of the input [N m]",
    "diverged_at": "time at which the state left divergence_bound or turned non-finite [s] (null if never)",
    "observer_settling_time_1pct": "time after which every abs(z_i - z_hat_i) stays within 1 % of its own peak "
                                   "[s]",
    "observer_max_abs_error": "max over the run of abs(z_i - z_hat_i), per component",
    "observer_max_abs_error_after_1s": "max over t >= 1 s of abs(z_i - z_hat_i), per component",
    "state_estimate_settling_time_5pct": "ADSC: time after which every abs(z_i - z_hat_i) (estimated parameters) "
                                         "stays within 5 % of the range of z_i [s]",
    "theta_error_final": "ADSC: abs(theta_hat_i(end) - theta_i)/abs(theta_i), per component",
    "theta_settling_time_10pct": "ADSC: time after which every theta_hat_i stays within 10 % of theta_i [s]",
    "max_abs_error_after_2_5s": "max of abs(q1 - y_ref) over t >= 2.5 s [rad]",
    "rms_error_10_20": "RMS of q1 - y_ref over 10 <= t <= 20 s [rad]",
    "steady_input_peak_10_20": "max of abs(u) over 10 <= t <= 20 s [N m]",
    "saturated_fraction": "fraction of samples whose u was clamped to the torque limit",
    "last_saturated_at": "time of the last clamped sample [s]",
    "projection_active_fraction": "fraction of samples at which the projection clamped theta_hat",
    "recovered_at": "payload change: time after which abs(q1 - y_ref) stays <= 0.01 rad again [s]",
    "u_hf_rms": "RMS over a window (default 10 <= t <= 19.5 s) of u minus its zero-phase low-pass (a 2nd-order "
                "Butterworth at 20 rad/s applied forward and backward), the input's noise band [N m]",
    "rms_error_window": "RMS of q1 - y_ref over a window [t0, t1] [rad]",
    "max_abs_error_after": "max of abs(q1 - y_ref) for t >= t0 [rad]",
    "settling_time_after": "time after which abs(q1 - y_ref) stays <= tol, looking at t >= t0 only [s] (null if "
                           "the last sample is outside)",
    "theta_error_at_end": "ADSC: abs(theta_hat_i(end) - theta_i)/abs(theta_i), the largest component or one "
                          "component i (theta of the plant at the end of the run)",
    "saturated_fraction_after": "fraction of samples with t >= t0 whose u was clamped to the torque limit",
    "final_abs_error": "abs(q1 - y_ref) at the last sample [rad]",
}


def settling_time(t: np.ndarray, err: np.ndarray, tol: float) -> float | None:
    """First time after which abs(err) <= tol for the rest of the signal;
    t[0] if always inside; None if the last sample is outside (or no samples)."""
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    if e.size == 0 or e[-1] > tol:
        return None
    outside = np.nonzero(e > tol)[0]
    if outside.size == 0:
        return float(t[0])
    return float(t[outside[-1] + 1])


def settling_time_all(t: np.ndarray, errs: np.ndarray, tols) -> float | None:
    """settling_time for several columns (each with its tolerance); the latest."""
    times = [settling_time(t, errs[:, j], tol) for j, tol in enumerate(tols)]
    if any(s is None for s in times):
        return None
    return max(times)


def _window(t: np.ndarray, t0: float, t1: float = math.inf) -> slice:
    """The samples with t0 <= t <= t1 (1e-12 tolerance) of an increasing time vector, as a slice: two
    binary searches instead of a boolean mask over the whole run (sweeps compute this per run)."""
    return slice(int(np.searchsorted(t, t0 - 1e-12, "left")), int(np.searchsorted(t, t1 + 1e-12, "right")))


def window_max_abs(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> float | None:
    """max abs(x) over t0 <= t <= t1 (t increasing); None if the window is empty."""
    w = x[_window(np.asarray(t, dtype=float), t0, t1)]
    if not len(w):
        return None
    return float(np.abs(w).max())


def control_energy(t: np.ndarray, u: np.ndarray) -> float:
    """Trapezoidal integral of u^2 over t."""
    if len(t) < 2:
        return 0.0
    u2 = np.asarray(u, dtype=float) ** 2
    return float(np.sum(0.5 * (u2[1:] + u2[:-1]) * np.diff(t)))


def moving_average(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over 2 (n // 2) + 1 samples (edges: the shorter window)."""
    half = max(0, int(n) // 2)
    c = np.cumsum(np.concatenate([[0.0], x]))
    idx = np.arange(len(x))
    lo = np.clip(idx - half, 0, len(x))
    hi = np.clip(idx + half + 1, 0, len(x))
    return (c[hi] - c[lo]) / (hi - lo)


def chatter_rms(t: np.ndarray, u: np.ndarray, window: float = 0.02, t_from: float = 1.0) -> float | None:
    """RMS of u minus its moving average over `window` seconds, for t >= t_from."""
    if len(t) < 3:
        return None
    dt = float(t[1] - t[0])
    hf = u - moving_average(u, int(round(window / dt)))
    m = (t >= t_from) & (t <= t[-1] - 0.5 * window)  # full windows only
    if not m.any():
        return None
    return float(np.sqrt(np.mean(hf[m] ** 2)))


def u_hf_rms(t: np.ndarray, u: np.ndarray, t0: float = 10.0, t1: float = 19.5, wc: float = 20.0) -> float | None:
    """RMS over [t0, t1] of u minus its zero-phase low-pass: a 2nd-order Butterworth at wc [rad/s], run
    forward and backward over the whole signal (scipy.signal.sosfiltfilt), so the slow part of u (what
    tracking needs) is removed without delay and what remains is the noise band the controller adds."""
    from scipy import signal

    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    if len(t) < 16 or not np.all(np.isfinite(u)):
        return None
    dt = float(t[1] - t[0])
    fc = wc / (2.0 * math.pi)
    if fc >= 0.5 / dt:
        return None
    sos = _butter_sos(fc, 1.0 / dt).copy()  # (sosfiltfilt wants a writable array)
    hf = u - signal.sosfiltfilt(sos, u)
    w = hf[_window(t, t0, t1)]
    if not len(w):
        return None
    return float(np.sqrt(np.mean(w ** 2)))


@functools.lru_cache(maxsize=64)
def _butter_sos(fc: float, fs: float) -> np.ndarray:
    """The 2nd-order Butterworth low-pass of u_hf_rms (designed once per (fc, fs): sweeps call it per run)."""
    from scipy import signal

    sos = signal.butter(2, fc, btype="low", fs=fs, output="sos")
    return sos


def rms_error_window(t: np.ndarray, e: np.ndarray, t0: float, t1: float) -> float | None:
    """RMS of e over t0 <= t <= t1, t increasing (None if the window is empty)."""
    w = np.asarray(e, dtype=float)[_window(np.asarray(t, dtype=float), t0, t1)]
    if not len(w):
        return None
    return float(np.sqrt(np.mean(w ** 2)))


def max_abs_error_after(t: np.ndarray, e: np.ndarray, t0: float) -> float | None:
    """max abs(e) for t >= t0, t increasing (None if no sample is that late)."""
    w = np.asarray(e, dtype=float)[_window(np.asarray(t, dtype=float), t0)]
    if not len(w):
        return None
    return float(np.abs(w).max())


def practical_metrics(run, t_track: float = 2.5, recover_from: float | None = None) -> dict:
    """Metrics of the recommended-configuration targets (issue 4)."""
    n = int(run["n_valid"])
    t, e, u = run["t"][:n], run["x"][:n, 0] - run["y_ref"][:n], run["u"][:n]
    stopped = n < len(run["t"])
    flags = run["flags"][:n]
    late = t >= t_track
    window = (t >= 10.0) & (t <= 20.0)
    m = {
        "max_abs_error_after_2_5s": float(np.abs(e[late]).max()) if late.any() and not stopped else None,
        "rms_error_10_20": float(np.sqrt(np.mean(e[window] ** 2))) if window.any() and not stopped else None,
        "max_abs_u": float(np.abs(u).max()) if n else None,
        "steady_input_peak_10_20": float(np.abs(u[window]).max()) if window.any() else None,
        "u_chatter_rms": chatter_rms(t, u),
        "saturated_fraction": float(np.mean((flags & 1) != 0)) if n else None,
        "saturated_fraction_after_1s": float(np.mean((flags[t >= 1.0] & 1) != 0)) if (t >= 1.0).any() else None,
        "last_saturated_at": float(t[np.nonzero(flags & 1)[0][-1]]) if np.any(flags & 1) else None,
        "projection_active_fraction": float(np.mean((flags & 2) != 0)) if n else None,
        "nonfinite_u": int(np.sum(~np.isfinite(u))),
        "diverged_at": float(run["diverged_at"]) if stopped else None,
    }
    if recover_from is not None and not stopped:
        after = t >= recover_from
        s = settling_time(t[after], e[after], 0.01)
        m["recovered_at"] = s
    return m


def _none_if_nan(v):
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def scenario_metrics(run, theta_true=None, z_true=None) -> dict:
    """Every metric that applies to one run (see DEFINITIONS). `z_true`:
    the true canonical state (N, 4) for the observer metrics."""
    n = int(run["n_valid"])
    t = run["t"][:n]
    x = run["x"][:n]
    u = run["u"][:n]
    yd = run["y_ref"][:n]
    # y_ref' from the configured reference (exact, not differentiated numerically)
    import json
    cfg = json.loads(str(run["config"]))
    ref = cfg["reference"]
    yd_dot = np.zeros_like(t)
    for a, w, p in zip(ref["amplitudes"], ref["frequencies"], ref["phases"]):
        yd_dot += a * w * np.cos(w * t + p)
    e = x[:, 0] - yd
    stopped = not math.isnan(float(run["diverged_at"]))
    m = {
        "max_abs_position_error": float(np.abs(e).max()) if n else None,
        "max_abs_position_error_second_half": (None if stopped or not n else
                                               float(np.abs(e[t >= 0.5 * t[-1]]).max())),
        "max_abs_velocity_error": float(np.abs(x[:, 1] - yd_dot).max()) if n else None,
        "settling_time_position_0.01": None if stopped else settling_time(t, e, 0.01),
        "max_abs_u": float(np.abs(u).max()) if n else None,
        "max_abs_u_5_10": window_max_abs(t, u, 5.0, 10.0),
        "control_energy": control_energy(t, u),
        "u_chatter_rms": chatter_rms(t, u),
        "diverged_at": float(run["diverged_at"]) if stopped else None,
    }
    kind = cfg["controller"]["kind"]
    if z_true is not None and kind in ("open-loop", "adsc"):
        zt = z_true[:n]
        zerr = zt - run["z_hat"][:n]
        if kind == "open-loop":
            peak = np.abs(zerr).max(axis=0)
            m["observer_settling_time_1pct"] = None if stopped else settling_time_all(t, zerr, 0.01 * peak)
            m["observer_max_abs_error"] = np.abs(zerr).max(axis=0).tolist()
            late = t >= 1.0
            m["observer_max_abs_error_after_1s"] = np.abs(zerr[late]).max(axis=0).tolist() if late.any() else None
        else:
            span = zt.max(axis=0) - zt.min(axis=0)
            m["state_estimate_settling_time_5pct"] = None if stopped else settling_time_all(t, zerr, 0.05 * span)
    if theta_true is not None and kind == "adsc" and n:
        th = run["theta_hat"][:n]
        theta_true = np.asarray(theta_true, dtype=float)
        m["theta_error_final"] = (np.abs(th[-1] - theta_true) / np.abs(theta_true)).tolist()
        rel = (th - theta_true) / np.abs(theta_true)
        m["theta_settling_time_10pct"] = None if stopped else settling_time_all(t, rel, [0.1] * 4)
    return {k: _none_if_nan(v) for k, v in m.items()}


def settling_time_after(t: np.ndarray, e: np.ndarray, tol: float, t0: float = 0.0) -> float | None:
    """settling_time of e restricted to t >= t0 (None if no sample is that late or it never settles)."""
    t = np.asarray(t, dtype=float)
    w = _window(t, t0)
    if w.start >= w.stop:
        return None
    return settling_time(t[w], np.asarray(e, dtype=float)[w], tol)


def theta_of_params(I: float, J: float, K: float, Mgl: float) -> np.ndarray:
    """theta = [a1, a2, a3, 1]/b0 = [I + J, Mgl J / K, Mgl, I J / K] (the ADSC's unknowns)."""
    return np.array([I + J, Mgl * J / K, Mgl, I * J / K])


def theta_error_at_end(theta_hat_end: np.ndarray, theta_true: np.ndarray, component: int | None = None) -> float:
    """Relative error abs(theta_hat_i - theta_i)/abs(theta_i) at the end: the largest over i, or component i."""
    rel = np.abs(np.asarray(theta_hat_end, dtype=float) - theta_true) / np.abs(theta_true)
    return float(rel.max() if component is None else rel[int(component)])


def saturated_fraction_after(t: np.ndarray, flags: np.ndarray, t0: float = 0.0) -> float | None:
    """Fraction of the samples with t >= t0 whose u was clamped (flag bit 1)."""
    w = np.asarray(flags)[_window(np.asarray(t, dtype=float), t0)]
    if not len(w):
        return None
    return float(np.mean((w & 1) != 0))
