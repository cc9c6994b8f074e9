// Paired before/after timing of the core (see before_after.sh): each
// workload of both versions is run in alternating blocks of `block` steps,
// `rounds` times; per block ns/step; prints (and writes as JSON) the medians,
// the median of the per-round ratios after/before, and whether both sides
// computed the same numbers (checksum of the first rounds, bit for bit).
//
//   fj_bench_before_after [--rounds N] [--block N] [--json PATH] [workload ...]
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "side.hpp"

namespace {

double now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  long rounds = 200, block = 20001;
  std::string json;
  std::vector<std::string> what;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--rounds" && i + 1 < argc) {
      rounds = std::atol(argv[++i]);
    } else if (a == "--block" && i + 1 < argc) {
      block = std::atol(argv[++i]);
    } else if (a == "--json" && i + 1 < argc) {
      json = argv[++i];
    } else {
      what.push_back(a);
    }
  }
  if (what.empty())
    what = {"adsc_step", "plant_rk4_step", "closed_loop_adsc", "closed_loop_open_loop", "closed_loop_dsc",
            "closed_loop_backstepping"};
  if (rounds < 1 || block < 1) {
    std::fprintf(stderr, "fj_bench_before_after: --rounds and --block must be >= 1\n");
    return 2;
  }
  std::FILE* out = json.empty() ? nullptr : std::fopen(json.c_str(), "w");
  if (out != nullptr) std::fprintf(out, "{\"rounds\": %ld, \"block\": %ld, \"workloads\": [\n", rounds, block);
  std::printf("%-26s %12s %12s %10s %10s\n", "workload (ns/step)", "before", "after", "after/bef", "same bits");
  for (std::size_t w = 0; w < what.size(); ++w) {
    void* b = fj_ba_before_make(what[w].c_str());
    void* a = fj_ba_after_make(what[w].c_str());
    if (b == nullptr || a == nullptr) {
      std::fprintf(stderr, "fj_bench_before_after: unknown workload %s\n", what[w].c_str());
      return 2;
    }
    // Identical work from identical states: the checksums of the first block must agree.
    const double cb = fj_ba_before_run(b, block), ca = fj_ba_after_run(a, block);
    const bool same = std::memcmp(&cb, &ca, sizeof(double)) == 0;
    std::vector<double> tb, ta, ratio;
    for (long r = 0; r < rounds; ++r) {
      double t_b = 0.0, t_a = 0.0;
      for (int side = 0; side < 2; ++side) {
        const bool before_now = (side == 0) == (r % 2 == 0);  // alternate who goes first
        const double t0 = now_ns();
        const volatile double sink = before_now ? fj_ba_before_run(b, block) : fj_ba_after_run(a, block);
        (void)sink;
        const double dt = (now_ns() - t0) / static_cast<double>(block);
        (before_now ? t_b : t_a) = dt;
      }
      tb.push_back(t_b);
      ta.push_back(t_a);
      ratio.push_back(t_a / t_b);
    }
    const double mb = median(tb), ma = median(ta), mr = median(ratio);
    std::printf("%-26s %12.1f %12.1f %10.3f %10s\n", what[w].c_str(), mb, ma, mr, same ? "yes" : "NO");
    if (out != nullptr)
      std::fprintf(out,
                   "  {\"workload\": \"%s\", \"before_ns\": %.2f, \"after_ns\": %.2f, \"ratio_median\": %.4f, "
                   "\"before_min_ns\": %.2f, \"after_min_ns\": %.2f, \"bit_identical\": %s}%s\n",
                   what[w].c_str(), mb, ma, mr, *std::min_element(tb.begin(), tb.end()),
                   *std::min_element(ta.begin(), ta.end()), same ? "true" : "false",
                   w + 1 < what.size() ? "," : "");
    fj_ba_before_destroy(b);
    fj_ba_after_destroy(a);
  }
  if (out != nullptr) {
    std::fprintf(out, "]}\n");
    std::fclose(out);
  }
  return 0;
}
