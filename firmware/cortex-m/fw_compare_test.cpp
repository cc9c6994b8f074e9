// ctest (host): the firmware loop with the float controller tracks within
// 0.01 rad for t >= 3 s, never emits a non-finite u, and stays close to the
// double controller's trajectory. Prints the float/double distance.
#include <cmath>
#include <cstdio>
#include <vector>

#include "fw_loop.hpp"

namespace {
struct Trace {
  std::vector<double> q1, u;
};

template <typename Scalar>
fjfw::Result run_collect(Trace& tr) {
  static flexjoint::AdscT<Scalar> controller;
  tr.q1.assign(fjfw::kSteps, 0.0);
  tr.u.assign(fjfw::kSteps, 0.0);
  flexjoint::Diagnostic diag;
  const fjfw::Result r = fjfw::run(
      controller,
      [&tr](int k, double q1, double u) {
        tr.q1[static_cast<std::size_t>(k)] = q1;
        tr.u[static_cast<std::size_t>(k)] = u;
      },
      &diag);
  if (r.status < 0) std::printf("configure failed: %s\n", diag.message);
  return r;
}
}  // namespace

int main() {
  Trace d, f;
  const fjfw::Result rd = run_collect<double>(d);
  const fjfw::Result rf = run_collect<float>(f);
  double dq_all = 0.0, dq_after = 0.0, du_all = 0.0, du_after = 0.0;
  for (int k = 0; k < fjfw::kSteps; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    const double dq = std::fabs(f.q1[i] - d.q1[i]), du = std::fabs(f.u[i] - d.u[i]);
    dq_all = std::fmax(dq_all, dq);
    du_all = std::fmax(du_all, du);
    if (k * fjfw::kDt >= fjfw::kSettleTime - 1e-9) {
      dq_after = std::fmax(dq_after, dq);
      du_after = std::fmax(du_after, du);
    }
  }
  std::printf("double: max|q1-yd| (t>=3s) %.4g rad, rms %.4g, max|u| %.4g N m, status %d, nonfinite %d\n",
              rd.max_err_after, rd.rms_err_after, rd.max_abs_u, rd.status, rd.nonfinite);
  std::printf("float:  max|q1-yd| (t>=3s) %.4g rad, rms %.4g, max|u| %.4g N m, status %d, nonfinite %d\n",
              rf.max_err_after, rf.rms_err_after, rf.max_abs_u, rf.status, rf.nonfinite);
  std::printf("float vs double: max|dq1| %.3g rad (all), %.3g (t>=3s); max|du| %.3g N m (all), %.3g (t>=3s)\n",
              dq_all, dq_after, du_all, du_after);
  int failures = 0;
  if (!rd.tracks()) {
    std::printf("FAIL: the double controller does not track within %g rad\n", fjfw::kTrackLimit);
    ++failures;
  }
  if (!rf.tracks()) {
    std::printf("FAIL: the float controller does not track within %g rad\n", fjfw::kTrackLimit);
    ++failures;
  }
  if (!(dq_all < fjfw::kTrackLimit)) {
    std::printf("FAIL: the float trajectory is %g rad from the double one (limit %g)\n", dq_all, fjfw::kTrackLimit);
    ++failures;
  }
  std::puts(failures == 0 ? "PASS" : "FAIL");
  return failures == 0 ? 0 : 1;
}
