"""The paper's theorem conditions (below eq. 37) and the linearized stability
margin of a configuration.

Conditions, with kappa > 0 a design constant (taken -> 0+, the most lenient),
b_M the upper bound of b0 and M_i bounds of the virtual-control derivatives
(the paper gives no M_i):
    l1 >= b_M + 1/2 + kappa         l2 >= b_M/2 + 1/2 + kappa
    l3 >= 3/2 + kappa               l4 >= 1/2 + kappa
    1/tau2 >= M2^2/2 + b_M/2 + kappa
    1/tau3 >= M3^2/2 + 1/2 + kappa  1/tau4 >= M4^2/2 + 1/2 + kappa
    eta >= 2 kappa lambda_max(Lambda^-1)
"""
from __future__ import annotations

import numpy as np


def theorem_conditions(controller: dict, plant: dict, b_max: float | None = None) -> list[dict]:
    """Each condition with its numbers: holds True / False, or None when it
    depends on a bound the paper does not give (then `note` says when it holds)."""
    b0 = plant["K"] / (plant["I"] * plant["J"])
    bm = b0 if b_max is None else b_max
    l = controller["surface_gains"]
    tau = controller["filter_time_constants"]
    lam = controller["adaptation_gains"]
    eta = controller["leakage"]
    rows = []

    def add(name, lhs, rhs, holds, note):
        rows.append(dict(condition=name, value=float(lhs), required=rhs, holds=holds, note=note))

    add("l1 >= b_M + 1/2 + kappa", l[0], bm + 0.5, bool(l[0] > bm + 0.5),
        f"b_M = {bm:g} (b0 = K/(I J) = {b0:g})")
    add("l2 >= b_M/2 + 1/2 + kappa", l[1], bm / 2 + 0.5, bool(l[1] > bm / 2 + 0.5), "")
    add("l3 >= 3/2 + kappa", l[2], 1.5, bool(l[2] > 1.5), "")
    add("l4 >= 1/2 + kappa", l[3], 0.5, bool(l[3] > 0.5), "")
    inv2 = 1.0 / tau[0]
    ok2 = inv2 > bm / 2
    add("1/tau2 >= M2^2/2 + b_M/2 + kappa", inv2, bm / 2, False if not ok2 else None,
        "fails for every M2 >= 0" if not ok2 else f"holds only if M2 < {np.sqrt(2 * (inv2 - bm / 2)):.3g} "
                                                   "(M2 not given)")
    for i, name in ((1, "tau3"), (2, "tau4")):
        inv = 1.0 / tau[i]
        ok = inv > 0.5
        add(f"1/{name} >= M{i + 2}^2/2 + 1/2 + kappa", inv, 0.5, False if not ok else None,
            f"fails for every M{i + 2}" if not ok else
            f"holds only if M{i + 2} < {np.sqrt(2 * (inv - 0.5)):.3g} (M{i + 2} not given)")
    lam_inv_max = max(1.0 / g for g in lam if g > 0) if any(g > 0 for g in lam) else float("inf")
    add("eta >= 2 kappa lambda_max(Lambda^-1)", eta, 0.0, bool(eta > 0),
        f"lambda_max(Lambda^-1) = {lam_inv_max:.3g}; eta = 0 fails for every kappa > 0")
    return rows


def stability_margin(kind: str, controller: dict, plant: dict) -> float:
    """Largest real part of the eigenvalues of the continuous closed loop
    linearized about the origin (y_ref = 0; for ADSC theta_hat frozen at the
    true theta). Negative: locally stable."""
    from .linearization import max_real_eigenvalue
    p = {k: plant[k] for k in ("I", "J", "K", "Mgl")}
    tau = controller["filter_time_constants"]
    if kind == "dsc":
        if len(set(tau)) != 1:
            raise ValueError("the DSC linearization takes one common tau")
        return max_real_eigenvalue("dsc", **p, c=controller["surface_gains"], tau=tau[0])
    if kind == "adsc":
        return max_real_eigenvalue("adsc", **p, k=controller["observer_gains"],
                                   l=controller["surface_gains"], tau=list(tau))
    raise ValueError(f"no linearization for controller kind {kind!r}")


def tau_margin(kind: str, controller: dict, plant: dict, max_factor: float = 1000.0) -> float | None:
    """Largest common factor by which all filter constants can be multiplied
    (or, if the loop is unstable, the factor < 1 they must be multiplied by)
    with the linearized loop still stable; None if no factor in
    [1/max_factor, max_factor] is stable."""
    def margin(f):
        c = dict(controller)
        c["filter_time_constants"] = [f * t for t in controller["filter_time_constants"]]
        return stability_margin(kind, c, plant)

    lo, hi = 1.0 / max_factor, max_factor
    grid = np.geomspace(lo, hi, 61)
    vals = [margin(f) for f in grid]
    stable = [f for f, v in zip(grid, vals) if v < 0]
    if not stable:
        return None
    # the stable interval containing the smallest stable factor; refine its upper end
    i = int(np.nonzero(np.array(vals) < 0)[0][0])
    while i + 1 < len(grid) and vals[i + 1] < 0:
        i += 1
    if i + 1 == len(grid):
        return float(grid[i])
    a, b = grid[i], grid[i + 1]
    for _ in range(40):
        m = np.sqrt(a * b)
        a, b = (m, b) if margin(m) < 0 else (a, m)
    return float(a)


def check_gains(config) -> dict:
    """Theorem conditions and linearized stability of a configuration, with
    words for each result."""
    from ..config import Config, effective_theta_bounds
    cfg = config if isinstance(config, Config) else Config(config)
    ctrl, plant = cfg.data["controller"], cfg.data["plant"]
    kind = ctrl["kind"]
    out = {"kind": kind, "explanations": []}
    say = out["explanations"].append
    b0 = plant["K"] / (plant["I"] * plant["J"])
    b_max = b0
    ranges = ctrl.get("parameter_ranges")
    bounds = effective_theta_bounds(ctrl)
    if ranges:
        b_max = ranges["K"][1] / (ranges["I"][0] * ranges["J"][0])
    elif bounds:
        b_max = 1.0 / bounds[3][0]
    out["b_max"] = b_max
    if kind == "adsc":
        rows = theorem_conditions(ctrl, plant, b_max)
        out["theorem_conditions"] = rows
        failed = [r["condition"] for r in rows if r["holds"] is False]
        unknown = [r["condition"] for r in rows if r["holds"] is None]
        say(f"Theorem conditions (b_M = {b_max:.4g}, kappa -> 0+): {len(rows) - len(failed) - len(unknown)} hold, "
            f"{len(failed)} fail, {len(unknown)} depend on bounds M_i the paper does not give.")
        for r in rows:
            state = {True: "holds", False: "FAILS", None: "unknown"}[r["holds"]]
            say(f"  {r['condition']}: {r['value']:.4g} vs {r['required']:.4g}: {state}"
                + (f" ({r['note']})" if r["note"] else ""))
        if failed:
            say("  The theorem is a sufficient condition: failing it does not prove instability, but the "
                "paper's guarantee does not apply.")
    if kind in ("dsc", "adsc"):
        m = stability_margin(kind, ctrl, plant) if kind == "adsc" or len(set(ctrl["filter_time_constants"])) == 1 \
            else None
        out["max_real_eigenvalue"] = m
        if m is None:
            say("Linearized stability: the DSC linearization needs one common filter constant.")
        else:
            verdict = "stable" if m < 0 else "UNSTABLE"
            say(f"Linearized closed loop at the origin (y_ref = 0{', theta_hat frozen at theta' if kind == 'adsc' else ''}):"
                f" max Re(eig) = {m:.4g} 1/s: {verdict}"
                + (f" (slowest mode time constant {-1 / m:.3g} s)." if m < 0 else
                   ": the origin is locally unstable, the nonlinear loop diverges from small perturbations."))
            f = tau_margin(kind, ctrl, plant)
            out["tau_factor_margin"] = f
            if f is None:
                say("  No common scaling of the filter constants makes the linearized loop stable.")
            elif m < 0:
                say(f"  The filter constants can grow by a factor {f:.3g} (to "
                    f"{[round(f * t, 5) for t in ctrl['filter_time_constants']]} s) before the linearized loop "
                    "turns unstable.")
            else:
                say(f"  Scaling all filter constants by {f:.3g} or less makes it stable.")
            if kind == "adsc":
                say("  The linearization freezes theta_hat: with adaptation on, the nonlinear loop can diverge "
                    "for filter constants it calls stable; simulate to confirm.")
    elif kind == "lqg":
        import numpy as np

        from .lqg_design import design
        dt = cfg.data["simulation"]["dt"]
        d = design(dt, plant["I"], plant["J"], plant["K"], plant["Mgl"], ctrl["bandwidth"], ctrl["observer_bandwidth"])
        worst = max(float(np.abs(d.closed_loop_eigenvalues(j)).max()) for j in range(len(d.feedback)))
        m = float(np.log(worst) / dt)
        out["max_real_eigenvalue"] = m
        obs = (np.eye(5) - np.outer(d.kalman, np.eye(5)[0])) @ d.phi
        radii = np.sort(np.abs(np.log(np.linalg.eigvals(obs))) / dt)
        say(f"lqg (known nominal model I = {plant['I']:g}, J = {plant['J']:g}, K = {plant['K']:g}, "
            f"Mgl = {plant['Mgl']:g}): plant poles placed on the Butterworth circle of radius "
            f"{ctrl['bandwidth']:g} rad/s; Kalman filter pole radii {', '.join(f'{r:.3g}' for r in radii)} rad/s "
            f"(observer_bandwidth {ctrl['observer_bandwidth']:g}).")
        verdict = "stable" if m < 0 else "UNSTABLE"
        say(f"Sampled loop linearized at the origin (nominal plant, every supervisor rung): spectral radius "
            f"{worst:.6g}, i.e. max Re = {m:.4g} 1/s: {verdict}. The design assumes the nominal model: a plant "
            "off nominal moves these poles (simulate the uncertainty you expect).")
        _lqg_corners(cfg.data, d, out, say)
    elif kind == "dob":
        _check_dob(cfg.data, out, say)
    elif kind == "aof":
        _check_aof(cfg.data, out, say)
    elif kind == "backstepping":
        say("Controller kind backstepping: no filter constants or adaptation to check (e' = M e, exponentially "
            "stable for any c_i > 0 with exact parameters; it reads the full state and the exact model).")
    else:
        say(f"Controller kind {kind}: u = 0 (open loop), nothing to check: the plant's own dynamics "
            "(undamped about its equilibrium) decide.")
    dt = cfg.data["simulation"]["dt"]
    if kind in ("dsc", "adsc"):
        tmin = min(ctrl["filter_time_constants"])
        say(f"Sampling: dt = {dt:g} s, smallest tau = {tmin:g} s ({tmin / dt:.3g} samples); the filters are "
            "discretized exactly for inputs linear between samples, so any tau >= dt is accurate.")
    return out


def _box(ranges):
    from .dob_analysis import box_corners
    return list(box_corners(ranges))


def _lqg_corners(data: dict, d, out: dict, say) -> None:
    """The lqg's fixed filter and feedback (nominal model) with the true plant at each corner of
    parameter_ranges: the sampled loop of dob_analysis (same structure: 5-state filter, u = -F x + d)."""
    from . import dob_analysis as da
    g = dict(phi=d.phi, gu=d.gu, gg=d.gg, F=d.feedback[0], L=d.kalman, sensor=0, dt=d.dt)
    model = (d.I, d.J, d.K, d.Mgl)
    ranges = data["controller"].get("parameter_ranges")
    what = "controller.parameter_ranges"
    if not ranges:   # the lqg needs none; the corners of +-20 % show how far its nominal model carries
        ranges = {k: [0.8 * v, 1.2 * v] for k, v in zip(("I", "J", "K", "Mgl"), model)}
        what = "+-20 % of the nominal I, J, K, Mgl (no parameter_ranges given)"
    worst, where = da.robust_margin(g, model, _box(ranges), lag=0.0,
                                    delay=int(data["plant"].get("measurement_delay", 0)), angles=(0.0,))
    out["corners_max_real_eigenvalue"] = worst
    p, _ = where
    say(f"Over the 16 corners of {what} (the lqg keeps its nominal model): worst max Re = "
        f"{worst:.4g} 1/s at I = {p['I']:.4g}, J = {p['J']:.4g}, K = {p['K']:.4g}, Mgl = {p['Mgl']:.4g}: "
        + ("stable at every corner." if worst < 0 else "UNSTABLE at that corner: the known-model design does not "
           "hold over this box (use aof or dob, flexjoint design)."))


def _check_dob(data: dict, out: dict, say) -> None:
    """Robust stability of the dob's sampled loop over the box corners (docs/dob.md's analysis): 1 ms torque
    lag, the configured delay (at least 2, the issue's scenario), gravity stiffness at 0 and 1 rad; the nominal noise band of u."""
    import math

    from ..config import theta_bounds_from_ranges
    from . import dob_analysis as da
    import numpy as np
    ctrl, plant, dt = data["controller"], data["plant"], data["simulation"]["dt"]
    model = (plant["I"], plant["J"], plant["K"], plant["Mgl"])
    ranges = ctrl.get("parameter_ranges")
    if ranges:
        lo, hi = (np.array(v) for v in zip(*theta_bounds_from_ranges(ranges)))
    else:
        b = ctrl.get("theta_bounds")
        lo, hi = (np.array(v) for v in zip(*b)) if b else (None, None)
    o = ctrl["dob"]
    g = da.gains(model, dt, o["bandwidth"], o["observer_bandwidth"], o["damping"], o["observer_damping"],
                 o["sensor"], lo, hi)
    say(f"dob: feedback Butterworth-2 of radius w_c = {g['wc']:.4g} rad/s, observer Butterworth-3 of radius "
        f"w_o = {g['wo']:.4g} rad/s (elastic pairs at max(w_r, 1.5 w), damping {g['zc']:.3g} / {g['zo']:.3g}); "
        f"resonance {g['wr']:.4g} rad/s, the lowest over the box {g['wrmin']:.4g} rad/s")
    delay = max(2, int(plant.get("measurement_delay", 0)))   # issue 21: 2 samples of delay, 1 ms lag
    plants = _box(ranges) if ranges else [dict(zip(("I", "J", "K", "Mgl"), model))]
    worst, (p, q0) = da.robust_margin(g, model, plants, lag=1e-3, delay=delay, angles=(0.0, 1.0))
    out["max_real_eigenvalue"] = worst
    verdict = "stable at every corner" if worst < 0 else "UNSTABLE"
    say(f"Sampled loop (observer, feedback, 1 ms torque lag, {delay} sample(s) of delay) over the "
        f"{len(plants)} corners of the box x the gravity stiffness at 0 and 1 rad: worst max Re = {worst:.4g} 1/s "
        f"at I = {p['I']:.4g}, J = {p['J']:.4g}, K = {p['K']:.4g}, Mgl = {p['Mgl']:.4g}, q1 = {q0:g} rad: {verdict}.")
    q = 2 * math.pi / plant["encoder_counts_per_rev"] if plant["encoder_counts_per_rev"] else 0.0
    sigma = math.sqrt(plant["measurement_noise_std"] ** 2 + q * q / 12)
    nz = da.u_noise_rms(g, model, dict(zip(("I", "J", "K", "Mgl"), model)), sigma, lag=1e-3, delay=delay, nfreq=600)
    out["u_noise_rms"] = nz
    say(f"Noise band of u (above 20 rad/s) on the nominal plant for the sensor's {sigma:.3g} rad: {nz:.3g} N m"
        + (f" ({100 * nz / ctrl['torque_limit']:.2g} % of the torque limit; issue 21's target 0.5 %)."
           if ctrl.get("torque_limit") else "."))


def _check_aof(data: dict, out: dict, say) -> None:
    """The aof's radii against the plant's scales (no linear model of the adaptive loop as a whole): the
    resonance over the box, the spread of b0 = K / (I J) about the feedback model at the box's centre
    against the pole patterns' tolerances (docs/hardware.md's linear analysis of the error loop), the
    regressor's noise gain."""
    import math
    ctrl, plant = data["controller"], data["plant"]
    a = ctrl["aof"]
    I, J, K = plant["I"], plant["J"], plant["K"]
    ranges = ctrl.get("parameter_ranges") or {"I": [I, I], "J": [J, J], "K": [K, K]}
    res = [math.sqrt(k * (1 / i + 1 / j)) for i in ranges["I"] for j in ranges["J"] for k in ranges["K"]]
    b0 = [k / (i * j) for i in ranges["I"] for j in ranges["J"] for k in ranges["K"]]
    th4 = [i * j / k for i in ranges["I"] for j in ranges["J"] for k in ranges["K"]]
    b0c = 1.0 / math.sqrt(min(th4) * max(th4))   # theta_c starts at the box's geometric centre (aof.hpp 5.)
    lo, hi = min(b0) / b0c, max(b0) / b0c
    out["b0_ratio"] = [lo, hi]
    say(f"aof: resonance sqrt(K (1/I + 1/J)) over the box {min(res):.4g}-{max(res):.4g} rad/s; observer radii "
        f"{a['observer_bandwidth']:g} (window) / {a['identified_observer_bandwidth']:g} (identified) / "
        f"{a['rejection_observer_bandwidth']:g} (rejecting) rad/s, feedback {a['bandwidth']:g} / "
        f"{a['identified_bandwidth']:g} rad/s.")
    ok_window = 0.65 <= lo and hi <= 1.55
    say(f"  b0 = K / (I J) over the box is {lo:.3g}-{hi:.3g} x the feedback model's at the centre: the window's "
        f"binomial poles tolerate 0.65-1.55 (linear analysis of the error loop, docs/hardware.md): "
        + ("inside." if ok_window else "OUTSIDE: the robust window cannot hold every corner (start-up gains and "
           "identification carry it, simulate the corners)."))
    say("  After the identification window the Butterworth patterns tolerate b0 / b0_c only in 0.84-1.15: they "
        "rely on the identified b0_c (within ~7 % measured on the paper plant).")
    if max(res) > 0 and a["identified_observer_bandwidth"] < 1.7 * max(res) and min(res) > 2 * a["identified_bandwidth"]:
        say(f"  The resonance lies above the feedback band: measured on stiff joints (issue 21), the aof holds only "
            f"with an observer radius about 1.7-2.2x the resonance ({1.7 * min(res):.3g}-{2.2 * max(res):.3g} rad/s "
            "here) and then its noise band is large; kind dob (flexjoint design) is meant for such joints.")
    lam = a["regressor_bandwidth"]
    sigma = plant["measurement_noise_std"]
    say(f"  Regressor s^4 F[y] passes the measurement noise with gain lambda^4 = {lam ** 4:.4g} "
        f"({lam ** 4 * sigma:.3g} rad/s^4 for {sigma:g} rad); identification window 15 / lambda = {15 / lam:.3g} s.")


def main(argv=None) -> int:
    import argparse
    import json

    from ..config import Config
    from ..cli import exit_status_help
    from ..config import shipped_names
    p = argparse.ArgumentParser(prog="flexjoint check-gains",
                                description="check a configuration against the paper's theorem conditions and "
                                            "the linearized stability margin. The configuration is validated by "
                                            "the C library first (dt, tau >= dt, K > 0, Hurwitz observer gains, "
                                            "...), exactly as `flexjoint simulate` would: a rejected one exits 2.",
                                epilog=exit_status_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", nargs="?", help="TOML file or shipped name (" + ", ".join(shipped_names())
                   + "); default: the paper")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override one key of the configuration, e.g. --set controller.filter_time_constants="
                        "[0.005,0.005,0.005] or --set plant.K=30; the value is parsed as TOML (bare words are "
                        "strings); repeatable, applied in order")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    args = p.parse_args(argv)
    result = check_gains(Config.load(args.config, args.overrides))
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print("\n".join(result["explanations"]))
    m = result.get("max_real_eigenvalue")
    return 3 if (m is not None and m >= 0) else 0
