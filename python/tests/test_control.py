"""python-control adapter (flexjoint.control): the sampled plant and the
controller as discrete-time NonlinearIOSystems reproduce flexjoint.simulate
when interconnected, and the linearized closed loop has the stability map's
eigenvalues."""
import numpy as np
import pytest

ct = pytest.importorskip("control")

import flexjoint  # noqa: E402
import flexjoint.control as fjc  # noqa: E402
from verification import reference  # noqa: E402

P = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
ADSC = {"controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3}}
DSC = {"controller": {"kind": "dsc", "filter_time_constants": [0.02] * 3}}
BACKSTEPPING = {"controller": {"kind": "backstepping"}}


def _with(cfg, duration, **extra):
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in cfg.items()}
    out["simulation"] = {**out.get("simulation", {}), "duration": duration}
    out.update(extra)
    return out


def test_plant_system_is_the_library_plant():
    """Open-loop input of a simulate run, with a sine disturbance, a payload
    change and 2 RK4 sub-steps: the plant system's states equal simulate's x to
    rounding (measured 2.4e-15)."""
    cfg = {"controller": {"kind": "open-loop"}, "simulation": {"duration": 5.0, "plant_substeps": 2},
           "disturbance": {"kind": "sine", "amplitude": 0.5, "frequency": 3.0},
           "plant_change": [{"t": 2.0, "Mgl": 7.5}]}
    run = flexjoint.simulate(cfg)
    plant = fjc.plant_system(cfg)
    assert plant.isdtime() and plant.dt == 1e-3 and plant.ninputs == 1 and plant.noutputs == 4
    resp = ct.input_output_response(plant, fjc.sample_times(cfg), run.u, plant.x0)
    np.testing.assert_allclose(resp.states.T, run.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.outputs.T, run.x, rtol=0, atol=1e-12)


def _recommended_exact():
    """The shipped recommended configuration (torque limit, theta bounds,
    K-filters at rest, start-up transition) without its measurement noise and
    quantization, which the adapter does not model."""
    cfg = flexjoint.Config.load("recommended").to_dict()
    cfg["plant"].update(encoder_counts_per_rev=0, measurement_noise_std=0.0)
    return cfg


@pytest.mark.parametrize("cfg", [ADSC, DSC, BACKSTEPPING, _recommended_exact()],
                         ids=["adsc", "dsc", "backstepping", "recommended"])
def test_interconnect_reproduces_simulate(cfg):
    """control.interconnect(plant_system, controller_system) run by
    input_output_response over 4 s = flexjoint.simulate of the same config. The
    controller is the same C code; the plant RK4 (and the start-up transition of
    the reference) are evaluated in NumPy instead of C++, so the two may differ
    by rounding, which a stable loop does not amplify. Measured: bit-identical
    for adsc, dsc and backstepping; 3.1e-13 rad and 2.0e-11 N m (of 20) for
    recommended. Tolerance 1e-9 (rad, rad/s, N m)."""
    cfg = _with(cfg, 4.0)
    run = flexjoint.simulate(cfg)
    loop = fjc.closed_loop_system(cfg)
    t = fjc.sample_times(cfg)
    assert list(loop.input_labels) == fjc.reference_names(cfg)
    resp = ct.input_output_response(loop, t, fjc.reference_inputs(cfg, t), loop.x0)
    y = resp.outputs
    np.testing.assert_allclose(y[:4].T, run.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y[4], run.u, rtol=0, atol=1e-9)
    plain = {**cfg, "reference": {**cfg.get("reference", {}), "transition_time": 0.0}}   # run.y_ref is y_d
    np.testing.assert_allclose(fjc.reference_inputs(plain, t)[0], run.y_ref, rtol=0, atol=1e-15)


def test_controller_system_replays_a_logged_run():
    """The controller system alone, fed with a simulate run's measurement and
    reference, commands the run's u: its state (Controller.state get/set at every
    step) carries the whole controller."""
    cfg = _with(ADSC, 3.0)
    run = flexjoint.simulate(cfg)
    csys = fjc.controller_system(cfg)
    assert csys.isdtime() and csys.dt == 1e-3 and list(csys.input_labels) == ["y", "y_ref", "y_ref_dot"]
    assert list(csys.output_labels) == ["u"] and csys.nstates == csys.x0.size
    t = fjc.sample_times(cfg)
    refs = fjc.reference_inputs(cfg, t)
    resp = ct.input_output_response(csys, t, np.vstack([run.y_meas, refs]), csys.x0)
    np.testing.assert_allclose(resp.outputs[0], run.u, rtol=0, atol=1e-12)


def test_controller_system_with_rejected_readings_is_replay():
    """A logged measurement with a +10 rad glitch (input_output_response) and
    with a NaN as well (stepped through the system's public dynamics/output,
    since input_output_response interpolates its inputs linearly and 0 * NaN
    spreads a NaN sample to the next one): the controller system does not raise
    (a rejection is a status, kept in the state), and its u equals
    Controller.replay of the same arrays bit for bit: the flat state, set and
    read back at every sample, carries the rejection logic too."""
    cfg = _with(ADSC, 2.0)
    run = flexjoint.simulate(cfg)
    t = fjc.sample_times(cfg)
    refs = fjc.reference_inputs(cfg, t)
    csys = fjc.controller_system(cfg)
    y = run.y_meas.copy()
    y[1200] += 10.0
    resp = ct.input_output_response(csys, t, np.vstack([y, refs]), csys.x0)
    with flexjoint.Controller(cfg) as ctrl:
        replay = ctrl.replay(y, refs[0], refs[1])
    np.testing.assert_array_equal(resp.outputs[0], replay["u"])
    assert replay["status"][1200] == flexjoint._lib.MEASUREMENT_REJECTED

    y[700] = np.nan
    x, u = csys.x0, np.empty(t.size)
    for k, tk in enumerate(t):
        inp = np.array([y[k], refs[0, k], refs[1, k]])
        u[k] = csys.output(tk, x, inp)[0]
        x = csys.dynamics(tk, x, inp)
    with flexjoint.Controller(cfg) as ctrl:
        replay = ctrl.replay(y, refs[0], refs[1])
    assert np.isfinite(u).all()
    np.testing.assert_array_equal(u, replay["u"])
    assert replay["status"][700] == replay["status"][1200] == flexjoint._lib.MEASUREMENT_REJECTED


def test_bad_reference_raises_with_the_c_message():
    cfg = _with(ADSC, 0.1)
    t = fjc.sample_times(cfg)
    refs = fjc.reference_inputs(cfg, t)
    refs[0, 10] = np.inf
    csys = fjc.controller_system(cfg)
    with pytest.raises(flexjoint.FlexjointError, match="not finite"):
        ct.input_output_response(csys, t, np.vstack([np.zeros_like(t), refs]), csys.x0)


def _equilibrium(loop, n_refs):
    """Closed-loop state at rest at the origin (plant x = 0, y_ref = 0): run
    from x = 0 for a few samples (the controller's filters start at rest), then
    confirm with find_operating_point."""
    x = np.concatenate([np.zeros(4), loop.x0[4:]])
    for _ in range(3):
        x = loop.dynamics(0.0, x, np.zeros(n_refs))
    op = ct.find_operating_point(loop, x, np.zeros(n_refs))
    assert np.abs(loop.dynamics(0.0, op.states, np.zeros(n_refs)) - op.states).max() < 1e-12
    return op


def _matched(eig_d, s_ref, dt):
    """Pair each continuous reference eigenvalue s with the nearest discrete
    eigenvalue to exp(s dt) and map that one back, s_d = log(lambda)/dt; return
    the pairs (s, s_d) and the discrete eigenvalues left over."""
    left = list(eig_d.astype(complex))
    pairs = []
    for s in sorted(s_ref, key=lambda v: -v.real):
        j = int(np.argmin([abs(lam - np.exp(s * dt)) for lam in left]))
        pairs.append((s, np.log(left.pop(j)) / dt))
    return pairs, np.array(left)


def _modes(kind, tau, dt):
    """(pairs, rest) of the linearized sampled closed loop about y_ref = 0 at
    sample period dt against the continuous stability-map Jacobian
    (reference.linearize_closed_loop). ADSC: theta_hat(0) = theta, so the
    estimate sits at the truth as the stability map assumes (theta_hat frozen)."""
    c = flexjoint.defaults()["controller"]
    if kind == "adsc":
        ctrl = {"kind": "adsc", "filter_time_constants": [tau] * 3, "theta0": reference.theta_true(**P).tolist()}
        jac = reference.linearize_closed_loop("adsc", **P, k=c["observer_gains"], l=c["surface_gains"],
                                              tau=[tau] * 3, which="analytic")
    else:
        ctrl = {"kind": "dsc", "filter_time_constants": [tau] * 3}
        jac = reference.linearize_closed_loop("dsc", **P, c=c["surface_gains"], tau=tau, which="analytic")
    # The frozen-sensor detector counts identical readings (a counter in the state): at rest at the
    # origin the reading never changes, so the loop has no fixed point with it on. Off here.
    ctrl["frozen_samples"] = 0
    loop = fjc.closed_loop_system({"controller": ctrl, "simulation": {"duration": 1.0, "dt": dt}})
    op = _equilibrium(loop, loop.ninputs)
    lin = ct.linearize(loop, op.states, op.inputs, eps=1e-7)
    assert lin.isdtime() and lin.dt == dt
    return _matched(np.linalg.eigvals(lin.A), np.linalg.eigvals(jac), dt)


@pytest.mark.parametrize("kind,tau", [("adsc", 0.005), ("adsc", 0.02), ("adsc", 0.2),
                                      ("dsc", 0.01), ("dsc", 0.2)])
def test_linearized_loop_matches_stability_map(kind, tau):
    """control.linearize of the closed loop (find_operating_point at y_ref = 0,
    then finite differences of the discrete update) against the stability map's
    continuous Jacobian (reference.linearize_closed_loop: ADSC 27 states with
    theta_hat frozen at theta, DSC 7). The discrete eigenvalues lambda, mapped by
    s_d = log(lambda)/dt, contain every continuous eigenvalue s; the rest are
    the adaptation's 4 integrators (lambda = 1: theta_hat enters u through
    theta_hat^T psi, psi = 0 at the origin) and the sampled controller's memory
    and discrete entries (abs(lambda) < 1e-15).

    Measured at dt = 1 ms against 0.5 ms: ADSC's 16 K-filter modes (the
    eigenvalues of A0) are exact to 4e-7 relative (the K-filters are an exact
    discretization); every other mode moves by the sampling's O(dt): DSC up to
    2.2 % of abs(s), halving at 0.5 ms (ratios 1.94-2.07); ADSC up to 5.7 %
    (ratios 1.76-2.32), except at tau = 5 ms the dominant mode -1.245 1/s (4.7e-5,
    ratio 7.5) and the near-double pair -4, -4.58 1/s, which splits as sqrt(dt)
    (8 % and 11 %, ratio 1.37 = sqrt 2). The dominant
    mode, the stability map's max Re(eig): within 6.3e-4 relative for ADSC, 1.5 %
    for DSC at tau = 10 ms (a first-order mode as the others). Asserted:
    exact modes within 1e-6 relative (16 for ADSC, none for DSC); every other one
    within 15 % of abs(s) and converging (error ratio >= 1.3; DSC in [1.8, 2.3]);
    the dominant mode within 2 % and of the map's sign (unstable only at the
    printed tau = 0.2 s)."""
    pairs, rest = _modes(kind, tau, 1e-3)
    half, _ = _modes(kind, tau, 5e-4)
    exact = 0
    for (s, sd), (s2, sd2) in zip(pairs, half):
        assert s == s2
        err, err2 = abs(sd - s), abs(sd2 - s)
        if err <= 1e-6 * abs(s):
            exact += 1
            continue
        assert err <= 0.15 * abs(s), (s, sd)
        assert err / err2 >= 1.3, (s, err, err2)
        if kind == "dsc":
            assert 1.8 <= err / err2 <= 2.3, (s, err, err2)
    assert exact == (16 if kind == "adsc" else 0)
    s_max, sd_max = max(pairs, key=lambda p: p[0].real)
    assert abs(sd_max - s_max) <= 0.02 * abs(s_max)
    assert (sd_max.real > 0) == (s_max.real > 0) == (tau == 0.2)
    at_one = np.abs(rest - 1.0) < 1e-6
    # lambda = 1 also for the two memories of the frozen-sensor detector (y_d and u when a run of
    # identical readings began: held, read only when such a run starts), in every kind
    assert np.sum(at_one) == (4 if kind == "adsc" else 0) + 2
    assert np.all(np.abs(rest[~at_one]) < 1e-12)


def test_bad_input():
    with pytest.raises(flexjoint.ConfigError, match="controller.kind"):
        fjc.controller_system({"controller": {"kind": "pid"}})
    with pytest.raises(flexjoint.FlexjointError, match="filter_time_constants"):
        fjc.controller_system({"controller": {"filter_time_constants": [1e-4] * 3}})
    with pytest.raises(ValueError, match="3 input names expected"):
        fjc.controller_system(ADSC, inputs=["y"])
