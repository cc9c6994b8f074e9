"""The known-model baseline (controller kind "lqg"), written again in NumPy/SciPy.

`design` computes the discretization and the gains from the equations at the top of
cpp/include/flexjoint/lqg.hpp with SciPy (scipy.linalg.expm, solve_discrete_are: a
different solver from the C++ doubling algorithm; it lives in the package as
flexjoint.report.lqg_design because `flexjoint check-gains` uses it); `sampled` runs the
same sampled-data loop in Python. Together they are the independent reference the C++ trajectory is
checked against (tests/test_lqg.py).
"""
from flexjoint.report.lqg_design import LqgDesign, design  # noqa: F401
