"""Issue 22's comparison (python/tests/verification/blackbox.py, docs/identification.md "Against a black box and
the aof's estimator"): the grey box (flexjoint.identify) simulates held-out data better than an N4SID black box
of orders 2, 4 and 6 fitted to the same estimation part; and the conversion of the aof's theta to (I, J, K, Mgl)
inverts the library's own forward map."""
import math

import numpy as np
import pytest

import flexjoint
from flexjoint.config import theta_bounds_from_ranges

from verification import blackbox as B
from verification import ident_logs as L


def _theta_of_the_library(p):
    """theta of (I, J, K, Mgl) as the C library maps parameter ranges to the theta box (fj_theta_box): a box of
    zero width is the point. Independent of blackbox.py's physical_to_theta."""
    box = theta_bounds_from_ranges({k: [p[k], p[k]] for k in ("I", "J", "K", "Mgl")})
    lo, hi = np.array(box).T
    assert np.allclose(lo, hi, rtol=1e-15, atol=0)
    return lo


def test_theta_to_physical_inverts_the_library_forward_map():
    rng = np.random.default_rng(7)
    cases = [dict(I=1.0, J=1.0, K=40.0, Mgl=5.0), dict(I=0.8, J=0.4, K=400.0, Mgl=8.0)]
    cases += [dict(I=rng.uniform(0.01, 5), J=rng.uniform(0.01, 5), K=rng.uniform(1, 2000), Mgl=rng.uniform(0.1, 50))
              for _ in range(50)]
    for p in cases:
        theta = _theta_of_the_library(p)
        back = B.theta_to_physical(theta)
        for k in ("I", "J", "K", "Mgl"):
            assert back[k] == pytest.approx(p[k], rel=1e-12), (p, k, back)
        # and blackbox's own forward map is the library's
        assert np.allclose(B.physical_to_theta(**p), theta, rtol=1e-14, atol=0)


def test_theta_to_physical_refuses_a_horizontal_joint():
    """Mgl = 0: theta holds I + J and I J / K only; I, J, K are not separable (a clear error, not a number)."""
    theta = _theta_of_the_library(dict(I=0.05, J=0.02, K=20.0, Mgl=0.0))
    assert theta[1] == 0.0 and theta[2] == 0.0
    with pytest.raises(ValueError, match="not separable"):
        B.theta_to_physical(theta)


def test_the_theta_of_the_aof_controller_is_the_forward_map():
    """The aof reports theta_hat in the same parametrization: started at theta0 = theta(truth) in a box around it,
    after one sample at rest (filters at rest: no information) theta_hat is still theta0, which theta_to_physical
    maps back to the truth."""
    cfg = flexjoint.config.load_toml("hardware")
    p = dict(I=1.0, J=1.0, K=40.0, Mgl=5.0)
    cfg["controller"]["theta0"] = B.physical_to_theta(**p).tolist()
    ctrl = flexjoint.Controller(cfg)
    ctrl.step(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    back = B.theta_to_physical(ctrl.theta_hat)
    for k in p:
        assert back[k] == pytest.approx(p[k], rel=1e-3)


@pytest.mark.slow   # 54 s at load 10 on 2 cores (identify, the N4SID selection, nfoursid's pandas/matplotlib import)
def test_grey_box_simulates_held_out_data_better_than_n4sid():
    """One 20 s log of the independent rig (ident_logs.make_log: the paper plant with friction, 24-line multisine,
    noise 1e-4 rad, 65536 counts/rev): the grey box's held-out NRMSE is below every N4SID order's, on the same
    held-out windows and samples."""
    pytest.importorskip("nfoursid")
    pytest.importorskip("pandas")
    log = L.make_log(L.PAPER, duration=20.0, seed=1)
    rows = B.run_case("paper", log=log, aof=False, method="equation-error")   # what "auto" keeps on this log
    grey = rows[0]
    assert grey["model"].startswith("grey box") and math.isfinite(grey["nrmse"]), grey
    n4 = [r for r in rows if r["model"].startswith("N4SID")]
    assert [r["model"] for r in n4] == [f"N4SID order {o}" for o in B.ORDERS]
    for r in n4:
        assert not math.isnan(r["nrmse"]), r          # a model was fitted and validated
        assert grey["nrmse"] < r["nrmse"], (grey, r)
    # the grey box fits the right model: held-out NRMSE well below 2 % (docs: 0.1-0.3 %)
    assert grey["nrmse"] < 0.02
