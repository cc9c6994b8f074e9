"""The controller's reference of a configuration, as flexjoint.simulate feeds
it: y_d = sum A sin(w t + p) and its derivatives, plus the start-up transition
(reference.transition_time T > 0) from the first measured q1 at rest, the
library's formula (signals.hpp ReferenceTransition, mirrored in sampled.py)."""
from __future__ import annotations

import numpy as np

from ..config import Config


def reference_derivatives(cfg: Config, t, order: int, y0: float | None = None) -> np.ndarray:
    """(order + 1, N) array: rows y_d, y_d', ..., y_d^(order) at times t. y0:
    the first measured q1; with reference.transition_time > 0 the reference
    starts at y0 with zero slope and joins y_d with time constant T (None: no
    transition)."""
    ref = cfg.data["reference"]
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.zeros((order + 1, t.size))
    for a, w, p in zip(ref["amplitudes"], ref["frequencies"], ref["phases"]):
        arg = w * t + p
        s, c = a * np.sin(arg), a * np.cos(arg)
        for j in range(order + 1):
            out[j] += (w ** j) * (s, c, -s, -c)[j % 4]
    T = float(ref["transition_time"])
    if y0 is not None and T > 0.0:
        yd0 = reference_derivatives(cfg, [0.0], 1)[:, 0]
        e0, e1 = float(y0) - yd0[0], -yd0[1]
        s = t / T
        decay = np.where(s > 700.0, 0.0, np.exp(-np.minimum(s, 700.0)))
        scale = 1.0
        for m in range(order + 1):
            out[m] += scale * decay * (e0 * (1.0 + s - m) + e1 * T * (s - m))
            scale *= -1.0 / T
    return out
