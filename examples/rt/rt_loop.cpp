// flexjoint Linux real-time loop (issue 8): a preset's controller (default
// the shipped hardware controller, kind aof; --preset recommended: the
// practical ADSC) in a periodic thread with absolute deadlines, against a
// plant simulated in real time in a second thread.
//
//   fj_rt_loop [--preset NAME] [--duration S] [--rate HZ] [--fifo] [--priority N]
//              [--x0 RAD] [--settle S] [--out PREFIX]
//
// The controller is the library's controller-only C API (fj_config_preset,
// fj_ctrl_* in a static buffer: rt_controller.hpp), as a firmware would use
// it; the loop applies the preset's start-up transition to y_d = sin t and
// passes y_d^(0..4).
// Controller thread: wakes at t0 + k/rate + offset (clock_nanosleep,
// CLOCK_MONOTONIC, TIMER_ABSTIME: deadlines never drift), reads the latest
// encoder sample, steps the controller, writes the torque. Plant thread: the
// joint of fw_loop.hpp (RK4, double) advanced in real time at 4x the control
// rate with whatever torque is in the mailbox at each sub-step; every 4th
// sub-step it publishes the encoder reading (noise 1e-4 rad, 65536
// counts/rev). They exchange through two lock-free single-slot mailboxes
// (mailbox.hpp): the controller never blocks on the plant and vice versa.
// The controller wakes a half sub-step after the sample, so with a step well
// under that the torque computed from y_k acts from t_k + 1/(4 rate) on.
//
// mlockall(MCL_CURRENT | MCL_FUTURE) and pre-faulted memory; SCHED_FIFO with
// --fifo (falls back to SCHED_OTHER with a message when not permitted). All
// buffers are allocated before the loop starts; the loop does not allocate.
//
// At the end: wake-up latency (actual wake time - deadline) and step time
// (wake -> torque written) as p50/p90/p99/p99.9/max and a histogram, plus the
// tracking error, in PREFIX.json and PREFIX.txt. Exit 0 when the run tracks
// (max |q1 - y_d| < 0.01 rad for t >= settle, no non-finite torque, no
// controller fault), 1 when it does not, 2 for bad arguments.
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "fw_loop.hpp"  // the plant and the encoder (firmware/cortex-m)
#include "mailbox.hpp"
#include "rt_controller.hpp"

namespace {

constexpr int kPlantSubsteps = 4;
constexpr double kTrackLimit = 0.01;  // rad
constexpr std::int64_t kMaxCatchUp = 100;  // controller steps after a long stall

struct Options {
  std::string preset = "hardware";  ///< a name of fj_preset_at
  int32_t preset_id = FJ_PRESET_HARDWARE;
  double duration = 30.0;
  double rate = 1000.0;
  bool fifo = false;
  int priority = 80;
  double x0 = 0.5;
  double settle = 3.0;
  std::string out = "rt_loop";
  std::string trace;  ///< optional CSV of every sample
};

struct EncoderMsg {
  std::int64_t k;  ///< sample index: y was read at t0 + k / rate
  double y;
};
struct TorqueMsg {
  std::int64_t k;  ///< the sample u was computed from
  double u;
};

std::int64_t now_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ts;
}
/// Timer slack 1 ns for the calling thread (SCHED_OTHER threads get 50 us by
/// default, which would show up as wake-up latency).
void tighten_timer_slack() noexcept { (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL); }

void sleep_until(std::int64_t deadline_ns) noexcept {
  const timespec ts = to_timespec(deadline_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

[[noreturn]] void usage_error(const char* what) {
  std::fprintf(stderr,
               "fj_rt_loop: %s (usage: fj_rt_loop [--preset NAME] [--duration S] [--rate HZ] [--fifo] [--priority 1..99] "
               "[--x0 RAD] [--settle S] [--out PREFIX] [--trace FILE])\n",
               what);
  std::exit(2);
}

double parse_number(const char* flag, const char* text, double lo, double hi) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || errno != 0 || !std::isfinite(v) || v < lo || v > hi) {
    char msg[160];
    std::snprintf(msg, sizeof(msg), "%s must be a number in [%g, %g] (got '%s')", flag, lo, hi, text);
    usage_error(msg);
  }
  return v;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* flag) -> const char* {
      if (i + 1 >= argc) {
        char msg[96];
        std::snprintf(msg, sizeof(msg), "%s needs a value", flag);
        usage_error(msg);
      }
      return argv[++i];
    };
    if (a == "--preset") {
      o.preset = value("--preset");
      if (fj_preset_find(o.preset.c_str(), &o.preset_id) != FJ_OK) {
        char msg[160];
        std::snprintf(msg, sizeof(msg), "--preset: no preset '%s' (hardware, recommended, lqg, default)", o.preset.c_str());
        usage_error(msg);
      }
    } else if (a == "--duration") {
      o.duration = parse_number("--duration", value("--duration"), 0.01, 3600.0);
    } else if (a == "--rate") {
      o.rate = parse_number("--rate", value("--rate"), 10.0, 20000.0);
    } else if (a == "--fifo") {
      o.fifo = true;
    } else if (a == "--priority") {
      o.priority = static_cast<int>(parse_number("--priority", value("--priority"), 1.0, 99.0));
    } else if (a == "--x0") {
      o.x0 = parse_number("--x0", value("--x0"), -3.2, 3.2);
    } else if (a == "--settle") {
      o.settle = parse_number("--settle", value("--settle"), 0.0, 3600.0);
    } else if (a == "--out") {
      o.out = value("--out");
      if (o.out.empty()) usage_error("--out must not be empty");
    } else if (a == "--trace") {
      o.trace = value("--trace");
      if (o.trace.empty()) usage_error("--trace must not be empty");
    } else if (a == "-h" || a == "--help") {
      std::printf(
          "fj_rt_loop: a flexjoint preset's controller in a real-time loop against a real-time simulated joint\n"
          "  --preset NAME   the controller's configuration (fj_config_preset; default hardware: kind aof;\n"
          "                  recommended: the practical ADSC)\n"
          "  --duration S    run length [s] (default 30)\n"
          "  --rate HZ       control rate (default 1000)\n"
          "  --fifo          SCHED_FIFO for both threads (falls back when not permitted)\n"
          "  --priority N    SCHED_FIFO priority of the controller (default 80; plant N-1)\n"
          "  --x0 RAD        initial link angle (default 0.5)\n"
          "  --settle S      tracking is judged for t >= S (default 3, < duration)\n"
          "  --out PREFIX    writes PREFIX.json and PREFIX.txt (default rt_loop)\n"
          "  --trace FILE    also writes every sample as CSV (k, q1 - y_d, u, y read, sample read, wake, step)\n");
      std::exit(0);
    } else {
      char msg[160];
      std::snprintf(msg, sizeof(msg), "unknown option '%s'", a.c_str());
      usage_error(msg);
    }
  }
  if (o.duration * o.rate < 10.0) usage_error("--duration x --rate must give at least 10 samples");
  if (!(o.settle < o.duration)) usage_error("--settle must be below --duration (the error is judged for t >= settle)");
  return o;
}

/// Scheduling: SCHED_FIFO if asked and permitted; returns the policy used as text.
std::string set_scheduling(std::thread& t, bool fifo, int priority, std::string* note) {
  if (!fifo) return "SCHED_OTHER";
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(t.native_handle(), SCHED_FIFO, &sp);
  if (rc != 0) {
    *note = std::string("SCHED_FIFO priority ") + std::to_string(priority) + " not permitted (" + std::strerror(rc) +
            "; needs CAP_SYS_NICE or an rtprio limit, e.g. ulimit -r 99): running SCHED_OTHER";
    return "SCHED_OTHER (fallback)";
  }
  return "SCHED_FIFO " + std::to_string(priority);
}

struct Percentiles {
  double p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
};
Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto at = [&v](double q) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    return v[std::min(i, v.size() - 1)];
  };
  p.p50 = at(0.50);
  p.p90 = at(0.90);
  p.p99 = at(0.99);
  p.p999 = at(0.999);
  p.max = v.back();
  double s = 0.0;
  for (double x : v) s += x;
  p.mean = s / static_cast<double>(v.size());
  return p;
}

/// Histogram edges in microseconds.
constexpr double kEdgesUs[] = {0, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000};
constexpr int kBins = sizeof(kEdgesUs) / sizeof(kEdgesUs[0]);  // last bin: >= 5000 us
std::vector<long> histogram(const std::vector<double>& us) {
  std::vector<long> h(kBins, 0);
  for (double x : us) {
    int b = kBins - 1;
    for (int i = 1; i < kBins; ++i) {
      if (x < kEdgesUs[i]) {
        b = i - 1;
        break;
      }
    }
    ++h[static_cast<std::size_t>(b)];
  }
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse(argc, argv);
  const double dt = 1.0 / opt.rate;
  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(1e9 / opt.rate));
  const std::int64_t sub_ns = period_ns / kPlantSubsteps;
  const std::int64_t offset_ns = sub_ns / 2;  // controller wakes half a plant sub-step after the sample
  const std::int64_t n = static_cast<std::int64_t>(std::llround(opt.duration * opt.rate));
  const double settle = opt.settle;
  std::vector<std::string> notes;

  // Memory: lock what we have and what we will get, then pre-fault.
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    notes.push_back(std::string("mlockall failed (") + std::strerror(errno) +
                    "): memory not locked, page faults possible (raise ulimit -l)");
  std::vector<double> wake_us(static_cast<std::size_t>(n), 0.0), step_us(static_cast<std::size_t>(n), 0.0);
  std::vector<double> err(static_cast<std::size_t>(n), 0.0), torque(static_cast<std::size_t>(n), 0.0);
  std::vector<double> y_read(static_cast<std::size_t>(n), 0.0);
  std::vector<std::int64_t> k_read(static_cast<std::size_t>(n), -1);

  fjrt::RtController controller;
  char message[256] = {0};
  if (controller.configure(opt.preset_id, dt, message, sizeof(message)) != 0) {
    std::fprintf(stderr, "fj_rt_loop: controller configuration rejected: %s\n", message);
    return 1;
  }

  fjrt::Mailbox<EncoderMsg> encoder_box;
  fjrt::Mailbox<TorqueMsg> torque_box;
  // Both threads run on one time grid from t0, far enough ahead for thread
  // creation, locking their stacks and setting the scheduling policy. (They
  // do not spin waiting for a start flag: two SCHED_FIFO spinners on two
  // cores would starve this thread.)
  const std::int64_t t0_ns = now_ns() + 100000000LL;
  long stale_samples = 0, missed_samples = 0, rejected = 0, overruns = 0, faults = 0, nonfinite = 0, late_torque = 0;
  int first_bad_status = 0;

  std::thread plant_thread([&] {
    tighten_timer_slack();
    fjfw::Plant plant;
    plant.x[0] = opt.x0;
    fjfw::Encoder encoder;
    flexjoint::SineSum reference;
    const double h = dt / kPlantSubsteps;
    double u_held = 0.0;
    std::int64_t last_k_applied = -1;
    for (std::int64_t j = 0; j <= n * kPlantSubsteps; ++j) {
      sleep_until(t0_ns + j * sub_ns);
      if (j > 0) plant.step(u_held, h);
      if (j % kPlantSubsteps == 0 && j / kPlantSubsteps < n) {
        const std::int64_t k = j / kPlantSubsteps;
        encoder_box.publish(EncoderMsg{k, encoder.read(plant.x[0])});
        err[static_cast<std::size_t>(k)] = plant.x[0] - reference.value(static_cast<double>(k) * dt);
      }
      TorqueMsg m;
      if (torque_box.latest(&m)) {
        u_held = m.u;
        // The torque of sample k should arrive by the first sub-step after t_k.
        if (j % kPlantSubsteps == 1 && m.k != j / kPlantSubsteps && m.k != last_k_applied) ++late_torque;
        last_k_applied = m.k;
      }
    }
  });

  std::thread control_thread([&] {
    tighten_timer_slack();
    flexjoint::SineSum reference;
    flexjoint::ReferenceTransition transition;
    flexjoint::Diagnostic diag;
    (void)transition.configure(controller.transition_time(), &diag);  // the preset's reference.transition_time
    std::int64_t last_k = -1;
    double y_last = 0.0, u_last = 0.0;
    for (std::int64_t k = 0; k < n; ++k) {
      const std::int64_t deadline = t0_ns + k * period_ns + offset_ns;
      sleep_until(deadline);
      const std::int64_t woke = now_ns();
      EncoderMsg s{};
      if (!encoder_box.latest(&s)) {
        ++stale_samples;  // the plant has not published yet: hold u = 0
        wake_us[static_cast<std::size_t>(k)] = 1e-3 * static_cast<double>(woke - deadline);
        step_us[static_cast<std::size_t>(k)] = 1e-3 * static_cast<double>(now_ns() - woke);
        continue;
      }
      y_read[static_cast<std::size_t>(k)] = s.y;
      k_read[static_cast<std::size_t>(k)] = s.k;
      if (s.k == last_k) {
        // The plant has not published a new sample (it is late): the
        // controller's discrete time must stay the plant's, so it does not
        // step twice on one sample; the torque already sent stays applied.
        ++stale_samples;
        wake_us[static_cast<std::size_t>(k)] = 1e-3 * static_cast<double>(woke - deadline);
        step_us[static_cast<std::size_t>(k)] = 1e-3 * static_cast<double>(now_ns() - woke);
        torque[static_cast<std::size_t>(k)] = u_last;
        continue;
      }
      // Samples the controller never saw (it woke too late): it is stepped
      // once per missed sample, with y linear between the two readings it has
      // (the K-filters' own assumption between samples), so its state stays
      // aligned with the sample clock. Bounded: at most kMaxCatchUp steps.
      const std::int64_t gap = last_k < 0 ? 0 : s.k - last_k - 1;
      if (gap > 0) missed_samples += gap;
      const std::int64_t first = gap > kMaxCatchUp ? s.k - kMaxCatchUp : (last_k < 0 ? s.k : last_k + 1);
      const bool starting = last_k < 0;
      double u = 0.0;
      for (std::int64_t m = first; m <= s.k; ++m) {
        const double t = static_cast<double>(m) * dt;
        const double w = last_k < 0 || m == s.k ? 1.0 : static_cast<double>(m - last_k) / static_cast<double>(s.k - last_k);
        const double y = last_k < 0 ? s.y : y_last + w * (s.y - y_last);
        double yd[5];
        reference.derivatives(t, 4, yd);
        if (starting && m == first) transition.start(y, yd);  // the first sample the controller sees
        transition.apply(t, 4, yd);
        const int status = controller.step(y, yd, &u);
        if (status == FJ_MEASUREMENT_REJECTED) {
          ++rejected;  // implausible reading: the controller held u (a status, not a fault)
        } else if (status != FJ_OK) {
          ++faults;
          if (first_bad_status == 0) first_bad_status = status;
        }
      }
      last_k = s.k;
      y_last = s.y;
      if (!std::isfinite(u)) {
        ++nonfinite;
        u = 0.0;
      }
      u_last = u;
      torque_box.publish(TorqueMsg{s.k, u});
      const std::int64_t done = now_ns();
      wake_us[static_cast<std::size_t>(k)] = 1e-3 * static_cast<double>(woke - deadline);
      step_us[static_cast<std::size_t>(k)] = 1e-3 * static_cast<double>(done - woke);
      torque[static_cast<std::size_t>(k)] = u;
      if (done - deadline > period_ns) ++overruns;
    }
  });

  std::string note;
  const std::string policy = set_scheduling(control_thread, opt.fifo, opt.priority, &note);
  if (!note.empty()) {
    std::fprintf(stderr, "fj_rt_loop: %s\n", note.c_str());
    notes.push_back(note);
  }
  std::string plant_note;
  (void)set_scheduling(plant_thread, opt.fifo && note.empty(), std::max(1, opt.priority - 1), &plant_note);
  for (const std::string& m : notes)
    if (m.rfind("mlockall", 0) == 0) std::fprintf(stderr, "fj_rt_loop: %s\n", m.c_str());

  if (now_ns() > t0_ns) notes.push_back("start-up took longer than 100 ms: the first samples are late");
  control_thread.join();
  plant_thread.join();

  // ---- results ----
  double max_err = 0.0, sum_sq = 0.0, max_u = 0.0;
  long n_after = 0;
  for (std::int64_t k = 0; k < n; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    max_u = std::max(max_u, std::fabs(torque[i]));
    if (static_cast<double>(k) * dt >= settle - 1e-9) {
      max_err = std::max(max_err, std::fabs(err[i]));
      sum_sq += err[i] * err[i];
      ++n_after;
    }
  }
  const double rms_err = n_after > 0 ? std::sqrt(sum_sq / static_cast<double>(n_after)) : 0.0;
  const bool tracks = std::isfinite(max_err) && max_err < kTrackLimit && nonfinite == 0 && faults == 0;
  const Percentiles wl = percentiles(wake_us), st = percentiles(step_us);
  const std::vector<long> wh = histogram(wake_us), sh = histogram(step_us);

  const std::string json_path = opt.out + ".json", txt_path = opt.out + ".txt";
  FILE* js = std::fopen(json_path.c_str(), "w");
  FILE* tx = std::fopen(txt_path.c_str(), "w");
  if (js == nullptr || tx == nullptr) {
    std::fprintf(stderr, "fj_rt_loop: cannot write %s / %s: %s\n", json_path.c_str(), txt_path.c_str(),
                 std::strerror(errno));
    return 1;
  }
  auto jp = [js](const char* name, const Percentiles& p, const std::vector<long>& h, bool last) {
    std::fprintf(js,
                 "  \"%s\": {\"p50\": %.3f, \"p90\": %.3f, \"p99\": %.3f, \"p99_9\": %.3f, \"max\": %.3f, "
                 "\"mean\": %.3f, \"histogram\": [",
                 name, p.p50, p.p90, p.p99, p.p999, p.max, p.mean);
    for (int b = 0; b < kBins; ++b) {
      char to[32] = "null";
      if (b + 1 < kBins) std::snprintf(to, sizeof(to), "%g", kEdgesUs[b + 1]);
      std::fprintf(js, "%s{\"from_us\": %g, \"to_us\": %s, \"count\": %ld}", b ? ", " : "", kEdgesUs[b], to,
                   h[static_cast<std::size_t>(b)]);
    }
    std::fprintf(js, "]}%s\n", last ? "" : ",");
  };
  std::fprintf(js, "{\n  \"program\": \"fj_rt_loop\",\n  \"controller\": \"%s\",\n", fjrt::RtController::kName);
  std::fprintf(js, "  \"preset\": \"%s\",\n  \"kind\": \"%s\",\n  \"transition_time_s\": %g,\n", opt.preset.c_str(),
               controller.kind(), controller.transition_time());
  std::fprintf(js, "  \"mailbox\": \"lock-free single-slot seqlock (examples/rt/mailbox.hpp), one per direction\",\n");
  std::fprintf(js, "  \"duration_s\": %g,\n  \"rate_hz\": %g,\n  \"samples\": %lld,\n  \"scheduling\": \"%s\",\n",
               opt.duration, opt.rate, static_cast<long long>(n), policy.c_str());
  std::fprintf(js, "  \"mlockall\": %s,\n", notes.empty() || notes[0].rfind("mlockall", 0) != 0 ? "true" : "false");
  std::fprintf(js, "  \"plant_substeps\": %d,\n  \"controller_offset_us\": %.1f,\n", kPlantSubsteps,
               1e-3 * static_cast<double>(offset_ns));
  std::fprintf(js, "  \"units\": \"microseconds\",\n");
  jp("wakeup_latency_us", wl, wh, false);
  jp("step_time_us", st, sh, false);
  std::fprintf(js,
               "  \"overruns\": %ld,\n  \"stale_samples\": %ld,\n  \"missed_samples\": %ld,\n  \"late_torque\": %ld,\n  \"controller_faults\": %ld,\n"
               "  \"first_fault_status\": %d,\n  \"measurements_rejected\": %ld,\n  \"nonfinite_u\": %ld,\n",
               overruns, stale_samples, missed_samples, late_torque, faults, first_bad_status, rejected, nonfinite);
  std::fprintf(js,
               "  \"tracking\": {\"settle_s\": %g, \"max_abs_error_rad\": %.6g, \"rms_error_rad\": %.6g, "
               "\"max_abs_u_nm\": %.6g, \"limit_rad\": %g, \"tracks\": %s},\n",
               settle, max_err, rms_err, max_u, kTrackLimit, tracks ? "true" : "false");
  std::fprintf(js, "  \"notes\": [");
  for (std::size_t i = 0; i < notes.size(); ++i) std::fprintf(js, "%s\"%s\"", i ? ", " : "", notes[i].c_str());
  std::fprintf(js, "]\n}\n");
  std::fclose(js);

  std::fprintf(tx, "fj_rt_loop: %g s at %g Hz (%lld samples), %s, controller %s, preset %s (kind %s)\n", opt.duration,
               opt.rate, static_cast<long long>(n), policy.c_str(), fjrt::RtController::kName, opt.preset.c_str(),
               controller.kind());
  for (const std::string& m : notes) std::fprintf(tx, "note: %s\n", m.c_str());
  std::fprintf(tx, "%-22s %9s %9s %9s %9s %9s %9s\n", "[us]", "p50", "p90", "p99", "p99.9", "max", "mean");
  std::fprintf(tx, "%-22s %9.2f %9.2f %9.2f %9.2f %9.2f %9.2f\n", "wake-up latency", wl.p50, wl.p90, wl.p99, wl.p999,
               wl.max, wl.mean);
  std::fprintf(tx, "%-22s %9.2f %9.2f %9.2f %9.2f %9.2f %9.2f\n", "step time", st.p50, st.p90, st.p99, st.p999,
               st.max, st.mean);
  std::fprintf(tx, "histogram [us)          wake-up      step\n");
  for (int b = 0; b < kBins; ++b) {
    char range[40];
    if (b + 1 < kBins)
      std::snprintf(range, sizeof(range), "%g..%g", kEdgesUs[b], kEdgesUs[b + 1]);
    else
      std::snprintf(range, sizeof(range), ">= %g", kEdgesUs[b]);
    std::fprintf(tx, "  %-18s %10ld %9ld\n", range, wh[static_cast<std::size_t>(b)], sh[static_cast<std::size_t>(b)]);
  }
  std::fprintf(tx,
               "overruns (torque later than one period): %ld, stale samples (plant late): %ld, missed samples "
               "(controller late, caught up): %ld, late torque: %ld\n",
               overruns, stale_samples, missed_samples, late_torque);
  std::fprintf(tx, "tracking for t >= %g s: max |q1 - y_d| = %.4g rad, rms = %.4g rad, max |u| = %.4g N m -> %s\n",
               settle, max_err, rms_err, max_u, tracks ? "tracks within 0.01 rad" : "DOES NOT TRACK");
  std::fprintf(tx, "controller faults: %ld, measurements rejected: %ld, non-finite u: %ld\n", faults, rejected,
               nonfinite);
  std::fclose(tx);

  if (!opt.trace.empty()) {
    FILE* tr = std::fopen(opt.trace.c_str(), "w");
    if (tr == nullptr) {
      std::fprintf(stderr, "fj_rt_loop: cannot write %s: %s\n", opt.trace.c_str(), std::strerror(errno));
      return 1;
    }
    std::fprintf(tr, "k,error_rad,u_nm,y_read_rad,sample_read,wakeup_latency_us,step_time_us\n");
    for (std::int64_t k = 0; k < n; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      std::fprintf(tr, "%lld,%.9g,%.9g,%.9g,%lld,%.3f,%.3f\n", static_cast<long long>(k), err[i], torque[i], y_read[i],
                   static_cast<long long>(k_read[i]), wake_us[i], step_us[i]);
    }
    std::fclose(tr);
  }

  // The readable report on stdout too.
  if (FILE* again = std::fopen(txt_path.c_str(), "r")) {
    char line[256];
    while (std::fgets(line, sizeof(line), again) != nullptr) std::fputs(line, stdout);
    std::fclose(again);
  }
  std::printf("wrote %s and %s\n", json_path.c_str(), txt_path.c_str());
  return tracks ? 0 : 1;
}
