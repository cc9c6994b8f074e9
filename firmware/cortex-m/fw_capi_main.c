/* flexjoint firmware C library check (issue 23 item 3), Cortex-M4F target
 * (QEMU mps2-an386): a C99 program that links the static library
 * flexjoint::firmware (the C API built with -fno-exceptions -fno-rtti, only the
 * kinds of FLEXJOINT_FIRMWARE_KINDS compiled in) and nothing of libstdc++.
 * It places the controller in a static buffer (fj_ctrl_init), configures
 * FJ_FW_KIND_NAME with the defaults, steps it 2000 times against a
 * single-link flexible joint (I = J = 1, K = 40, Mgl = 5, RK4 at 1 kHz) on
 * y_d = 0.5 + 0.2 sin t, and exits 0 when every step is FJ_OK with a finite u.
 * scripts/ci/fw_link_check.sh checks the image's symbols (no malloc, _sbrk,
 * operator new, __cxa_allocate_exception) and runs it. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "flexjoint/c/flexjoint.h"

#ifndef FJ_FW_KIND_NAME
#error "FJ_FW_KIND_NAME: the kind's configuration value (\"aof\", ...)"
#endif

size_t fw_stack_high_water(void);
void fw_stack_repaint(void);
int fw_main(void);

static int semihost(int op, const void* arg) {
  register int r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
static void put_line(const char* s) {
  (void)semihost(0x04, s);
  (void)semihost(0x04, "\n");
}

static union {
  unsigned char bytes[FJ_CTRL_STORAGE_BYTES];
  double align;
} g_mem __attribute__((aligned(FJ_CTRL_STORAGE_ALIGN)));

static void plant_f(const double* s, double u, double* d) {
  const double spring = 40.0 * (s[0] - s[2]);
  d[0] = s[1];
  d[1] = -(5.0 * sin(s[0]) + spring);
  d[2] = s[3];
  d[3] = u + spring;
}
static void plant_step(double* x, double u, double h) {
  double k1[4], k2[4], k3[4], k4[4], t[4];
  int i;
  plant_f(x, u, k1);
  for (i = 0; i < 4; ++i) t[i] = x[i] + 0.5 * h * k1[i];
  plant_f(t, u, k2);
  for (i = 0; i < 4; ++i) t[i] = x[i] + 0.5 * h * k2[i];
  plant_f(t, u, k3);
  for (i = 0; i < 4; ++i) t[i] = x[i] + h * k3[i];
  plant_f(t, u, k4);
  for (i = 0; i < 4; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
}

int fw_main(void) {
  enum { kSteps = 2000 };
  const double dt = 1e-3;
  char line[256], err[256];
  fj_config cfg;
  fj_ctrl* ctrl = NULL;
  fj_ctrl_input in;
  fj_ctrl_output out;
  double x[4] = {0.5, 0.0, 0.0, 0.0};
  double max_abs_u = 0.0;
  int bad = 0, nonfinite = 0, k, i;
  size_t need = 0, align = 0, stack_init;
  int32_t s;

  /* the nominal plant's theta = [I + J, Mgl J/K, Mgl, I J/K] and the box of +-35 % ranges of I, J, K, Mgl
     (the adaptive kinds need finite bounds) */
  const double theta0[4] = {2.0, 0.125, 5.0, 0.025};
  const double ranges[8] = {0.65, 1.35, 0.65, 1.35, 26.0, 54.0, 3.25, 6.75};
  double box[8];

  put_line("fjfw C library kind=" FJ_FW_KIND_NAME);
  fj_ctrl_size(&need, &align);
  if ((s = fj_config_default(&cfg, sizeof cfg)) != FJ_OK ||
      (s = fj_config_set_string(&cfg, sizeof cfg, "controller.kind", FJ_FW_KIND_NAME)) != FJ_OK ||
      (s = fj_config_set_double(&cfg, sizeof cfg, "simulation.dt", dt)) != FJ_OK ||
      (s = fj_config_set_double(&cfg, sizeof cfg, "controller.torque_limit", 20.0)) != FJ_OK ||
      (s = fj_theta_box(ranges, 8, box, 8)) != FJ_OK ||
      (s = fj_config_set_doubles(&cfg, sizeof cfg, "controller.theta_bounds", box, 8)) != FJ_OK ||
      (s = fj_config_set_doubles(&cfg, sizeof cfg, "controller.theta0", theta0, 4)) != FJ_OK) {
    snprintf(line, sizeof line, "FAIL config status %d: %s", (int)s, fj_status_string(s));
    put_line(line);
    return 1;
  }
  s = fj_ctrl_init(g_mem.bytes, sizeof g_mem.bytes, &cfg, sizeof cfg, &ctrl, err, sizeof err);
  stack_init = fw_stack_high_water();
  fw_stack_repaint();
  if (s != FJ_OK) {
    snprintf(line, sizeof line, "FAIL fj_ctrl_init status %d: %.200s", (int)s, err);
    put_line(line);
    return 1;
  }
  for (i = 0; i < 4; ++i) in.x[i] = 0.0;
  for (k = 0; k < kSteps; ++k) {
    const double t = k * dt, sn = sin(t), cs = cos(t);
    in.y_ref[0] = 0.5 + 0.2 * sn;
    in.y_ref[1] = 0.2 * cs;
    in.y_ref[2] = -0.2 * sn;
    in.y_ref[3] = -0.2 * cs;
    in.y_ref[4] = 0.2 * sn;
    in.y = x[0];
    in.y_motor = x[2];
    for (i = 0; i < 4; ++i) in.x[i] = x[i];
    s = fj_ctrl_step(ctrl, &in, sizeof in, &out, sizeof out);
    if (s != FJ_OK) ++bad;
    if (!isfinite(out.u)) ++nonfinite;
    if (fabs(out.u) > max_abs_u) max_abs_u = fabs(out.u);
    plant_step(x, isfinite(out.u) ? out.u : 0.0, dt);
  }
  snprintf(line, sizeof line,
           "kind=%s steps=%d bad_status=%d nonfinite=%d max|u|=%.4g q1_end=%.4g stack_init=%u stack_steps=%u "
           "ctrl_bytes=%u",
           FJ_FW_KIND_NAME, kSteps, bad, nonfinite, max_abs_u, x[0], (unsigned)stack_init,
           (unsigned)fw_stack_high_water(), (unsigned)need);
  put_line(line);
  if (bad != 0 || nonfinite != 0 || !isfinite(x[0])) {
    put_line("FAIL the C library does not step " FJ_FW_KIND_NAME " cleanly");
    return 1;
  }
  put_line("PASS C library kind " FJ_FW_KIND_NAME " without heap or exceptions");
  return 0;
}
