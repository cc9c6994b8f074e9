"""The paper's figures (Fig. 4-9) and the stability map, from runs."""
from __future__ import annotations

import json
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REF_STYLE = dict(color="k", ls="--", lw=1.0)


def _valid(run):
    n = max(int(run["n_valid"]), 1)
    return slice(0, n)


def _yd_dot(run, t):
    ref = json.loads(str(run["config"]))["reference"]
    out = np.zeros_like(t)
    for a, w, p in zip(ref["amplitudes"], ref["frequencies"], ref["phases"]):
        out += a * w * np.cos(w * t + p)
    return out


def _mark_stop(axes, run):
    d = float(run["diverged_at"])
    if np.isfinite(d):
        for ax in axes:
            ax.axvline(d, color="r", lw=0.8, ls=":")
        axes[0].annotate(f"diverged at t = {d:.3g} s", xy=(d, 0.02), xycoords=("data", "axes fraction"),
                         xytext=(-4, 4), textcoords="offset points", ha="right", color="r", fontsize=8)


def _legend(ax, ncol=3):
    """Legend above the axes, outside the data area (never on a trace)."""
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=ncol, fontsize=8, frameon=False,
              borderaxespad=0.1, handlelength=2.0, columnspacing=1.2)


def _symlog(ax, linthresh, peak):
    """Symlog y axis whose ticks never crowd: 0 and +-10^k for the first and last decade above
    linthresh (and a middle one when the span is wide), the linear region one decade wide, no minor ticks."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    ax.set_yscale("symlog", linthresh=linthresh, linscale=1.0)
    k0 = int(np.ceil(np.log10(linthresh)))
    k1 = int(np.ceil(np.log10(max(peak, linthresh * 1.01))))
    ks = sorted({k0, k1} | ({(k0 + k1) // 2} if k1 - k0 >= 4 else set()))  # at most 3 decades a side
    pos = [10.0 ** k for k in ks]
    ticks = [-v for v in reversed(pos)] + [0.0] + pos
    ax.yaxis.set_major_locator(FixedLocator(ticks))
    ax.yaxis.set_minor_locator(NullLocator())

    def fmt(v, _pos):
        if v == 0:
            return "0"
        k = int(round(np.log10(abs(v))))
        return ("-" if v < 0 else "") + (f"{abs(v):g}" if -1 <= k <= 3 else f"1e{k}")

    ax.yaxis.set_major_formatter(FuncFormatter(fmt))


def _finish(fig, title, caption, path):
    fig.suptitle(title, fontsize=11)
    if caption:
        fig.text(0.01, 0.005, "\n".join(textwrap.wrap(caption, 150)), fontsize=7.5, va="bottom", ha="left")
        fig.tight_layout(rect=(0, 0.02 + 0.012 * (1 + len(caption) // 150), 1, 0.97))
    else:
        fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def observer_figures(run, z_true, path_states, path_errors, caption=""):
    """Fig. 4 (z and z_hat) and Fig. 5 (z~ = z - z_hat)."""
    v = _valid(run)
    t, zh, z = run["t"][v], run["z_hat"][v], z_true[v]
    units = ["rad", "rad/s", "rad/s^2", "rad/s^3"]  # z3 = y'' + a1 y + a2 sin y, z4 = z3'
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(t, z[:, i], label=f"z{i + 1} (true)", **REF_STYLE)
        ax.plot(t, zh[:, i], label=f"z_hat{i + 1} (K-filters)", lw=1.2)
        ax.set_ylabel(f"z{i + 1} [{units[i]}]")
        _legend(ax)
    axes[-1].set_xlabel("time t [s]")
    _finish(fig, "Fig. 4: K-state observer, u = sin t, known parameters", caption, path_states)
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(t, z[:, i] - zh[:, i], lw=1.2, label=f"z~{i + 1} = z{i + 1} - z_hat{i + 1}")
        ax.axhline(0.0, **REF_STYLE)
        ax.set_ylabel(f"z~{i + 1} [{units[i]}]")
        _legend(ax)
    axes[-1].set_xlabel("time t [s]")
    _finish(fig, "Fig. 5: K-observer error, u = sin t, known parameters", caption, path_errors)


def tracking_figure(run, path, title, caption="", velocity=True, zoom=None):
    """Angle (and rate) tracking with errors, and the input; `zoom` = (t0, t1)
    adds a panel of the input over that window (the paper's Fig. 7c)."""
    v = _valid(run)
    t, x, yd, u = run["t"][v], run["x"][v], run["y_ref"][v], run["u"][v]
    rows = (4 if velocity else 2) + 1 + (1 if zoom else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(8, 1.75 * rows + 0.8), sharex=zoom is None)
    ax = axes[0]
    ax.plot(t, yd, label="y_d = reference", **REF_STYLE)
    ax.plot(t, x[:, 0], lw=1.2, label="q1 (joint angle)")
    ax.set_ylabel("angle [rad]")
    _legend(ax)
    ax = axes[1]
    ax.plot(t, x[:, 0] - yd, lw=1.2, label="q1 - y_d")
    ax.axhline(0.0, **REF_STYLE)
    ax.set_ylabel("angle error [rad]")
    _legend(ax)
    i = 2
    if velocity:
        ydd = _yd_dot(run, t)
        ax = axes[2]
        ax.plot(t, ydd, label="y_d' = reference rate", **REF_STYLE)
        ax.plot(t, x[:, 1], lw=1.2, label="q1' (joint rate)")
        ax.set_ylabel("rate [rad/s]")
        _legend(ax)
        ax = axes[3]
        ax.plot(t, x[:, 1] - ydd, lw=1.2, label="q1' - y_d'")
        ax.axhline(0.0, **REF_STYLE)
        ax.set_ylabel("rate error [rad/s]")
        _legend(ax)
        i = 4
    ax = axes[i]
    ax.plot(t, u, lw=1.0, label="u (control torque)")
    ax.set_ylabel("u [N m]")
    _legend(ax)
    peak = np.abs(u).max() if u.size else 0.0
    steady = np.abs(u[t >= 2.0]).max() if (t >= 2.0).any() else peak
    if peak > 20 * max(steady, 1e-9):
        _symlog(ax, max(steady, 1e-3), peak)
        ax.set_ylabel("u [N m] (symlog)")
    track_axes = list(axes[: i + 1])
    if zoom:
        ax = axes[i + 1]
        m = (t >= zoom[0]) & (t <= zoom[1])
        ax.plot(t[m], u[m], lw=1.0, label=f"u, {zoom[0]:g} s <= t <= {zoom[1]:g} s")
        ax.set_ylabel("u [N m]")
        ax.set_xlabel("time t [s]")
        _legend(ax)
        for a in track_axes[1:]:
            a.sharex(track_axes[0])
        if not m.any():
            ax.text(0.5, 0.5, "no samples in this window (the run stopped before)", transform=ax.transAxes,
                    ha="center")
    track_axes[-1].set_xlabel("time t [s]")
    _mark_stop(track_axes, run)
    _finish(fig, title, caption, path)


# theta = [I + J, Mgl J / K, Mgl, I J / K] in physical terms (canonical.hpp)
THETA_UNITS = ("kg m^2", "kg m^2", "N m", "kg m^2 s^2")


def theta_figure(run, theta_true, path, title, caption=""):
    """Fig. 9: (a) theta1, theta2, (b) theta3, theta4, estimates against the true values (dashed)."""
    v = _valid(run)
    t, th = run["t"][v], run["theta_hat"][v]
    fig, axes = plt.subplots(4, 1, figsize=(8, 7.5), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(t, np.full_like(t, theta_true[j]), label=f"theta{j + 1} = {theta_true[j]:g} (true)", **REF_STYLE)
        ax.plot(t, th[:, j], lw=1.2, label=f"theta_hat{j + 1}")
        ax.set_ylabel(f"theta{j + 1} [{THETA_UNITS[j]}]")
        _legend(ax)
    axes[0].set_title("(a) theta1, theta2", fontsize=9, loc="right")
    axes[2].set_title("(b) theta3, theta4", fontsize=9, loc="right")
    axes[-1].set_xlabel("time t [s]")
    _mark_stop(list(axes), run)
    _finish(fig, title, caption, path)


def stability_figure(taus, dsc, adsc, crit, printed_tau, dt, path, caption=""):
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogx(taus, dsc, lw=1.4, label="DSC (full state, known parameters)")
    ax.semilogx(taus, adsc, lw=1.4, label="ADSC with K-filters (theta_hat frozen at theta)")
    ax.axhline(0.0, **REF_STYLE)
    ax.axvline(printed_tau, color="gray", lw=0.8, ls=":")
    # label centred on its line, just above the plot (never beside another line or off the frame)
    ax.annotate(f"printed tau = {printed_tau:g} s", xy=(printed_tau, 1.0), xycoords=("data", "axes fraction"),
                xytext=(0, 2), textcoords="offset points", ha="center", va="bottom", fontsize=8, color="gray")
    for name, value, color in (("DSC", crit.get("dsc"), "C0"), ("ADSC", crit.get("adsc"), "C1")):
        if value:
            ax.axvline(value, color=color, lw=0.8, ls="--")
            ax.annotate(f"{name} critical tau = {value:.3g} s", xy=(value, 0.05 if name == "DSC" else 0.15),
                        xycoords=("data", "axes fraction"), xytext=(3, 0), textcoords="offset points", ha="left",
                        fontsize=8, color=color)
    ax.set_xlabel(f"filter time constant tau [s] (all three equal; dt = {dt:g} s)")
    ax.set_ylabel("max Re(eigenvalue) [1/s]")
    _legend(ax, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    _finish(fig, "Stability map: closed loop linearized about the origin (y_d = 0)", caption, path)


CONTROLLER_STYLE = {"recommended": dict(color="tab:orange", marker="s"), "hardware": dict(color="tab:green", marker="o"),
                    "lqg": dict(color="tab:blue", marker="^")}


def tradeoff_figure(section, path):
    """RMS tracking error vs u HF RMS, one curve per controller as its bandwidth knob is swept (log-log)."""
    fig, ax = plt.subplots(figsize=(7, 4.6))
    for p, label in section["controllers"].items():
        pts = [q for q in section["tradeoff"][p]["points"]
               if q.get("rms_error_10_20") and q.get("u_hf_rms") and q.get("diverged_at") is None]
        if not pts:
            continue
        style = CONTROLLER_STYLE.get(p, {})
        ax.plot([q["u_hf_rms"] for q in pts], [q["rms_error_10_20"] for q in pts], lw=1.2, ms=5,
                label=f"{label} ({section['tradeoff'][p]['knob']})", **style)
        for q in pts:
            ax.annotate(f"x{q['factor']:g}", xy=(q["u_hf_rms"], q["rms_error_10_20"]), xytext=(3, -9),
                        textcoords="offset points", fontsize=6.5, color=style.get("color", "k"))
            if q["factor"] == 1.0:  # the shipped configuration
                ax.plot(q["u_hf_rms"], q["rms_error_10_20"], ms=12, mfc="none", mec=style.get("color", "k"),
                        marker="o", ls="none")
    ax.axhline(2e-4, color="0.4", lw=0.8, ls=":")
    ax.axvline(0.1, color="0.4", lw=0.8, ls=":")
    ax.annotate("targets: RMS e <= 2e-4 rad, u HF <= 0.1 N m", xy=(0.1, 2e-4), xytext=(4, 4),
                textcoords="offset points", fontsize=8, color="0.3")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("u HF RMS over 10..19.5 s [N m]")
    ax.set_ylabel("RMS(q1 - y_d) over 10..20 s [rad]")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")
    _finish(fig, "Noise-performance tradeoff (issue-4 scenario; circled: shipped configuration)",
            "Each point is a 20 s run with the knob scaled; faster = right (more encoder noise in u). "
            "Runs that diverge are left out.", path)


def corners_figure(section, corners, path):
    """max |e| after 5 s at each of the 16 +-30 % corners, per controller (log axis; diverged runs at the top)."""
    fig, ax = plt.subplots(figsize=(10, 4.8))
    prefixes = list(section["controllers"])
    width = 0.8 / max(len(prefixes), 1)
    top = 10.0
    for k, p in enumerate(prefixes):
        c = section["uncertainty"][p]["corners"]
        vals = np.array([top if (d or e is None) else max(e, 1e-6)
                         for e, d in zip(c["max_abs_error_after_5s"], c["diverged"])])
        xs = np.arange(len(vals)) + (k - (len(prefixes) - 1) / 2) * width
        style = CONTROLLER_STYLE.get(p, {})
        ax.bar(xs, vals, width=width, color=style.get("color"), label=section["controllers"][p])
        for x, d in zip(xs, c["diverged"]):
            if d:
                ax.text(x, top, "x", ha="center", va="bottom", fontsize=8, color=style.get("color"))
    ax.axhline(0.01, color="k", lw=0.9, ls="--", label="target 0.01 rad")
    ax.set_yscale("log")
    finite = [e for p in prefixes for e in section["uncertainty"][p]["corners"]["max_abs_error_after_5s"]
              if e is not None and e > 0]
    ax.set_ylim(max(1e-7, 0.3 * min(finite)) if finite else 1e-6, top * 3)
    labels = ["".join("+" if f > 1 else "-" for f in c) for c in corners]
    ax.set_xticks(np.arange(len(corners)))
    ax.set_xticklabels(labels, fontsize=7.5, family="monospace")
    ax.set_xlabel("corner: signs of the I, J, K, Mgl errors (+-30 %)")
    ax.set_ylabel("max abs(q1 - y_d), t >= 5 s [rad]")
    ax.grid(True, axis="y", which="major", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left", ncol=len(prefixes) + 1, bbox_to_anchor=(0.0, 1.0), frameon=False)
    _finish(fig, "Uncertainty: true plant at the 16 corners, controllers configured with the nominal model",
            "Bars at the top edge marked x: the run diverged. Controllers from their shipped configurations, "
            "issue-4 scenario (quantized noisy q1, |u| <= 20 N m).", path)
