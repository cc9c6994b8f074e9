"""Adaptive output-feedback controller (kind aof, issue 9): the C++ against its
NumPy reference, the shipped hardware configuration, bounds, noise, corners."""
import itertools
import math
import subprocess
import sys

import numpy as np
import pytest

import flexjoint
import flexjoint.config
from flexjoint.report.metrics import u_hf_rms
from flexjoint import FlexjointError
from flexjoint.config import load_toml
from verification.sampled import simulate_sampled

RANGES = {"I": [0.65, 1.35], "J": [0.65, 1.35], "K": [26.0, 54.0], "Mgl": [3.25, 6.75]}
NOMINAL = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
THETA_NOM = [2.0, 0.125, 5.0, 0.025]


def _aof(**ctrl):
    c = {"kind": "aof", "torque_limit": 20.0, "parameter_ranges": RANGES, "theta0": THETA_NOM}
    c.update(ctrl)
    return c


def _worst(run, t0):
    e = run.x[:, 0] - run.y_ref
    return float(np.max(np.abs(e[run.t >= t0])))


@pytest.mark.parametrize("case", ["noise_limit", "disturbance_payload", "substeps_500Hz", "stiff_corner",
                                  "outside_box_limit_cycle", "disturbance_rejection", "shipped_gains"])
def test_cpp_matches_numpy_reference(case, monkeypatch):
    # Measurement noise on, quantization off: with 65536 counts/rev a last-bit difference
    # of the two implementations (their matrix exponentials differ in the last bits) that
    # lands q1 on the other side of a count boundary changes y by one count (9.6e-5 rad),
    # which the observer then amplifies; measured: a flip at 2-5 s in 4.5 s runs, 1e-7 .. 4e-3
    # relative afterwards. Without it the two agree to ~2e-9 (u: 1.2e-7 at one sample where the
    # command crosses the torque limit). The quantizer has its own mirror test (test_sampled_mirror).
    # 4.5 s: the identification window (3 s), the blend to the identified gains (1 s), and
    # 0.5 s of those.
    cfg = {"simulation": {"duration": 4.5},
           "plant": {"measurement_noise_std": 1e-4},
           "reference": {"transition_time": 0.3},
           "controller": _aof(theta0=[1.0, 0.0625, 2.5, 0.0125],
                              aof={"identified_bandwidth": 10.0, "identified_observer_bandwidth": 11.5})}
    if case == "disturbance_payload":
        # 5 s: the disturbance delays the information gate (aof.hpp 9.) past the window's end by a
        # few samples, and rho (rise time 0.2 s after the 1 s blend) needs the extra 0.5 s to pass 0.9
        cfg["simulation"]["duration"] = 5.0
        cfg["disturbance"] = {"kind": "sine", "amplitude": 0.5, "frequency": 3.0}
        cfg["plant_change"] = [{"t": 1.5, "Mgl": 7.5}]
        cfg["controller"]["torque_limit"] = 4.0
        cfg["reference"] = {"amplitudes": [1.0, 0.5], "frequencies": [1.0, 2.3], "phases": [0.0, 0.0],
                            "transition_time": 0.0}
    if case == "disturbance_rejection":  # the activity scheduling (aof.hpp 8.): rho rises from 4 s on
        cfg["simulation"]["duration"] = 6.5
        cfg["disturbance"] = {"kind": "sine", "amplitude": 0.5, "frequency": 3.0}
    if case == "shipped_gains":  # hardware.toml's [controller.aof] (dead zone, rejecting patterns), disturbed
        cfg["simulation"]["duration"] = 6.5
        cfg["disturbance"] = {"kind": "sine", "amplitude": 0.5, "frequency": 3.0}
        cfg["controller"]["aof"] = dict(load_toml("hardware")["controller"]["aof"])
        assert cfg["controller"]["aof"]["dead_zone"] > 0.0
    if case == "substeps_500Hz":
        cfg["simulation"].update(dt=0.002, plant_substeps=3)
    if case == "stiff_corner":  # b0 = 2.5 b0_c(0): the feedback model is scheduled during the window
        cfg["plant"].update(I=0.7, J=0.7, K=52.0, Mgl=6.5)
    if case == "outside_box_limit_cycle":  # b0 = 375 outside the box: the supervisor steps down at 2.4 s
        # (a limit cycle against the torque limit: 3 s, before it amplifies the last bits further)
        cfg["simulation"]["duration"] = 3.0
        cfg["plant"].update(I=0.4, J=0.4, K=60.0, Mgl=6.5)
    from verification.aof import AofController
    rho_seen = []
    update = AofController._update_activity

    def recording(self, th4):
        update(self, th4)
        rho_seen.append(self.rho)

    monkeypatch.setattr(AofController, "_update_activity", recording)
    skipped = []
    ls_update = AofController._ls_update

    def counting(self, err, phi, p):
        out = ls_update(self, err, phi, p)
        skipped.append(out is None)
        return out

    monkeypatch.setattr(AofController, "_ls_update", counting)
    a = flexjoint.simulate(cfg)
    b = simulate_sampled(cfg)
    if cfg["controller"]["aof"].get("dead_zone", 0.0) > 0.0:  # the dead zone held the estimate on some samples
        assert 0 < sum(skipped) < len(skipped)
    if case in ("disturbance_rejection", "disturbance_payload", "shipped_gains"):  # the scheduled gains were compared too
        assert max(rho_seen) > 0.9
    else:
        assert max(rho_seen, default=0.0) < 0.5
    assert math.isnan(a.diverged_at) and math.isnan(b["diverged_at"])
    for key in ("x", "u", "theta_hat", "z_hat", "z_hat_true_params"):
        ref = b[key]
        scale = np.max(np.abs(ref), axis=0)
        tol = 5e-7 if key == "u" else 1e-8
        if case == "outside_box_limit_cycle":  # saturated at alternating limits 5-7 times a second,
            tol *= 100  # each crossing amplifies the last bits (measured: x 4e-7, u 4.5e-6 at 3 s)
        if case == "disturbance_payload":  # |u| <= 4 N m: saturated at the payload step (theta_hat 1.2e-8 measured)
            tol *= 2
        assert np.max(np.abs(np.asarray(getattr(a, key)) - ref) / scale) < tol, key
    assert np.array_equal(a.flags, b["flags"])
    assert np.any(a.flags & 1)  # the limit was active: anti-windup path compared too
    if case == "outside_box_limit_cycle":
        assert np.any(a.flags & 64)  # the limit-cycle supervisor's lower rung was compared too


@pytest.mark.parametrize("path, function", [("cpp/tests/hardware_config.hpp", "inline SimConfig hardware_config(")])
def test_cpp_hardware_gains_follow_hardware_toml(path, function):
    """The C++ hardware_config (test_aof, test_controller, BM_AofStep) restates hardware.toml's [controller.aof]: every
    key the toml sets away from the default is set there, to the same value (one source of truth,
    checked, not copied by hand)."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / path).read_text()
    body = text[text.index(function):]
    body = body[:body.index("\n}\n")]
    stated = {k: float(v) for k, v in re.findall(r"cfg\.controller\.aof\.(\w+) = ([-+0-9.e]+);", body)}
    shipped = load_toml("hardware")["controller"]["aof"]
    default = flexjoint.config.defaults()["controller"]["aof"]
    expected = {k: float(v) for k, v in shipped.items() if v != default[k]}
    assert stated == expected


def test_shipped_hardware_configuration_runs_clean():
    cfg = load_toml("hardware")
    assert cfg["controller"]["kind"] == "aof"
    run = flexjoint.simulate(cfg)
    assert math.isnan(run.diverged_at)
    assert np.all(np.isfinite(run.u)) and np.all(np.isfinite(run.theta_hat))
    assert np.max(np.abs(run.u)) <= 20.0
    lo, hi = np.array(flexjoint.config.theta_bounds_from_ranges(cfg["controller"]["parameter_ranges"])).T
    assert np.all(run.theta_hat >= lo - 1e-15) and np.all(run.theta_hat <= hi + 1e-15)
    # measured figures of docs/hardware.md (regression guards, not the targets)
    e = run.x[:, 0] - run.y_ref
    assert np.sqrt(np.mean(e[run.t >= 10.0] ** 2)) < 1e-3
    assert u_hf_rms(run.t, run.u) < 0.1


@pytest.mark.parametrize("scale", [0.5, 1.5])
def test_hardware_start_up_within_one_centiradian_after_2_5_s(scale):
    """Shipped configuration, theta_hat(0) 50 % off on either side: the start-up gains bring the
    saturated start from the unknown x(0) within 0.01 rad by 2.5 s (docs/hardware.md: 0.0092 rad),
    then the nominal gains hold the u noise band (u HF 0.081-0.084 N m)."""
    cfg = load_toml("hardware")
    cfg["controller"]["theta0"] = [scale * v for v in THETA_NOM]
    run = flexjoint.simulate(cfg)
    assert math.isnan(run.diverged_at)
    assert _worst(run, 2.5) < 0.01
    assert u_hf_rms(run.t, run.u) < 0.1
    assert not np.any(run.flags[run.t >= 3.0] & 1)  # no saturation after the start
    assert not np.any(run.flags & 64)  # nominal plant: the supervisor never steps down


def test_scheduled_feedback_model_holds_the_stiff_corner():
    """I = J = 0.7, K = 52 (b0 = 2.5 b0_c at the centre of the box, beyond the binomial design's gain
    margin): the previous fixed feedback model limit-cycled there until the supervisor stepped down
    (146-210 saturated samples after 3 s, 0.08 rad after 5 s). The feedback model scheduled during
    the start-up identification holds it without the supervisor (measured: last saturation 0.76 s,
    3e-4 rad after 5 s, u HF 0.021 N m)."""
    cfg = load_toml("hardware")
    cfg["plant"].update(I=0.7, J=0.7, K=52.0, Mgl=6.5)
    cfg["controller"]["theta0"] = THETA_NOM
    run = flexjoint.simulate(cfg)
    assert math.isnan(run.diverged_at)
    assert not np.any(run.flags & 64)
    assert not np.any(run.flags[run.t >= 3.0] & 1)
    assert u_hf_rms(run.t, run.u) < 0.1
    assert _worst(run, 5.0) < 0.01
    theta = np.array([1.4, 6.5 * 0.7 / 52.0, 6.5, 0.49 / 52.0])
    assert np.all(np.abs(run.theta_hat[run.t >= 3.0][:, [0, 2, 3]] / theta[[0, 2, 3]] - 1.0) < 0.1)


def test_supervisor_steps_down_outside_the_box():
    """A plant outside controller.parameter_ranges (I = J = 0.4, K = 60: b0 = 375, 2.9x the box's
    largest) limit-cycles against the torque limit; the supervisor steps b0_c down (flag 64) and
    the run stays bounded and finite (it does not track: outside the stated uncertainty)."""
    cfg = load_toml("hardware")
    cfg["plant"].update(I=0.4, J=0.4, K=60.0)
    cfg["controller"]["theta0"] = THETA_NOM
    run = flexjoint.simulate(cfg)
    assert math.isnan(run.diverged_at)
    assert np.any(run.flags & 64)
    assert np.all(np.isfinite(run.u)) and np.max(np.abs(run.u)) <= 20.0


def test_nominal_tracking_within_one_centiradian():
    """Nominal plant, controller configured with the nominal values, quantized noisy q1."""
    cfg = {"simulation": {"duration": 10.0},
           "plant": {"encoder_counts_per_rev": 65536, "measurement_noise_std": 1e-4},
           "reference": {"transition_time": 0.3}, "controller": _aof()}
    run = flexjoint.simulate(cfg)
    assert _worst(run, 5.0) < 0.01


def test_no_nan_under_heavy_noise_and_bounds_hold():
    cfg = {"simulation": {"duration": 8.0},
           "plant": {"encoder_counts_per_rev": 4096, "measurement_noise_std": 3e-3, "noise_seed": 9},
           "controller": _aof(theta0=[4.0, 0.5, 10.0, 0.1], torque_limit=5.0)}
    run = flexjoint.simulate(cfg)
    assert math.isnan(run.diverged_at)
    assert np.all(np.isfinite(run.u)) and np.all(np.isfinite(run.z_hat))
    assert np.max(np.abs(run.u)) <= 5.0
    lo, hi = np.array(flexjoint.config.theta_bounds_from_ranges(RANGES)).T
    assert np.all(run.theta_hat >= lo) and np.all(run.theta_hat <= hi)
    assert np.any(run.flags & 2)  # theta0 outside the box: projected


def test_sixteen_corners_coarse():
    """+-30 % corners, 8 s at 500 Hz, controller with the nominal values and +-35 % ranges."""
    base = load_toml("hardware")
    diverged, within = [], 0
    for signs in itertools.product((-1, 1), repeat=4):
        p = {k: NOMINAL[k] * (1 + 0.3 * s) for k, s in zip(("I", "J", "K", "Mgl"), signs)}
        cfg = {**base, "simulation": {"duration": 8.0, "dt": 0.002},
               "plant": {**base["plant"], **p}, "controller": {**base["controller"], "theta0": THETA_NOM}}
        run = flexjoint.simulate(cfg)
        if not math.isnan(run.diverged_at):
            diverged.append(p)
            continue
        assert np.max(np.abs(run.u)) <= 20.0
        within += _worst(run, 5.0) <= 0.01
    assert diverged == []
    assert within >= 10  # docs/hardware.md: 12 of 16 at 1 kHz, 20 s (target: 16)


def test_bad_configuration_names_the_key():
    with pytest.raises(FlexjointError, match="parameter_ranges"):
        flexjoint.simulate({"controller": {"kind": "aof"}})
    with pytest.raises(FlexjointError, match="controller.aof.observer_bandwidth"):
        flexjoint.simulate({"controller": _aof(aof={"observer_bandwidth": -1.0})})
    with pytest.raises(FlexjointError, match="Nyquist"):
        flexjoint.simulate({"controller": _aof(aof={"bandwidth": 4000.0})})


def test_cli_simulate_hardware_and_bad_key(tmp_path):
    out = tmp_path / "run.npz"
    r = subprocess.run([sys.executable, "-m", "flexjoint", "simulate", "--config", "hardware",
                        "--set", "simulation.duration=2", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.exists()
    r = subprocess.run([sys.executable, "-m", "flexjoint", "simulate", "--config", "hardware",
                        "--set", "controller.aof.dead_zone=-1"], capture_output=True, text=True)
    assert r.returncode == 2
    assert "controller.aof.dead_zone" in r.stderr and "Traceback" not in r.stderr


def test_numpy_mirror_constants_match_the_header():
    """One source of truth for the constants the NumPy reference repeats: every
    `static constexpr` scalar of flexjoint::Aof (aof.hpp) that the mirror uses is read from the
    header and compared with the mirror's module constant (kStartObserverBoost ->
    START_OBSERVER_BOOST), and the Butterworth coefficient arrays element by element. The
    trajectory comparison above ties them only indirectly (a constant that acts after 4.5 s, or
    only in some scenario, would escape it)."""
    import pathlib
    import re

    from verification import aof as mirror

    header = pathlib.Path(__file__).resolve().parents[2] / "cpp" / "include" / "flexjoint" / "aof.hpp"
    text = header.read_text()
    scalars = dict(re.findall(r"static constexpr (?:double|int) (k\w+) = ([^;{]+);", text))
    arrays = dict(re.findall(r"static constexpr double (k\w+)\[\d+\] = \{([^}]*)\};", text))
    not_mirrored = {"kN", "kPi", "kStateSize"}  # the mirror's own structure, not tuning constants
    compared = 0
    for name, value in scalars.items():
        if name in not_mirrored:
            continue
        py = re.sub(r"(?<!^)(?=[A-Z])", "_", name[1:]).upper()
        assert hasattr(mirror, py), f"aof.py has no {py} for aof.hpp {name}"
        assert getattr(mirror, py) == pytest.approx(float(value), rel=1e-15), name
        compared += 1
    assert compared >= 15  # the regex found the constants (17 on 2026-12-18)
    b4 = [float(v) for v in arrays["kButter4"].split(",")]
    b5 = [float(v) for v in arrays["kButter5"].split(",")]
    assert list(mirror.BUTTER4) == pytest.approx(b4 + [1.0], rel=1e-15)  # the mirror keeps the s^0 term
    assert list(mirror.BUTTER5) == pytest.approx(b5, rel=1e-15)


def test_tune_hardware_physical_peak_is_the_inverse_dynamics():
    """The class runs' u-peak target (tools/tune_hardware.py physical_peak, analytic derivatives of a sum
    of sines) against eq. 1 solved numerically: q2 from the link equation, u from the motor equation
    with q2'' by finite differences; and against reproduce.steady_input_peak for one sine."""
    from flexjoint.report.reproduce import steady_input_peak
    from tools.tune_hardware import physical_peak
    p = dict(I=1.2, J=0.8, K=33.0, Mgl=6.1)
    ref = {"amplitudes": [0.7, 0.4, 0.2], "frequencies": [0.6, 1.9, 2.8], "phases": [0.3, 1.1, 2.0]}
    t = np.linspace(9.0, 21.0, 12001)  # dt = 1 ms: finite differences of order 4 overall, rounding 1e-16 / dt^4
    dt = t[1] - t[0]
    q1 = sum(a * np.sin(w * t + f) for a, w, f in zip(*ref.values()))
    q1dd = np.gradient(np.gradient(q1, dt), dt)
    q2 = q1 + (p["I"] * q1dd + p["Mgl"] * np.sin(q1)) / p["K"]  # I q1'' + Mgl sin q1 = K (q2 - q1)
    u = p["J"] * np.gradient(np.gradient(q2, dt), dt) + p["K"] * (q2 - q1)  # J q2'' + K (q2 - q1) = u
    m = (t >= 10.0) & (t <= 20.0)
    assert physical_peak(p, ref) == pytest.approx(float(np.max(np.abs(u[m]))), rel=1e-4)
    one = {"amplitudes": [1.3], "frequencies": [0.8], "phases": [0.0]}
    assert physical_peak(p, one, 0.0, 2 * math.pi / 0.8) == pytest.approx(steady_input_peak(p, 1.3, 0.8), rel=1e-6)


def test_shipped_hardware_class_on_held_out_seed():
    """Issue 9's class targets on 100 randomized runs of a class seed no tuning looked at
    (tune_hardware.HOLDOUT_CLASS_SEEDS; sums of 1-3 sines up to 1.5 rad and 3 rad/s, random plant
    within +-30 %, noise seed and theta_hat(0) side): every run within 0.01 rad after 2.5 s, RMS
    10-20 s <= 2e-4 rad, u HF <= 0.1 N m, no divergence (docs/hardware.md: worst 0.0068 rad,
    1.56e-4 rad, 0.069 N m over the four held-out seeds)."""
    from tools import tune_hardware as th
    cfg = th.base_config("hardware")
    runs = [th.class_run(c, meta) for c, meta in th.random_class(cfg, 100, th.HOLDOUT_CLASS_SEEDS[0])]
    k = th.class_counts(runs)
    assert (k["diverged"], k["max_e"], k["rms"], k["u_hf"]) == (0, 0, 0, 0), k


@pytest.mark.parametrize("amplitude, frequency", [(1.0, 4.5), (1.0, 5.0), (1.5, 3.5), (1.5, 4.0), (1.5, 4.5)])
def test_shipped_hardware_does_not_limit_cycle_under_large_disturbances(amplitude, frequency):
    """1 N m at 4.5-5 rad/s and 1.5 N m at 3.5-4.5 rad/s (twice and three times the issue's amplitude,
    above its frequency): the shipped gains hold the link without saturating after 3 s, on either side
    of theta_hat(0) (docs/hardware.md: worst 0.030 and 0.042 rad).
    - 1 N m: a quieter observer tried in session 7 (9.75 rad/s) limit-cycled here (0.08-0.14 rad,
      700-1600 saturated samples; with a 20 s load walk 2.9 rad).
    - 1.5 N m: the session-7 gains, whose rejecting observer ran at 1.43 x 11.25 = 16.1 rad/s, lost the
      link at 3.5-4 rad/s (0.53-4.6 rad) and limit-cycled at 4.5 (0.07-0.12 rad): the disturbance biases
      the window's 1/b0 by 16-19 %. The rejecting observer of its own (rejection_observer_bandwidth 21)
      keeps the gain margin."""
    from tools import tune_hardware as th
    cfg = th.base_config("hardware")
    for scale in (0.5, 1.5):
        r = th.disturbed_run(cfg, amplitude, frequency, scale)
        assert not r["diverged"] and r["sat_after"] == 0, (scale, r["max_e"], r["sat_after"])
        assert r["max_e"] < 0.05
