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
    from . import reference
    p = {k: plant[k] for k in ("I", "J", "K", "Mgl")}
    tau = controller["filter_time_constants"]
    if kind == "dsc":
        if len(set(tau)) != 1:
            raise ValueError("the DSC linearization takes one common tau")
        return reference.max_real_eigenvalue("dsc", **p, c=controller["surface_gains"], tau=tau[0])
    if kind == "adsc":
        return reference.max_real_eigenvalue("adsc", **p, k=controller["observer_gains"],
                                             l=controller["surface_gains"], tau=list(tau))
    raise ValueError(f"no linearization for controller kind {kind!r}")
