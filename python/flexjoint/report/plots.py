"""Figures of a run (matplotlib, Agg backend: no screen needed)."""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _valid(run):
    n = int(run["n_valid"])
    return slice(0, max(n, 1))


def _legend(ax, ncol=3):
    """Legend above the axes, outside the data area (never on a trace)."""
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=ncol, fontsize=8, frameon=False, borderaxespad=0.1)


def plot_run(run, path, title: str | None = None) -> None:
    """Tracking, error, input and (ADSC) parameter estimates of one run."""
    cfg = json.loads(str(run["config"]))
    kind = cfg["controller"]["kind"]
    v = _valid(run)
    t = run["t"][v]
    x = run["x"][v]
    has_theta = kind == "adsc"
    has_zhat = kind in ("adsc", "open-loop", "lqg")
    rows = 3 + int(has_theta) + 4 * int(has_zhat)
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.0 * rows), sharex=True)
    ax = axes[0]
    ax.plot(t, x[:, 0], label="q1 (link angle)")
    ax.plot(t, run["y_ref"][v], "k--", lw=1, label="y_ref")
    ax.set_ylabel("angle [rad]")
    _legend(ax)
    ax = axes[1]
    ax.plot(t, x[:, 0] - run["y_ref"][v], label="q1 - y_ref")
    ax.axhline(0.0, color="k", ls="--", lw=0.8)
    ax.set_ylabel("error [rad]")
    _legend(ax)
    ax = axes[2]
    ax.plot(t, run["u"][v], label="u")
    ax.set_ylabel("torque u [N m]")
    u_late = run["u"][v][t >= min(2.0, t[-1])]
    if u_late.size and np.isfinite(u_late).all():
        span = max(np.abs(u_late).max() * 1.3, 1e-3)
        if np.abs(run["u"][v]).max() > 5 * span:
            ax.set_ylim(-span, span)
            ax.set_title("input (zoomed to t >= 2 s; the start-up peak is "
                         f"{np.abs(run['u'][v]).max():.3g} N m)", fontsize=9, loc="right")
    _legend(ax)
    i = 3
    if has_zhat:
        from ..model import x_to_z
        p = cfg["plant"]
        z = np.array([x_to_z(xx, p["I"], p["J"], p["K"], p["Mgl"]) for xx in x])
        err = z - run["z_hat"][v]
        # one axis per quantity and unit (z3 = y'' + a1 y + a2 sin y, z4 = z3')
        units = ("rad", "rad/s", "rad/s^2", "rad/s^3")
        late = t >= min(1.0, t[-1])
        for j in range(4):
            ax = axes[i]
            i += 1
            ax.plot(t, err[:, j], lw=1.0, label=f"z{j + 1} - z_hat{j + 1}")
            ax.axhline(0.0, color="k", ls="--", lw=0.8)
            ax.set_ylabel(f"z~{j + 1} [{units[j]}]")
            e_late = err[late, j]
            if e_late.size and np.isfinite(e_late).all() and np.abs(err[:, j]).max() > 5 * np.abs(e_late).max() > 0:
                lim = 1.3 * np.abs(e_late).max()
                ax.set_ylim(-lim, lim)
                ax.set_title(f"zoomed to t >= 1 s (start-up peak {np.abs(err[:, j]).max():.3g} {units[j]})",
                             fontsize=8, loc="right")
            _legend(ax)
    if has_theta:
        ax = axes[i]
        th = run["theta_hat"][v]
        p = cfg["plant"]
        ij = p["I"] * p["J"]
        b0 = p["K"] / ij
        true = np.array([p["K"] * (p["I"] + p["J"]) / ij / b0, p["Mgl"] / p["I"] / b0,
                         p["K"] * p["Mgl"] / ij / b0, 1.0 / b0])
        for j in range(4):
            line, = ax.plot(t, th[:, j] / true[j], label=f"theta_hat{j + 1} / theta{j + 1}")
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.set_ylabel("estimate / true [1]")
        _legend(ax, ncol=4)
    axes[-1].set_xlabel("time t [s]")
    if title is None:
        title = f"flexjoint: {kind}"
        if np.isfinite(run["diverged_at"]):
            title += f" (stopped at t = {float(run['diverged_at']):.3f} s: {run.get('stop_message', '')})"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    # atomically (a temporary file, then a rename): an interrupt or a full disk leaves no partial figure
    from .._io import atomic_write
    try:
        atomic_write(path, lambda fh: fig.savefig(fh, dpi=110, format=Path(path).suffix.lstrip(".").lower()))
    finally:
        plt.close(fig)
