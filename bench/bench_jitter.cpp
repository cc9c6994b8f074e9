// flexjoint jitter harness: N closed-loop samples (ClosedLoop::step, the
// sample logged), each timed on its own with CLOCK_MONOTONIC after a warm-up;
// prints and writes (JSON) the percentiles, the counts over 1/10/100 us, the
// heap allocations counted over every step (the allocation counter of
// cpp/tests replaces malloc/new in this program) and sizeof of the state.
//
//   fj_bench_jitter [--samples N] [--warmup N] [--controller adsc|dsc|backstepping|open-loop|all]
//                   [--pin CPU] [--mlock] [--no-log] [--json PATH] [--assert-no-alloc]
//
// The loop runs on without reset (10^6 samples = 1000 s of simulated time);
// if a run ever stopped it would be reset untimed and counted in "resets".
// On a shared VM the maximum is scheduler noise: judge by the percentiles.
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "bench_common.hpp"
#include "fj_bench_build_info.hpp"
#include "flexjoint/flexjoint.hpp"

namespace {

using flexjoint::ControllerKind;
using flexjoint::testing::AllocationGuard;

inline std::int64_t now_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + static_cast<std::int64_t>(ts.tv_nsec);
}

struct Options {
  long samples = 1000000;
  long warmup = 20000;
  std::string controller = "adsc";
  int pin = -1;
  bool mlock = false;
  bool log = true;
  bool assert_no_alloc = false;
  std::string json;
};

struct Result {
  ControllerKind kind = ControllerKind::adsc;
  long samples = 0;
  double p[7] = {0};  // min, p50, p90, p99, p99.9, p99.99, max [ns]
  double mean = 0.0;
  long over_1us = 0, over_10us = 0, over_100us = 0;
  std::size_t allocations = 0;
  long steps_counted = 0;
  long resets = 0;
  long vol_cs = 0, invol_cs = 0;
  int cpu_end = -1;
  double checksum = 0.0;
};

[[noreturn]] void usage(const char* msg) {
  std::fprintf(stderr,
               "fj_bench_jitter: %s\nusage: fj_bench_jitter [--samples N] [--warmup N] "
               "[--controller adsc|dsc|backstepping|open-loop|all] [--pin CPU] [--mlock] [--no-log] "
               "[--json PATH] [--assert-no-alloc]\n",
               msg);
  std::exit(2);
}

long parse_long(const char* s, const char* flag) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || v < 0) {
    std::fprintf(stderr, "fj_bench_jitter: %s needs a non-negative integer (got '%s')\n", flag, s);
    std::exit(2);
  }
  return v;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) usage(("missing value after " + a).c_str());
      return argv[++i];
    };
    if (a == "--samples") {
      o.samples = parse_long(value(), "--samples");
    } else if (a == "--warmup") {
      o.warmup = parse_long(value(), "--warmup");
    } else if (a == "--controller") {
      o.controller = value();
    } else if (a == "--pin") {
      o.pin = static_cast<int>(parse_long(value(), "--pin"));
    } else if (a == "--mlock") {
      o.mlock = true;
    } else if (a == "--no-log") {
      o.log = false;
    } else if (a == "--json") {
      o.json = value();
    } else if (a == "--assert-no-alloc") {
      o.assert_no_alloc = true;
    } else if (a == "--help" || a == "-h") {
      usage("help");
    } else {
      usage(("unknown argument " + a).c_str());
    }
  }
  if (o.samples < 1) usage("--samples must be >= 1");
  return o;
}

bool kind_from(const std::string& s, ControllerKind* k) {
  for (ControllerKind c : {ControllerKind::open_loop, ControllerKind::backstepping, ControllerKind::dsc,
                           ControllerKind::adsc}) {
    if (s == fjbench::kind_name(c)) {
      *k = c;
      return true;
    }
  }
  return false;
}

// Median cost of one timing pair (two clock reads), to read the percentiles against.
double timer_overhead_ns() {
  std::vector<std::int64_t> d(100000);
  for (auto& v : d) {
    const std::int64_t a = now_ns();
    const std::int64_t b = now_ns();
    v = b - a;
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return static_cast<double>(d[d.size() / 2]);
}

double percentile(const std::vector<std::int64_t>& sorted, double q) {
  // Nearest rank.
  const double n = static_cast<double>(sorted.size());
  std::size_t idx = static_cast<std::size_t>(q * n);
  if (idx >= sorted.size()) idx = sorted.size() - 1;
  return static_cast<double>(sorted[idx]);
}

Result run(ControllerKind kind, const Options& o) {
  Result r;
  r.kind = kind;
  r.samples = o.samples;
  flexjoint::ClosedLoop loop;
  flexjoint::Diagnostic diag;
  if (loop.configure(fjbench::scenario(kind), &diag) != flexjoint::Status::ok) {
    std::fprintf(stderr, "fj_bench_jitter: configure: %s\n", diag.message);
    std::exit(1);
  }
  std::vector<std::int64_t> ns(static_cast<std::size_t>(o.samples));
  flexjoint::Sample s;
  flexjoint::Sample* out = o.log ? &s : nullptr;
  rusage ru0{}, ru1{};
  double checksum = 0.0;
  long resets = 0;
  std::size_t allocations = 0;
  {
    AllocationGuard guard;
    for (long i = 0; i < o.warmup; ++i) {
      if (loop.step(out) != flexjoint::Status::ok) {
        loop.reset();
        ++resets;
      }
      checksum += s.u;
    }
    getrusage(RUSAGE_THREAD, &ru0);
    for (long i = 0; i < o.samples; ++i) {
      const std::int64_t t0 = now_ns();
      const flexjoint::Status st = loop.step(out);
      const std::int64_t t1 = now_ns();
      ns[static_cast<std::size_t>(i)] = t1 - t0;
      if (st != flexjoint::Status::ok) {
        loop.reset();
        ++resets;
      }
      checksum += s.u;
    }
    getrusage(RUSAGE_THREAD, &ru1);
    allocations = guard.count();
  }
  r.allocations = allocations;
  r.steps_counted = o.warmup + o.samples;
  r.resets = resets;
  r.checksum = checksum;
  r.vol_cs = ru1.ru_nvcsw - ru0.ru_nvcsw;
  r.invol_cs = ru1.ru_nivcsw - ru0.ru_nivcsw;
  r.cpu_end = sched_getcpu();
  double sum = 0.0;
  for (const std::int64_t v : ns) {
    sum += static_cast<double>(v);
    if (v > 1000) ++r.over_1us;
    if (v > 10000) ++r.over_10us;
    if (v > 100000) ++r.over_100us;
  }
  r.mean = sum / static_cast<double>(ns.size());
  std::sort(ns.begin(), ns.end());
  const double qs[7] = {0.0, 0.5, 0.9, 0.99, 0.999, 0.9999, 1.0};
  for (int j = 0; j < 7; ++j) r.p[j] = percentile(ns, qs[j]);
  return r;
}

void print_sizes(std::FILE* f, const char* indent) {
  std::fprintf(f,
               "%s\"ClosedLoop\": %zu, \"Adsc\": %zu, \"KFilters\": %zu, \"Dsc\": %zu, \"Backstepping\": %zu, "
               "\"Plant\": %zu, \"FirstOrderFilter\": %zu, \"Sample\": %zu, \"SimConfig\": %zu",
               indent, sizeof(flexjoint::ClosedLoop), sizeof(flexjoint::Adsc), sizeof(flexjoint::KFilters),
               sizeof(flexjoint::Dsc), sizeof(flexjoint::Backstepping), sizeof(flexjoint::Plant),
               sizeof(flexjoint::FirstOrderFilter), sizeof(flexjoint::Sample), sizeof(flexjoint::SimConfig));
}

void write_json(std::FILE* f, const Options& o, const std::vector<Result>& rs, double overhead, bool pinned) {
  std::fprintf(f, "{\n  \"tool\": \"fj_bench_jitter\",\n");
  std::fprintf(f, "  \"compiler\": \"%s\",\n  \"build_type\": \"%s\",\n  \"cxx_flags\": \"%s\",\n",
               FJ_BENCH_COMPILER, FJ_BENCH_BUILD_TYPE, FJ_BENCH_CXX_FLAGS);
  std::fprintf(f, "  \"clock\": \"CLOCK_MONOTONIC\",\n  \"timer_overhead_ns_p50\": %.1f,\n", overhead);
  std::fprintf(f, "  \"samples\": %ld,\n  \"warmup\": %ld,\n  \"logging\": %s,\n", o.samples, o.warmup,
               o.log ? "true" : "false");
  std::fprintf(f, "  \"pinned_cpu\": %d,\n  \"mlock\": %s,\n", pinned ? o.pin : -1, o.mlock ? "true" : "false");
  std::fprintf(f, "  \"allocation_counting\": %s,\n",
               flexjoint::testing::allocation_counting_available() ? "true" : "false");
  std::fprintf(f, "  \"sizeof\": {");
  print_sizes(f, "");
  std::fprintf(f, "},\n  \"runs\": [\n");
  for (std::size_t i = 0; i < rs.size(); ++i) {
    const Result& r = rs[i];
    std::fprintf(f,
                 "    {\"controller\": \"%s\", \"samples\": %ld, \"ns\": {\"min\": %.0f, \"p50\": %.0f, \"p90\": %.0f, "
                 "\"p99\": %.0f, \"p99_9\": %.0f, \"p99_99\": %.0f, \"max\": %.0f, \"mean\": %.1f}, "
                 "\"over_1us\": %ld, \"over_10us\": %ld, \"over_100us\": %ld, \"allocations\": %zu, "
                 "\"steps_counted\": %ld, \"allocations_per_step\": %.6g, \"resets\": %ld, "
                 "\"context_switches\": {\"voluntary\": %ld, \"involuntary\": %ld}, \"cpu_end\": %d, "
                 "\"checksum\": %.17g}%s\n",
                 fjbench::kind_name(r.kind), r.samples, r.p[0], r.p[1], r.p[2], r.p[3], r.p[4], r.p[5], r.p[6],
                 r.mean, r.over_1us, r.over_10us, r.over_100us, r.allocations, r.steps_counted,
                 static_cast<double>(r.allocations) / static_cast<double>(r.steps_counted), r.resets, r.vol_cs,
                 r.invol_cs, r.cpu_end, r.checksum, i + 1 < rs.size() ? "," : "");
  }
  std::fprintf(f, "  ]\n}\n");
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  std::vector<ControllerKind> kinds;
  if (o.controller == "all") {
    kinds = {ControllerKind::adsc, ControllerKind::dsc, ControllerKind::backstepping, ControllerKind::open_loop};
  } else {
    ControllerKind k;
    if (!kind_from(o.controller, &k)) usage(("unknown controller " + o.controller).c_str());
    kinds = {k};
  }
  bool pinned = false;
  if (o.pin >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(o.pin, &set);
    if (sched_setaffinity(0, sizeof(set), &set) != 0) {
      std::fprintf(stderr, "fj_bench_jitter: cannot pin to CPU %d: %s (running unpinned)\n", o.pin,
                   std::strerror(errno));
    } else {
      pinned = true;
    }
  }
  if (o.mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    std::fprintf(stderr, "fj_bench_jitter: mlockall failed: %s (continuing)\n", std::strerror(errno));

  const double overhead = timer_overhead_ns();
  std::vector<Result> results;
  for (ControllerKind k : kinds) results.push_back(run(k, o));

  std::printf("fj_bench_jitter: %ld samples after %ld warm-up, %s, logging %s, %s; timer pair %.0f ns\n",
              o.samples, o.warmup, FJ_BENCH_COMPILER, o.log ? "on" : "off",
              pinned ? ("pinned to CPU " + std::to_string(o.pin)).c_str() : "not pinned", overhead);
  std::printf("%-13s %7s %7s %7s %7s %8s %9s %5s %6s %7s %7s\n", "controller", "p50", "p90", "p99", "p99.9",
              "p99.99", "max", ">1us", ">10us", ">100us", "allocs");
  bool alloc_fail = false;
  for (const Result& r : results) {
    std::printf("%-13s %7.0f %7.0f %7.0f %7.0f %8.0f %9.0f %5ld %6ld %7ld %7zu\n", fjbench::kind_name(r.kind),
                r.p[1], r.p[2], r.p[3], r.p[4], r.p[5], r.p[6], r.over_1us, r.over_10us, r.over_100us,
                r.allocations);
    if (r.allocations != 0) alloc_fail = true;
  }
  std::printf("(ns per closed-loop sample, timer included) sizeof: ClosedLoop %zu, Adsc %zu, KFilters %zu B\n",
              sizeof(flexjoint::ClosedLoop), sizeof(flexjoint::Adsc), sizeof(flexjoint::KFilters));
  if (!o.json.empty()) {
    std::FILE* f = std::fopen(o.json.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "fj_bench_jitter: cannot write %s: %s\n", o.json.c_str(), std::strerror(errno));
      return 1;
    }
    write_json(f, o, results, overhead, pinned);
    std::fclose(f);
  }
  if (!flexjoint::testing::allocation_counting_available())
    std::printf("(allocation counting is off in this build: the sanitizer runtime owns malloc)\n");
  if (o.assert_no_alloc && alloc_fail) {
    std::fprintf(stderr, "fj_bench_jitter: FAIL: the closed loop allocated on the heap\n");
    return 1;
  }
  return 0;
}
