"""python-control adapter (flexjoint.control): the sampled plant and the
controller as discrete-time NonlinearIOSystems reproduce flexjoint.simulate
when interconnected, and the linearized closed loop has the stability map's
eigenvalues."""
import numpy as np
import pytest

ct = pytest.importorskip("control")

import flexjoint  # noqa: E402
import flexjoint.control as fjc  # noqa: E402
from flexjoint import reference  # noqa: E402

P = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
ADSC = {"controller": {"kind": "adsc", "filter_time_constants": [0.005] * 3}}
DSC = {"controller": {"kind": "dsc", "filter_time_constants": [0.02] * 3}}
BACKSTEPPING = {"controller": {"kind": "backstepping"}}


def _with(cfg, duration, **extra):
    out = {k: dict(v) for k, v in cfg.items()}
    out["simulation"] = {"duration": duration}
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


@pytest.mark.parametrize("cfg", [ADSC, DSC, BACKSTEPPING], ids=["adsc", "dsc", "backstepping"])
def test_interconnect_reproduces_simulate(cfg):
    """control.interconnect(plant_system, controller_system) run by
    input_output_response over 4 s = flexjoint.simulate of the same config. The
    controller is the same C code; the plant RK4 is evaluated in NumPy instead of
    C++, so the two differ by rounding, which a stable loop does not amplify:
    tolerance 1e-9 (rad, rad/s, N m), measured below 1e-12."""
    cfg = _with(cfg, 4.0)
    run = flexjoint.simulate(cfg)
    loop = fjc.closed_loop_system(cfg)
    t = fjc.sample_times(cfg)
    assert list(loop.input_labels) == fjc.reference_names(cfg)
    resp = ct.input_output_response(loop, t, fjc.reference_inputs(cfg, t), loop.x0)
    y = resp.outputs
    np.testing.assert_allclose(y[:4].T, run.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y[4], run.u, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fjc.reference_inputs(cfg, t)[0], run.y_ref, rtol=0, atol=1e-15)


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


def _equilibrium(loop, n_refs):
    """Closed-loop state at rest at the origin (plant x = 0, y_ref = 0): run
    from x = 0 for a few samples (the controller's filters start at rest), then
    confirm with find_operating_point."""
    x = np.concatenate([np.zeros(4), loop.x0[4:]])
    for _ in range(3):
        x = loop._rhs(0.0, x, np.zeros(n_refs))
    op = ct.find_operating_point(loop, x, np.zeros(n_refs))
    assert np.abs(loop._rhs(0.0, op.states, np.zeros(n_refs)) - op.states).max() < 1e-12
    return op


def _matched(eig_d, s_ref, dt):
    """Map the discrete eigenvalues to continuous ones, s = log(lambda)/dt, and
    pair each reference eigenvalue with its nearest; return the pairs and the
    discrete eigenvalues left over."""
    s_d = list(np.log(eig_d.astype(complex)) / dt)
    pairs = []
    for s in sorted(s_ref, key=lambda v: -v.real):
        j = int(np.argmin([abs(v - s) for v in s_d]))
        pairs.append((s, s_d.pop(j)))
    return pairs, np.exp(np.array(s_d) * dt)


@pytest.mark.parametrize("tau", [0.005, 0.02, 0.2])
def test_linearized_adsc_loop_matches_stability_map(tau):
    """linearize(closed loop) about y_ref = 0 (theta_hat(0) = theta, so the
    estimate sits at the truth as in the stability map): the discrete
    eigenvalues lambda, mapped by s = log(lambda)/dt, contain the 27 eigenvalues
    of reference.linearize_closed_loop (the continuous loop with theta_hat frozen);
    the rest are the adaptation's 4 eigenvalues at 1 and the sampled
    controller's memory. The sampling moves each mode by O(dt): tolerance
    0.02 abs(s) + 0.05 1/s; the dominant mode (the stability map's max Re(eig):
    stable at 5 and 20 ms, unstable at 0.2 s) within 2 % + 0.02 1/s."""
    theta = reference.theta_true(**P).tolist()
    cfg = _with({"controller": {"kind": "adsc", "filter_time_constants": [tau] * 3, "theta0": theta}}, 1.0)
    dt = 1e-3
    c = flexjoint.defaults()["controller"]
    Jc = reference.linearize_closed_loop("adsc", **P, k=c["observer_gains"], l=c["surface_gains"], tau=[tau] * 3,
                                         which="analytic")
    s_ref = np.linalg.eigvals(Jc)
    loop = fjc.closed_loop_system(cfg)
    op = _equilibrium(loop, 2)
    lin = ct.linearize(loop, op.states, op.inputs, eps=1e-7)
    assert lin.isdtime() and lin.dt == dt
    eig_d = np.linalg.eigvals(lin.A)
    pairs, rest = _matched(eig_d, s_ref, dt)
    for s, sd in pairs:
        assert abs(sd - s) <= 0.02 * abs(s) + 0.05, (s, sd)
    assert np.sum(np.abs(rest - 1.0) < 1e-6) >= 4       # theta_hat: integrators, frozen to first order
    s_max, sd_max = max(pairs, key=lambda p: p[0].real)
    assert abs(sd_max.real - s_max.real) <= 0.02 * abs(s_max.real) + 0.02
    assert (sd_max.real > 0) == (s_max.real > 0) == (tau == 0.2)
    others = rest[np.abs(rest - 1.0) >= 1e-6]
    assert np.all(np.abs(others) < 1.0)                  # the controller's memory is stable


@pytest.mark.parametrize("tau", [0.01, 0.2])
def test_linearized_dsc_loop_matches_stability_map(tau):
    """Same for DSC (full state): its 7 continuous eigenvalues
    (reference.linearize_closed_loop('dsc')) within O(dt) of log(eig)/dt of the
    linearized sampled loop; unstable at the printed tau = 0.2 s, stable at 10 ms."""
    cfg = _with({"controller": {"kind": "dsc", "filter_time_constants": [tau] * 3}}, 1.0)
    dt = 1e-3
    c = flexjoint.defaults()["controller"]
    s_ref = np.linalg.eigvals(reference.linearize_closed_loop("dsc", **P, c=c["surface_gains"], tau=tau,
                                                              which="analytic"))
    loop = fjc.closed_loop_system(cfg)
    op = _equilibrium(loop, 5)
    lin = ct.linearize(loop, op.states, op.inputs, eps=1e-7)
    pairs, rest = _matched(np.linalg.eigvals(lin.A), s_ref, dt)
    for s, sd in pairs:
        assert abs(sd - s) <= 0.02 * abs(s) + 0.05, (s, sd)
    s_max, sd_max = max(pairs, key=lambda p: p[0].real)
    assert (sd_max.real > 0) == (s_max.real > 0) == (tau == 0.2)
    assert np.all(np.abs(rest) < 1.0)


def test_bad_input():
    with pytest.raises(flexjoint.ConfigError, match="controller.kind"):
        fjc.controller_system({"controller": {"kind": "pid"}})
    with pytest.raises(flexjoint.FlexjointError, match="filter_time_constants"):
        fjc.controller_system({"controller": {"filter_time_constants": [1e-4] * 3}})
    with pytest.raises(ValueError, match="3 input names expected"):
        fjc.controller_system(ADSC, inputs=["y"])
