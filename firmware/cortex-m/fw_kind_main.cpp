// flexjoint firmware link check (issue 23 item 3), Cortex-M4F target (QEMU
// mps2-an386): one image per controller kind, FJ_FW_KIND the kind's adapter
// of controller.hpp (BacksteppingKind, DscKind, AdscKind, AofKind, LqgKind,
// DobKind), in double (soft double on the M4F). The image configures the kind
// with its defaults on the nominal plant and steps it kFwKindSteps times
// against the firmware's plant (fw_loop.hpp, RK4), reference
// y_d = 0.5 + 0.2 sin t with its derivatives. scripts/ci/fw_link_check.sh reads
// the ELF's symbols (no malloc, _sbrk, operator new, __cxa_allocate_exception)
// and runs it: exit status 0 when configure and every step return ok and
// every u is finite.
#include <cmath>
#include <cstddef>
#include <cstdio>

#include "flexjoint/controller.hpp"
#include "fw_loop.hpp"
#include "semihosting.hpp"

#ifndef FJ_FW_KIND
#error "FJ_FW_KIND: the kind adapter to build (AofKind, LqgKind, ...)"
#endif
#ifndef FJ_FW_KIND_NAME
#error "FJ_FW_KIND_NAME: the kind's configuration value (\"aof\", ...)"
#endif

extern "C" std::size_t fw_stack_high_water(void);
extern "C" void fw_stack_repaint(void);

namespace {
constexpr int kFwKindSteps = 2000;  ///< 2 s at 1 kHz
using Kind = flexjoint::detail::FJ_FW_KIND;
Kind g_kind;  // static memory: no heap, not on the stack
flexjoint::ControllerSetup g_setup;

void put_line(const char* s) {
  fjfw::semihost_write(s);
  fjfw::semihost_write("\n");
}

bool kind_of(const char* name, flexjoint::ControllerKind* out) {
  using flexjoint::ControllerKind;
  struct Row {
    const char* name;
    ControllerKind kind;
  };
  static const Row rows[] = {{"backstepping", ControllerKind::backstepping}, {"dsc", ControllerKind::dsc},
                             {"adsc", ControllerKind::adsc}, {"aof", ControllerKind::aof},
                             {"lqg", ControllerKind::lqg}, {"dob", ControllerKind::dob}};
  for (const Row& r : rows) {
    const char* a = r.name;
    const char* b = name;
    while (*a != '\0' && *a == *b) ++a, ++b;
    if (*a == '\0' && *b == '\0') {
      *out = r.kind;
      return true;
    }
  }
  return false;
}
}  // namespace

/// Called by the start-up code (startup.cpp) once memory is set up.
extern "C" int fw_main() {
  char line[256];
  put_line("fjfw link check kind=" FJ_FW_KIND_NAME " scalar=double");
  if (!kind_of(FJ_FW_KIND_NAME, &g_setup.controller.kind)) {
    put_line("FAIL unknown kind " FJ_FW_KIND_NAME);
    return 1;
  }
  g_setup.dt = fjfw::kDt;
  // The model is the nominal plant (I = J = 1, K = 40, Mgl = 5, the plant of fw_loop.hpp); theta_hat(0)
  // its theta and the box of +-35 % ranges of I, J, K, Mgl (the adaptive kinds need finite bounds).
  {
    const flexjoint::Vec4 th = flexjoint::CanonicalParams::from_plant(g_setup.model).theta();
    const double lo = 0.65, hi = 1.35;
    g_setup.controller.theta0 = th;
    g_setup.controller.theta_min = flexjoint::Vec4(th(0) * lo, th(1) * lo * lo / hi, th(2) * lo, th(3) * lo * lo / hi);
    g_setup.controller.theta_max = flexjoint::Vec4(th(0) * hi, th(1) * hi * hi / lo, th(2) * hi, th(3) * hi * hi / lo);
    g_setup.controller.torque_limit = 20.0;
  }
  flexjoint::Diagnostic diag;
  const flexjoint::Status cs = g_kind.configure(g_setup, &diag);
  const std::size_t stack_configure = fw_stack_high_water();
  fw_stack_repaint();
  if (cs != flexjoint::Status::ok) {
    std::snprintf(line, sizeof(line), "FAIL configure status %d: %.200s", static_cast<int>(cs), diag.message);
    put_line(line);
    return 1;
  }
  g_kind.reset();
  fjfw::Plant plant;
  flexjoint::ControllerInput in;
  int bad_status = 0, nonfinite = 0;
  double max_abs_u = 0.0;
  const double limit = g_setup.controller.torque_limit;
  for (int k = 0; k < kFwKindSteps; ++k) {
    const double t = k * fjfw::kDt;
    const double s = std::sin(t), c = std::cos(t);
    const double yd[5] = {0.5 + 0.2 * s, 0.2 * c, -0.2 * s, -0.2 * c, 0.2 * s};
    for (int i = 0; i < 5; ++i) in.yd[i] = yd[i];
    in.y = plant.x[0];
    in.y_motor = plant.x[2];
    in.x = flexjoint::Vec4(plant.x[0], plant.x[1], plant.x[2], plant.x[3]);
    double u = 0.0;
    const flexjoint::Status st = g_kind.step(in, &u);
    if (st != flexjoint::Status::ok) ++bad_status;
    if (!std::isfinite(u)) {
      ++nonfinite;
      u = 0.0;
    }
    if (!Kind::kClampsItself) u = std::fmax(-limit, std::fmin(limit, u));
    max_abs_u = std::fmax(max_abs_u, std::fabs(u));
    plant.step(u, fjfw::kDt);
  }
  const std::size_t stack_steps = fw_stack_high_water();
  const bool ok = bad_status == 0 && nonfinite == 0 && std::isfinite(plant.x[0]);
  std::snprintf(line, sizeof(line),
                "kind=%s steps=%d bad_status=%d nonfinite=%d max|u|=%.4g q1_end=%.4g stack_configure=%u "
                "stack_steps=%u object_bytes=%u",
                FJ_FW_KIND_NAME, kFwKindSteps, bad_status, nonfinite, max_abs_u, plant.x[0],
                static_cast<unsigned>(stack_configure), static_cast<unsigned>(stack_steps),
                static_cast<unsigned>(sizeof(g_kind)));
  put_line(line);
  put_line(ok ? "PASS kind " FJ_FW_KIND_NAME " configures and steps without heap"
              : "FAIL kind " FJ_FW_KIND_NAME " does not step cleanly");
  return ok ? 0 : 1;
}
