// flexjoint firmware test, host build: the same loop (fw_loop.hpp) with the
// controller in double or float, printing what the target prints, so
// scripts/ci/cortex_m.sh can compare the Cortex-M trajectory with both.
//   fj_fw_host --scalar double|float
// Exit 0: tracks within 0.01 rad for t >= 3 s; 1: does not; 2: bad arguments.
#include <cstdio>
#include <cstring>

#include "fw_loop.hpp"

namespace {
template <typename Scalar>
int run_and_print(const char* name) {
  static flexjoint::AdscT<Scalar> controller;
  std::printf("fjfw target=host scalar=%s steps=%d dt=0.001\n", name, fjfw::kSteps);
  flexjoint::Diagnostic diag;
  char line[256];
  const fjfw::Result r = fjfw::run(
      controller,
      [&line](int k, double q1, double u) {
        if (k % fjfw::kTraceEvery != 0) return;
        fjfw::format_trace(k, q1, u, line);
        std::puts(line);
      },
      &diag);
  if (r.status < 0) std::printf("configure failed: %s\n", diag.message);
  fjfw::format_result(r, line);
  std::puts(line);
  std::printf("summary max|q1-yd| (t>=3s) = %.4g rad, rms = %.4g rad, max|u| = %.4g N m, saturated %d\n",
              r.max_err_after, r.rms_err_after, r.max_abs_u, r.saturated);
  std::puts(r.tracks() ? "PASS controller tracks within 0.01 rad" : "FAIL controller does not track");
  return r.tracks() ? 0 : 1;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "--scalar") == 0) {
    if (std::strcmp(argv[2], "double") == 0) return run_and_print<double>("double");
    if (std::strcmp(argv[2], "float") == 0) return run_and_print<float>("float");
  }
  std::fprintf(stderr, "usage: fj_fw_host --scalar double|float\n");
  return 2;
}
