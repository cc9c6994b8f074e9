/* flexjoint firmware C library check (issue 23 item 3), Cortex-M4F target
 * (QEMU mps2-an386): a C99 program that links the static library
 * flexjoint::firmware (the C API built with -fno-exceptions -fno-rtti, only the
 * kinds of FLEXJOINT_FIRMWARE_KINDS compiled in) and nothing of libstdc++.
 * It places the controller in a static buffer (fj_ctrl_init), configures
 * FJ_FW_KIND_NAME with the defaults, steps it 2000 times against a
 * single-link flexible joint (I = J = 1, K = 40, Mgl = 5, RK4 at 1 kHz) on
 * y_d = 0.5 + 0.2 sin t, and exits 0 when every step is FJ_OK with a finite u.
 * The configure-free path of issue 23 item 2 on the target: the configured
 * controller's fj_ctrl_export data load a second controller with
 * fj_ctrl_init_exported (in its own static buffer), which must give the same u,
 * bit for bit, on every step of the run (the two step in lockstep on the same
 * measurements).
 * Costs: the stack of fj_ctrl_init, of fj_ctrl_init_exported and of the steps
 * (painted stack, startup.cpp; "own": what the call adds to this function's
 * own use, the stack pointer read before it), and their instruction counts from SysTick
 * under QEMU's -icount (virtual time proportional to the instructions
 * executed): ticks per instruction are calibrated in the same run on a loop of
 * known length (subs + bne, 2 instructions per turn), so the figures do not
 * depend on the board's clock or the icount shift. Without -icount the
 * instruction figures are meaningless (printed as such: icount=no).
 * scripts/ci/fw_link_check.sh checks the image's symbols (no malloc, _sbrk,
 * operator new, __cxa_allocate_exception) and runs it (with -icount shift=6). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "flexjoint/c/flexjoint.h"

#ifndef FJ_FW_KIND_NAME
#error "FJ_FW_KIND_NAME: the kind's configuration value (\"aof\", ...)"
#endif

size_t fw_stack_high_water(void);
extern uint32_t __stack_top; /* mps2_an386.ld */
/* Bytes of stack in use at this point of the caller (its frame included): what a call made here adds
   to the high-water mark is fw_stack_high_water() minus this. */
#define FW_STACK_DEPTH(v)                                  \
  do {                                                     \
    char* sp_;                                             \
    __asm__ volatile("mov %0, sp" : "=r"(sp_));            \
    (v) = (size_t)((char*)&__stack_top - sp_);             \
  } while (0)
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
} g_mem __attribute__((aligned(FJ_CTRL_STORAGE_ALIGN))), g_mem_exported __attribute__((aligned(FJ_CTRL_STORAGE_ALIGN)));

/* the export data (fj_ctrl_export; the largest kind, aof, needs 235 doubles and 17 integers) */
enum { kMaxData = 1024, kMaxInts = 64 };
static double g_data[kMaxData];
static int64_t g_ints[kMaxInts];

/* ---- SysTick as an instruction counter (under -icount) ---- */
#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)
static volatile uint32_t g_wraps;
void SysTick_Handler(void); /* startup.cpp's vector table: a weak alias of Default_Handler */
void SysTick_Handler(void) { ++g_wraps; }
static void ticks_start(void) {
  SYST_RVR = 0xFFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = 7u; /* enable, interrupt on wrap, processor clock */
}
static uint64_t ticks_now(void) {
  uint32_t w, v;
  do {
    w = g_wraps;
    v = SYST_CVR;
  } while (w != g_wraps);
  return (uint64_t)w * 0x1000000u + (0xFFFFFFu - v);
}
static __attribute__((noinline)) void spin(uint32_t n) {
  __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc");
}
/* SysTick ticks per instruction: two loops of known length, the difference cancels the call overhead */
static double g_ticks_per_insn;
static void calibrate(void) {
  const uint32_t n1 = 200000u, n2 = 600000u;
  uint64_t t0 = ticks_now();
  spin(n1);
  uint64_t t1 = ticks_now();
  spin(n2);
  uint64_t t2 = ticks_now();
  g_ticks_per_insn = ((double)(t2 - t1) - (double)(t1 - t0)) / (2.0 * (double)(n2 - n1));
}
static double insns(uint64_t ticks) { return g_ticks_per_insn > 0.0 ? (double)ticks / g_ticks_per_insn : -1.0; }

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
  size_t need = 0, align = 0, stack_init, stack_exported, stack_steps, depth, n_data = 0, n_ints = 0;
  int32_t s;
  fj_ctrl* twin = NULL;
  fj_ctrl_output out2;
  int differ = 0;
  uint64_t t0, t_init, t_exported, t_step, t_step_max = 0, t_step_sum = 0;

  /* the nominal plant's theta = [I + J, Mgl J/K, Mgl, I J/K] and the box of +-35 % ranges of I, J, K, Mgl
     (the adaptive kinds need finite bounds) */
  const double theta0[4] = {2.0, 0.125, 5.0, 0.025};
  const double ranges[8] = {0.65, 1.35, 0.65, 1.35, 26.0, 54.0, 3.25, 6.75};
  double box[8];

  put_line("fjfw C library kind=" FJ_FW_KIND_NAME);
  ticks_start();
  calibrate();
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
  fw_stack_repaint();
  FW_STACK_DEPTH(depth);
  t0 = ticks_now();
  s = fj_ctrl_init(g_mem.bytes, sizeof g_mem.bytes, &cfg, sizeof cfg, &ctrl, err, sizeof err);
  t_init = ticks_now() - t0;
  stack_init = fw_stack_high_water();
  if (s != FJ_OK) {
    snprintf(line, sizeof line, "FAIL fj_ctrl_init status %d: %.200s", (int)s, err);
    put_line(line);
    return 1;
  }
  /* the configure-free twin: the data of the configured controller, loaded by fj_ctrl_init_exported */
  if ((s = fj_ctrl_export_size(ctrl, &n_data, &n_ints)) != FJ_OK || n_data > kMaxData || n_ints > kMaxInts ||
      (s = fj_ctrl_export(ctrl, g_data, n_data, g_ints, n_ints)) != FJ_OK) {
    snprintf(line, sizeof line, "FAIL fj_ctrl_export status %d (%u doubles, %u integers)", (int)s, (unsigned)n_data,
             (unsigned)n_ints);
    put_line(line);
    return 1;
  }
  fw_stack_repaint();
  t0 = ticks_now();
  s = fj_ctrl_init_exported(g_mem_exported.bytes, sizeof g_mem_exported.bytes, &cfg, sizeof cfg, g_data, n_data,
                            g_ints, n_ints, &twin, err, sizeof err);
  t_exported = ticks_now() - t0;
  stack_exported = fw_stack_high_water();
  fw_stack_repaint();
  /* from here on: the steps (both controllers') and the test's RK4 */
  if (s != FJ_OK) {
    snprintf(line, sizeof line, "FAIL fj_ctrl_init_exported status %d: %.200s", (int)s, err);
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
    t0 = ticks_now();
    s = fj_ctrl_step(ctrl, &in, sizeof in, &out, sizeof out);
    t_step = ticks_now() - t0;
    t_step_sum += t_step;
    if (t_step > t_step_max) t_step_max = t_step;
    if (s != FJ_OK) ++bad;
    if (fj_ctrl_step(twin, &in, sizeof in, &out2, sizeof out2) != FJ_OK) ++bad;
    if (memcmp(&out.u, &out2.u, sizeof out.u) != 0) ++differ;
    if (!isfinite(out.u)) ++nonfinite;
    if (fabs(out.u) > max_abs_u) max_abs_u = fabs(out.u);
    plant_step(x, isfinite(out.u) ? out.u : 0.0, dt);
  }
  stack_steps = fw_stack_high_water();
  snprintf(line, sizeof line,
           "kind=%s steps=%d bad_status=%d nonfinite=%d max|u|=%.4g q1_end=%.4g stack_init=%u stack_steps=%u "
           "ctrl_bytes=%u",
           FJ_FW_KIND_NAME, kSteps, bad, nonfinite, max_abs_u, x[0], (unsigned)stack_init,
           (unsigned)stack_steps, (unsigned)need);
  put_line(line);
  snprintf(line, sizeof line,
           "cost kind=%s icount=%s insns_init=%.0f insns_init_exported=%.0f insns_step_mean=%.0f insns_step_max=%.0f "
           "own_stack_init=%u own_stack_init_exported=%u own_stack_step=%u export=%u+%u u_differ=%d "
           "ticks_per_insn=%.4f",
           FJ_FW_KIND_NAME, g_ticks_per_insn > 0.0 ? "yes" : "no", insns(t_init), insns(t_exported),
           insns(t_step_sum) / kSteps, insns(t_step_max), (unsigned)(stack_init - depth),
           (unsigned)(stack_exported - depth), (unsigned)(stack_steps - depth), (unsigned)n_data, (unsigned)n_ints,
           differ, g_ticks_per_insn);
  put_line(line);
  if (differ != 0) {
    put_line("FAIL fj_ctrl_init_exported's controller does not give the configured one's u bit for bit");
    return 1;
  }
  if (bad != 0 || nonfinite != 0 || !isfinite(x[0])) {
    put_line("FAIL the C library does not step " FJ_FW_KIND_NAME " cleanly");
    return 1;
  }
  put_line("PASS C library kind " FJ_FW_KIND_NAME " without heap or exceptions");
  return 0;
}
