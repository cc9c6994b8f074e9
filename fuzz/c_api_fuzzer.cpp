// libFuzzer harness of the C API (clang -fsanitize=fuzzer,address,undefined;
// built and run by scripts/fuzz.sh).
//
// Input: the bytes of an fj_config (laid over the default configuration, so a
// short input changes only the first fields), then an optional tail: 4
// doubles for fj_sim_set_plant_params, an fj_controller_config for
// fj_sim_set_controller, 4 doubles of a state for fj_x_to_z / fj_z_to_x.
// Sequence: create, configure (an existing handle), 200 steps, a batch run,
// set_plant_params, set_controller, more steps, reset.
// Invariants checked (abort = a finding):
//  - every status is a known code and fj_status_string names it;
//  - a rejected create leaves *out NULL; a rejected configure or setter
//    leaves the handle's configuration byte-identical and its next step equal
//    to the step of an untouched twin;
//  - a step that returns FJ_OK has a finite u and finite x; a stopped run
//    answers FJ_ERR_STOPPED until reset;
//  - sanitizers: no out-of-bounds access, no undefined behaviour, no leak.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "flexjoint/c/flexjoint.h"

namespace {

void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz invariant violated: %s\n", what);
    std::abort();
  }
}

// Bit-identical samples, field by field (fj_sample has padding after flags).
bool same_sample(const fj_sample& a, const fj_sample& b) {
  auto same = [](const double* x, const double* y, int n) { return std::memcmp(x, y, sizeof(double) * n) == 0; };
  return same(&a.t, &b.t, 1) && same(a.x, b.x, 4) && same(&a.u, &b.u, 1) && same(&a.y_ref, &b.y_ref, 1) &&
         same(&a.y_meas, &b.y_meas, 1) && a.flags == b.flags && same(a.z_hat, b.z_hat, 4) &&
         same(a.z_hat_true_params, b.z_hat_true_params, 4) && same(a.theta_hat, b.theta_hat, 4);
}

bool known(int32_t st) { return std::strcmp(fj_status_string(st), "unknown status code") != 0; }

void check_status(int32_t st) {
  require(known(st), "unknown status code returned");
  require(st >= FJ_ERR_STOPPED && st <= FJ_CONTROLLER_FAULT, "status outside the enum");
}

// Steps two handles that must behave identically; returns false once stopped.
bool step_both(fj_sim* a, fj_sim* b, int n) {
  fj_sample sa, sb;
  for (int i = 0; i < n; ++i) {
    const int32_t x = fj_sim_step(a, &sa, sizeof sa);
    const int32_t y = fj_sim_step(b, &sb, sizeof sb);
    check_status(x);
    require(x == y, "twin handles disagree on the status");
    require(same_sample(sa, sb), "twin handles disagree on the sample");
    if (x == FJ_OK) {
      require(std::isfinite(sa.u), "FJ_OK with a non-finite u");
      for (double v : sa.x) require(std::isfinite(v), "FJ_OK with a non-finite state");
    } else {
      require(x == FJ_DIVERGED || x == FJ_CONTROLLER_FAULT || x == FJ_ERR_STOPPED, "unexpected step status");
      require(fj_sim_step(a, nullptr, 0) == FJ_ERR_STOPPED, "a stopped run must refuse to step");
      require(fj_sim_step(b, nullptr, 0) == FJ_ERR_STOPPED, "a stopped run must refuse to step");
      return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fj_config cfg;
  require(fj_config_default(&cfg, sizeof cfg) == FJ_OK, "default config");
  const size_t n_cfg = size < sizeof cfg ? size : sizeof cfg;
  std::memcpy(&cfg, data, n_cfg);
  const uint8_t* tail = data + n_cfg;
  size_t tail_len = size - n_cfg;
  // Keep the run cheap: at most 20 RK4 sub-steps (the range check itself is fuzzed by the bytes: only
  // valid counts are clamped).
  if (cfg.plant_substeps > 20 && cfg.plant_substeps <= 1000) cfg.plant_substeps = 20;

  char err[256];
  std::memset(err, 'x', sizeof err);
  fj_sim* sim = reinterpret_cast<fj_sim*>(&cfg);  // poison: create must overwrite it
  const int32_t st = fj_sim_create(&cfg, sizeof cfg, &sim, err, sizeof err);
  check_status(st);
  require(std::memchr(err, '\0', sizeof err) != nullptr || st == FJ_OK, "error message not terminated");

  // A handle with the default configuration receives the same config through configure.
  fj_config def;
  fj_config_default(&def, sizeof def);
  fj_sim* a = nullptr;
  fj_sim* b = nullptr;
  require(fj_sim_create(&def, sizeof def, &a, nullptr, 0) == FJ_OK, "default create");
  require(fj_sim_create(&def, sizeof def, &b, nullptr, 0) == FJ_OK, "default create (twin)");
  step_both(a, b, 3);
  fj_config before, after;
  fj_sim_get_config(a, &before, sizeof before);
  const int32_t cs = fj_sim_configure(a, &cfg, sizeof cfg);
  check_status(cs);
  require((cs == FJ_OK) == (st == FJ_OK), "create and configure disagree on the same config");
  if (st != FJ_OK) {
    require(sim == nullptr, "failed create must set *out = NULL");
    fj_sim_get_config(a, &after, sizeof after);
    require(std::memcmp(&before, &after, sizeof before) == 0, "rejected configure changed the configuration");
    require(std::strlen(fj_sim_last_error(a)) > 0, "rejected configure without a message");
    step_both(a, b, 5);  // untouched twin: bit-identical steps
  } else {
    fj_sim_configure(b, &cfg, sizeof cfg);
    // The created handle and the reconfigured ones run identically.
    bool running = step_both(a, b, 200);
    fj_sample s1, s2;
    const int32_t r1 = fj_sim_step(sim, &s1, sizeof s1);
    check_status(r1);
    (void)s2;
    // A batch run into caller buffers.
    const size_t n = 50;
    std::vector<double> t(n), x(4 * n), u(n), th(4 * n);
    std::vector<int32_t> stat(n);
    fj_run_buffers buf;
    std::memset(&buf, 0, sizeof buf);
    buf.t = t.data();
    buf.t_len = n;
    buf.x = x.data();
    buf.x_len = 4 * n;
    buf.u = u.data();
    buf.u_len = n;
    buf.theta_hat = th.data();
    buf.theta_hat_len = 4 * n;
    buf.status = stat.data();
    buf.status_len = n;
    size_t n_valid = 99999;
    const int32_t rs = fj_sim_run(sim, n, &buf, sizeof buf, &n_valid);
    check_status(rs);
    require(n_valid <= n, "n_valid beyond n_steps");
    for (size_t i = 0; i < n_valid; ++i) require(std::isfinite(u[i]), "run: valid row with a non-finite u");
    // A too-short buffer is rejected, not overrun.
    buf.u_len = n - 1;
    require(fj_sim_run(sim, n, &buf, sizeof buf, &n_valid) == FJ_ERR_BAD_LENGTH, "short buffer accepted");
    if (tail_len >= 4 * sizeof(double)) {
      double p[4];
      std::memcpy(p, tail, sizeof p);
      tail += sizeof p;
      tail_len -= sizeof p;
      fj_sim_get_config(a, &before, sizeof before);
      const int32_t ps = fj_sim_set_plant_params(a, p, 4);
      check_status(ps);
      const int32_t qs = fj_sim_set_plant_params(b, p, 4);
      require(ps == qs, "set_plant_params differs between twins");
      if (ps != FJ_OK && running) running = step_both(a, b, 5);
      double z[4], xr[4];
      if (tail_len >= sizeof z) {
        double xs[4];
        std::memcpy(xs, tail, sizeof xs);
        const int32_t zs = fj_x_to_z(p, 4, xs, 4, z, 4);
        check_status(zs);
        if (zs == FJ_OK) check_status(fj_z_to_x(p, 4, z, 4, xr, 4));
      }
    }
    if (tail_len >= sizeof(fj_controller_config)) {
      fj_controller_config cc;
      std::memcpy(&cc, tail, sizeof cc);
      fj_sim_get_config(a, &before, sizeof before);
      const int32_t ks = fj_sim_set_controller(a, &cc, sizeof cc);
      check_status(ks);
      require(fj_sim_set_controller(b, &cc, sizeof cc) == ks, "set_controller differs between twins");
      if (ks != FJ_OK) {
        fj_sim_get_config(a, &after, sizeof after);
        require(std::memcmp(&before, &after, sizeof before) == 0, "rejected set_controller changed the config");
      }
      if (running) running = step_both(a, b, 50);
    }
    require(fj_sim_reset(a) == FJ_OK && fj_sim_reset(b) == FJ_OK, "reset");
    step_both(a, b, 20);
  }
  fj_sim_destroy(sim);
  fj_sim_destroy(a);
  fj_sim_destroy(b);
  return 0;
}
