// flexjoint firmware test, Cortex-M4F target (QEMU mps2-an386): the float
// ADSC in a static object, stepped 10^4 times against the double plant of
// fw_loop.hpp; every 10th sample and the result are printed through
// semihosting; exit status 0 when the float build tracks within 0.01 rad
// for t >= 3 s.
#include <cstddef>
#include <cstdio>

#include "fw_loop.hpp"
#include "semihosting.hpp"

extern "C" std::size_t fw_stack_high_water(void);
extern "C" std::size_t fw_stack_size(void);
extern "C" void fw_stack_repaint(void);

namespace {
flexjoint::AdscT<float> g_controller;  // static memory: no heap, not on the stack

void put_line(const char* s) {
  fjfw::semihost_write(s);
  fjfw::semihost_write("\n");
}
}  // namespace

/// Called by the start-up code (startup.cpp) once memory is set up.
extern "C" int fw_main() {
  put_line("fjfw target=cortex-m4f scalar=float steps=10000 dt=0.001");
  flexjoint::Diagnostic diag;
  char line[256];
  // Stack use is measured twice: configure (the K-filter discretization, in
  // double, once at start-up) and the 10^4 control steps alone.
  const int cs = fjfw::configure(g_controller, &diag);
  const std::size_t stack_configure = fw_stack_high_water();
  fw_stack_repaint();
  fjfw::Result r;
  if (cs != 0) {
    r.status = cs;
    put_line("configure failed:");
    put_line(diag.message);
  } else {
    r = fjfw::run_configured(g_controller, [&line](int k, double q1, double u) {
      if (k % fjfw::kTraceEvery != 0) return;
      fjfw::format_trace(k, q1, u, line);
      put_line(line);
    });
  }
  const std::size_t stack_steps = fw_stack_high_water();
  fjfw::format_result(r, line);
  put_line(line);
  // Human-readable summary (the library's own snprintf path, tiny_printf.cpp).
  std::snprintf(line, sizeof(line),
                "summary max|q1-yd| (t>=3s) = %.4g rad, rms = %.4g rad, max|u| = %.4g N m, saturated %d, "
                "stack high-water %u B (configure) / %u B (steps) of %u, controller object %u bytes",
                r.max_err_after, r.rms_err_after, r.max_abs_u, r.saturated, static_cast<unsigned>(stack_configure),
                static_cast<unsigned>(stack_steps), static_cast<unsigned>(fw_stack_size()),
                static_cast<unsigned>(sizeof(g_controller)));
  put_line(line);
  std::snprintf(line, sizeof(line), "stack_high_water=%u", static_cast<unsigned>(stack_configure));
  put_line(line);
  std::snprintf(line, sizeof(line), "stack_high_water_steps=%u", static_cast<unsigned>(stack_steps));
  put_line(line);
  std::snprintf(line, sizeof(line), "controller_bytes=%u", static_cast<unsigned>(sizeof(g_controller)));
  put_line(line);
  put_line(r.tracks() ? "PASS float controller tracks within 0.01 rad" : "FAIL float controller does not track");
  return r.tracks() ? 0 : 1;
}
