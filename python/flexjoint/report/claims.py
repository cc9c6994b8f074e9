"""The paper's headline claims (paper notes, "headline claims"), each judged
from the reproduction's metrics. `build_claims(metrics)` is a pure function
of the metrics dictionary: change a metric and the verdict follows.

Verdict rules (TOLERANCE = 25 %):
- "at_most": reproduced if measured <= paper * (1 + TOLERANCE)
- "about":   reproduced if abs(measured - paper) <= TOLERANCE * paper
- "at_least": reproduced if measured >= paper * (1 - TOLERANCE)
- model_error (baselines without the true parameters): reproduced if backstepping
  with a model 30 % off does not settle within 0.01 rad;
- chatter: reproduced if the input's high-frequency RMS exceeds CHATTER_FRACTION of
  its steady amplitude;
- a run shorter than a claim's window (`needs`, s: e.g. the 5-10 s steady
  input needs 10 s) makes it "not measurable", whatever the numbers say;
- a measurement that does not exist (the run diverged, the quantity never
  settles) is "not reproduced"; a claim the paper states too vaguely to
  measure, or that no simulation can test, is "not measurable".
"""
from __future__ import annotations

from typing import Any, Callable

TOLERANCE = 0.25
CHATTER_FRACTION = 0.05  # chatter: high-frequency RMS of u above 5 % of the steady amplitude
VERDICTS = ("reproduced", "not reproduced", "not measurable")


def _fmt(v, unit=""):
    if v is None:
        return "none"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        s = f"{v:.3g}"
    else:
        s = str(v)
    return f"{s} {unit}".strip()


def judge(rule: str, paper: float, measured) -> str:
    if rule == "not_measurable":
        return "not measurable"
    if measured is None:
        return "not reproduced"
    if rule == "at_most":
        return "reproduced" if measured <= paper * (1 + TOLERANCE) else "not reproduced"
    if rule == "about":
        return "reproduced" if abs(measured - paper) <= TOLERANCE * abs(paper) else "not reproduced"
    if rule == "at_least":
        return "reproduced" if measured >= paper * (1 - TOLERANCE) else "not reproduced"
    raise ValueError(rule)


def _get(metrics, scenario, key):
    return metrics.get("scenarios", {}).get(scenario, {}).get(key)


def _ratio(a, b):
    if a is None or b is None or b == 0:
        return None
    return a / b


def _div(metrics, scenario):
    d = _get(metrics, scenario, "diverged_at")
    return f"the printed design diverges at t = {d:.3g} s" if d is not None else None


# Each entry: id, figure, claim text, paper value, unit, rule, measure(metrics) -> (value, why)
Measure = Callable[[dict], "tuple[Any, str]"]


def _observer_time(m):
    v = _get(m, "fig4_observer", "observer_settling_time_1pct")
    pole = m.get("physics", {}).get("observer_slowest_pole")
    return v, f"every z~i within 1 % of its peak from t = {_fmt(v, 's')} (slowest pole of A0: {_fmt(pole, '1/s')})"


def _observer_unit(m):
    whole = _get(m, "fig4_observer", "observer_max_abs_error") or [None] * 4
    late = _get(m, "fig4_observer", "observer_max_abs_error_after_1s") or [None] * 4
    v = None if whole[1] is None else max(whole[1], whole[2])
    return v, (f"the K-filters start at zero while z3(0) = K q1(0)/J, so z~3(0) = z3(0); max abs(z~2), "
               f"abs(z~3) over the run {_fmt(whole[1])}, {_fmt(whole[2])}; after t = 1 s {_fmt(late[1])}, "
               f"{_fmt(late[2])}")


def _bs_time(m):
    v = _get(m, "fig6_backstepping", "settling_time_position_0.01")
    mode = m.get("physics", {}).get("backstepping_slowest_mode")
    return v, (f"with e' = M e exactly, the slowest error mode is {_fmt(mode, '1/s')} for the printed "
               "c = [10 9 6 4] (the paper gives no other gains); settling from 0.5 rad to 0.01 rad takes "
               "several of its time constants")


def _bs_vel(m):
    v = _get(m, "fig6_backstepping", "max_abs_velocity_error")
    return v, "peak of abs(q1' - y_d') during the transient from q1(0) = 0.5 rad"


def _bs_chatter(m):
    v = _get(m, "fig6_backstepping", "u_chatter_rms")
    steady = _get(m, "fig6_backstepping", "max_abs_u_5_10")
    if v is None or steady is None:
        return v, "no measurement", "not reproduced"
    chatters = v > CHATTER_FRACTION * steady
    why = (f"high-frequency RMS of u {_fmt(v, 'N m')} against a steady amplitude of {_fmt(steady, 'N m')} "
           f"(chatter would be > {CHATTER_FRACTION:.0%} of it)")
    if not chatters:
        why = "with analytic alpha_i' the input is smooth: " + why
    return v, why, "reproduced" if chatters else "not reproduced"


def _dsc_vel(m):
    v = _get(m, "fig7_dsc_paper", "max_abs_velocity_error")
    d = _div(m, "fig7_dsc_paper")
    c = _get(m, "fig7_dsc_corrected", "max_abs_velocity_error")
    tau = m.get("corrected", {}).get("dsc_tau")
    if d:
        return None, f"{d}; with tau = {_fmt(tau, 's')} the peak is {_fmt(c, 'rad/s')}"
    return v, f"with tau = {_fmt(tau, 's')}: {_fmt(c, 'rad/s')}"


def _dsc_vel_ratio(m):
    bs = _get(m, "fig6_backstepping", "max_abs_velocity_error")
    paper = _get(m, "fig7_dsc_paper", "max_abs_velocity_error")
    corr = _get(m, "fig7_dsc_corrected", "max_abs_velocity_error")
    d = _div(m, "fig7_dsc_paper")
    r_corr = _ratio(bs, corr)
    if d:
        return None, f"{d}; with the corrected tau, backstepping/DSC = {_fmt(r_corr)}"
    return _ratio(bs, paper), f"corrected tau: {_fmt(r_corr)}"


def _dsc_steady(m):
    v = _get(m, "fig7_dsc_paper", "max_abs_u_5_10")
    d = _div(m, "fig7_dsc_paper")
    c = _get(m, "fig7_dsc_corrected", "max_abs_u_5_10")
    need = m.get("physics", {}).get("steady_input_peak")
    why = (f"corrected tau: {_fmt(c, 'N m')}; tracking sin t needs {_fmt(need, 'N m')} "
           f"(inverse dynamics of eq. 1)")
    if d and (v is None or v > 180 * (1 + TOLERANCE)):
        why = f"{d} (abs(u) over 5-10 s reaches {_fmt(v, 'N m')}); " + why
    return v, why


def _dsc_550(m):
    bs = _get(m, "fig6_backstepping", "max_abs_u_5_10")
    corr = _get(m, "fig7_dsc_corrected", "max_abs_u_5_10")
    need = m.get("physics", {}).get("steady_input_peak")
    r = _ratio(bs, corr)
    return r, (f"both track, so both supply the physical input ({_fmt(need, 'N m')} peak): backstepping "
               f"{_fmt(bs, 'N m')}, DSC {_fmt(corr, 'N m')}; a 550x smaller input could not track")


def _adsc_time(m):
    v = _get(m, "fig8_adsc_paper", "settling_time_position_0.01")
    d = _div(m, "fig8_adsc_paper")
    c = _get(m, "fig8_adsc_corrected", "settling_time_position_0.01")
    tau = m.get("corrected", {}).get("adsc_tau")
    if d:
        return None, f"{d}; with tau = {_fmt(tau, 's')}: {_fmt(c, 's')}"
    return v, f"with tau = {_fmt(tau, 's')}: {_fmt(c, 's')}"


def _adsc_theta(m):
    v = _get(m, "fig8_adsc_paper", "theta_settling_time_10pct")
    d = _div(m, "fig8_adsc_paper")
    c = _get(m, "fig8_adsc_corrected", "theta_settling_time_10pct")
    err = _get(m, "fig8_adsc_corrected", "theta_error_final")
    why = (f"corrected tau: settles {_fmt(c, 's')}, final relative errors {_fmt(err)}: y_d = sin t is one "
           f"frequency, not persistently exciting for 4 parameters, so theta_hat need not converge to theta")
    return (None if d else v), (f"{d}; " if d else "") + why


def _adsc_state(m):
    v = _get(m, "fig8_adsc_paper", "state_estimate_settling_time_5pct")
    d = _div(m, "fig8_adsc_paper")
    c = _get(m, "fig8_adsc_corrected", "state_estimate_settling_time_5pct")
    return (None if d else v), ((f"{d}; " if d else "") +
                                f"corrected tau: z_hat (estimated parameters) within 5 % of range from "
                                f"{_fmt(c, 's')}; it inherits the parameter error")


def _adsc_18(m):
    a = _get(m, "fig8_adsc_corrected", "max_abs_u_5_10")
    dsc = _get(m, "fig7_dsc_corrected", "max_abs_u_5_10")
    bs = _get(m, "fig6_backstepping", "max_abs_u_5_10")
    return _ratio(a, dsc), (f"the paper does not say 1/18 of what; ADSC/DSC = {_fmt(_ratio(a, dsc))}, "
                            f"ADSC/backstepping = {_fmt(_ratio(a, bs))} (steady input 5-10 s, corrected tau)")


def _baselines_fail(m):
    v = _get(m, "backstepping_param_error", "max_abs_position_error_second_half")
    settle = _get(m, "backstepping_param_error", "settling_time_position_0.01")
    outcome = (f"still settles within 0.01 rad at {_fmt(settle, 's')}" if settle is not None else
               f"tracks but does not settle within 0.01 rad (max abs error over the second half "
               f"{_fmt(v, 'rad')})")
    why = ("structural: backstepping and DSC need z1..z4 (the full state) and the parameters, so they "
           "cannot be run from q1 alone; given the full state and a model 30 % off (K, Mgl), "
           f"backstepping {outcome}")
    if v is None:
        return v, why, "not measurable"
    return v, why, "reproduced" if settle is None else "not reproduced"


CLAIMS: list[dict] = [
    dict(id="observer_tracking_time", needs=8, figure="Fig. 4-5", claim="K-state observer tracks the state by about 4 s",
         paper=4.0, unit="s", rule="at_most", measure=_observer_time),
    dict(id="observer_error_one_unit", needs=2, figure="Fig. 5", claim="observer errors of z2, z3 within one unit",
         paper=1.0, unit="", rule="at_most", measure=_observer_unit),
    dict(id="backstepping_tracking_time", needs=1, figure="Fig. 6", claim="backstepping tracks by 0.12 s",
         paper=0.12, unit="s", rule="at_most", measure=_bs_time),
    dict(id="backstepping_velocity_error", needs=1, figure="Fig. 6", claim="backstepping velocity error reaches 7 rad/s",
         paper=7.0, unit="rad/s", rule="about", measure=_bs_vel),
    dict(id="backstepping_chatter", needs=10, figure="Fig. 6b", claim="backstepping input has large chattering",
         paper=None, unit="N m", rule="chatter", measure=_bs_chatter),
    dict(id="dsc_velocity_error", needs=2, figure="Fig. 7", claim="DSC velocity error within 3 rad/s",
         paper=3.0, unit="rad/s", rule="at_most", measure=_dsc_vel),
    dict(id="dsc_velocity_ratio", needs=2, figure="Fig. 6-7", claim="velocity error 1.3 times smaller with DSC",
         paper=1.3, unit="", rule="about", measure=_dsc_vel_ratio),
    dict(id="dsc_steady_input", needs=10, figure="Fig. 7c", claim="DSC steady input within 180 N m",
         paper=180.0, unit="N m", rule="at_most", measure=_dsc_steady),
    dict(id="dsc_steady_input_ratio", needs=10, figure="Fig. 6-7", claim="steady-state input reduced 550 times by DSC",
         paper=550.0, unit="", rule="about", measure=_dsc_550),
    dict(id="adsc_tracking_time", needs=5, figure="Fig. 8", claim="ADSC high-precision tracking by 2.5 s",
         paper=2.5, unit="s", rule="at_most", measure=_adsc_time),
    dict(id="adsc_parameter_convergence", needs=5, figure="Fig. 9", claim="parameter estimates converge by 2.5 s",
         paper=2.5, unit="s", rule="at_most", measure=_adsc_theta),
    dict(id="adsc_state_estimation_time", needs=8, figure="Fig. 8", claim="state estimates converge by 4 s",
         paper=4.0, unit="s", rule="at_most", measure=_adsc_state),
    dict(id="adsc_steady_input_ratio", needs=10, figure="Fig. 8b", claim="ADSC steady-state input 1/18",
         paper=1.0 / 18.0, unit="", rule="not_measurable", measure=_adsc_18),
    dict(id="baselines_fail_without_state", needs=10, figure="sec. 4.2",
         claim="backstepping and DSC cannot control with unknown parameters and only q1",
         paper=None, unit="rad", rule="model_error", measure=_baselines_fail),
]


def build_claims(metrics: dict) -> list[dict]:
    """The claims table: id, figure, claim, paper, measured, unit, verdict, why."""
    rows = []
    duration = metrics.get("duration_s")
    for c in CLAIMS:
        result = c["measure"](metrics)
        measured, why = result[0], result[1]
        verdict = result[2] if len(result) == 3 else judge(c["rule"], c["paper"], measured)
        if duration is not None and duration < c["needs"]:
            # A run shorter than the claim's window cannot show it either way.
            verdict = "not measurable"
            why = f"the runs last {duration:g} s; this claim needs at least {c['needs']:g} s. " + why
        rows.append(dict(id=c["id"], figure=c["figure"], claim=c["claim"], paper=c["paper"], measured=measured,
                         unit=c["unit"], verdict=verdict, why=why))
    return rows
