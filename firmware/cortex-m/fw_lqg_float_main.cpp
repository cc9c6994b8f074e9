// flexjoint firmware, Cortex-M4F target (QEMU mps2-an386): the float lqg
// (LqgT<float>: configure's numerics in double once, the step in float) in a
// static object with configs/lqg.toml's gains (w = 12, w_o = 14 rad/s,
// |u| <= 20 N m), stepped 10^4 times against the double plant of fw_loop.hpp
// (x(0) = [0.5, 0, 0, 0], unknown to the filter) on y_d = sin t. Prints the
// result through semihosting; exit status 0 when every step returns ok with a
// finite u and the link tracks within 0.01 rad for t >= 3 s.
#include <cmath>
#include <cstddef>
#include <cstdio>

#include "flexjoint/lqg.hpp"
#include "fw_loop.hpp"
#include "semihosting.hpp"

extern "C" std::size_t fw_stack_high_water(void);
extern "C" void fw_stack_repaint(void);

namespace {
constexpr int kSteps = 10000;
flexjoint::LqgT<float> g_law;  // static memory: no heap, not on the stack
flexjoint::ControllerConfig g_config;

void put_line(const char* s) {
  fjfw::semihost_write(s);
  fjfw::semihost_write("\n");
}
}  // namespace

/// Called by the start-up code (startup.cpp) once memory is set up.
extern "C" int fw_main() {
  char line[256];
  g_config.kind = flexjoint::ControllerKind::lqg;
  g_config.torque_limit = 20.0;
  g_config.bandwidth = 12.0;
  g_config.observer_bandwidth = 14.0;
  flexjoint::Diagnostic diag;
  const flexjoint::Status cs = g_law.configure(g_config, flexjoint::PlantParams{}, fjfw::kDt, &diag);
  const std::size_t stack_configure = fw_stack_high_water();
  fw_stack_repaint();
  if (cs != flexjoint::Status::ok) {
    std::snprintf(line, sizeof(line), "FAIL configure status %d: %.200s", static_cast<int>(cs), diag.message);
    put_line(line);
    return 1;
  }
  fjfw::Plant plant;
  int bad = 0;
  float max_u = 0.0f, max_e = 0.0f;
  for (int k = 0; k < kSteps; ++k) {
    const float t = static_cast<float>(k * fjfw::kDt);
    const float s = std::sin(t), c = std::cos(t);
    const float yd[5] = {s, c, -s, -c, s};
    float u = 0.0f;
    if (g_law.step(static_cast<float>(plant.x[0]), yd, &u) != flexjoint::Status::ok || !std::isfinite(u)) {
      ++bad;
      u = 0.0f;
    }
    max_u = std::fmax(max_u, std::fabs(u));
    if (k * fjfw::kDt >= fjfw::kSettleTime) max_e = std::fmax(max_e, std::fabs(static_cast<float>(plant.x[0]) - yd[0]));
    plant.step(static_cast<double>(u), fjfw::kDt);
  }
  const std::size_t stack_steps = fw_stack_high_water();
  const bool ok = bad == 0 && static_cast<double>(max_e) < fjfw::kTrackLimit;
  std::snprintf(line, sizeof(line),
                "lqg float: steps=%d bad=%d max|u|=%.4g max|q1 - y_d|(t >= 3 s)=%.3g stack_configure=%u "
                "stack_steps=%u object_bytes=%u",
                kSteps, bad, static_cast<double>(max_u), static_cast<double>(max_e),
                static_cast<unsigned>(stack_configure), static_cast<unsigned>(stack_steps),
                static_cast<unsigned>(sizeof(g_law)));
  put_line(line);
  put_line(ok ? "PASS float lqg tracks" : "FAIL float lqg");
  return ok ? 0 : 1;
}
