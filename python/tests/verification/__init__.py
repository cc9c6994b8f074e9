"""Verification references: the equations written again, independently of the C++ core, that
the core's trajectories are checked against in the tests. Beside the tests, not in the installed
package (the tests, the benchmarks' harness bench/harness.py import it as ``verification``).
The pieces the shipped commands need are runtime modules of the package, which these build on:
flexjoint.model (plant, coordinates), flexjoint.report.linearization (the analytic Jacobians of
check-gains and the stability map), flexjoint.report.lqg_design (lqg gains with SciPy),
flexjoint.integrations._measurement (noise, quantizer, delay).

- ``reference``: the paper's plant, K-filters and controllers in NumPy/SciPy (continuous time,
  solve_ivp), with the corrected equations of docs/paper-notes.md;
- ``sampled``: the sampled-data loop of the C++ (zero-order hold, quantizer, measurement noise)
  in NumPy, with its ``simulate_sampled``;
- ``aof``: the adaptive output-feedback controller (aof.hpp) in NumPy;
- ``lqg``: the known-model baseline (lqg.hpp): its design with SciPy's solvers and its loop;
- ``trajectory``: the trajectory generator (trajectory.hpp): the rest-to-rest moves, their
  limits and torque check, quintic-spline samples, and the fixture the C++ tests read.
"""
