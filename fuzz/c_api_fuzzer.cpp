// libFuzzer harness of the C API (clang -fsanitize=fuzzer,address,undefined;
// built and run by scripts/fuzz.sh).
//
// Input: the bytes of an fj_config after its header (laid over the default
// configuration, so a short input changes only the first fields; the header
// written by fj_config_default is kept, except that an input whose length is a
// multiple of 97 also gets a corrupted header, which every call must refuse),
// then an optional tail: 4 doubles for fj_sim_set_plant_params, 4 doubles of a
// state for fj_x_to_z / fj_z_to_x, then the bytes of the controller section of
// an fj_config (from controller_kind on) for fj_sim_set_controller; what is
// left past the controller section: pieces for fj_sim_set_reference_samples.
// Sequence: create, configure (an existing handle), 200 steps, a batch run,
// set_plant_params, set_controller, more steps, reset; then the controller
// alone (fj_ctrl_*) with the fuzzed dt, plant (as the model) and controller:
// init in caller memory and create on the heap (twins) and a third twin from
// the first one's export data (fj_ctrl_init_exported), 200 steps with
// readings from the bytes, get/set_state, a fuzzed state, a batch run; export
// data with one double and one integer corrupted from the bytes.
// Invariants checked (abort = a finding):
//  - every status is a known code and fj_status_string names it;
//  - a rejected create leaves *out NULL; a rejected configure or setter
//    leaves the handle's configuration byte-identical and its next step equal
//    to the step of an untouched twin;
//  - a step that returns FJ_OK has a finite u and finite x; a stopped run
//    answers FJ_ERR_STOPPED until reset; every fj_ctrl_step's u is finite, also
//    of a controller loaded from corrupted export data (or that is refused);
//  - the exported twin steps bit for bit as the configured controller;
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
  require(st >= FJ_ERR_STOPPED && st <= FJ_MEASUREMENT_REJECTED, "status outside the enum");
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
      if (x == FJ_MEASUREMENT_REJECTED) continue;  // an event, not a stop: u held
      require(x == FJ_DIVERGED || x == FJ_CONTROLLER_FAULT || x == FJ_ERR_STOPPED, "unexpected step status");
      require(fj_sim_step(a, nullptr, 0) == FJ_ERR_STOPPED, "a stopped run must refuse to step");
      require(fj_sim_step(b, nullptr, 0) == FJ_ERR_STOPPED, "a stopped run must refuse to step");
      return false;
    }
  }
  return true;
}

bool same_output(const fj_ctrl_output& a, const fj_ctrl_output& b) {
  auto same = [](const double* x, const double* y, int n) { return std::memcmp(x, y, sizeof(double) * n) == 0; };
  return same(&a.u, &b.u, 1) && a.flags == b.flags && a.status == b.status && same(a.theta_hat, b.theta_hat, 4) &&
         same(a.z_hat, b.z_hat, 4) && same(a.surfaces, b.surfaces, 4);
}

// The controller-only API (fj_ctrl_*) with the fuzzed controller, dt and model: placement and heap
// twins, steps with readings taken from the bytes (NaN, jumps, anything), state round trip, run.
void fuzz_ctrl(const fj_config& cfg, const uint8_t* tail, size_t tail_len) {
  const fj_config cc = cfg;  // the controller reads simulation.dt, plant.I/J/K/Mgl and controller.*
  size_t bytes = 0, align = 0;
  require(fj_ctrl_size(&bytes, &align) == FJ_OK, "ctrl size");
  require(bytes <= FJ_CTRL_STORAGE_BYTES && align <= FJ_CTRL_STORAGE_ALIGN, "ctrl storage bounds");
  alignas(FJ_CTRL_STORAGE_ALIGN) static unsigned char mem[FJ_CTRL_STORAGE_BYTES];
  char err[256];
  fj_ctrl* a = reinterpret_cast<fj_ctrl*>(const_cast<fj_config*>(&cc));  // poison: must be overwritten
  fj_ctrl* b = nullptr;
  const int32_t sa = fj_ctrl_init(mem, sizeof mem, &cc, sizeof cc, &a, err, sizeof err);
  const int32_t sb = fj_ctrl_create(&cc, sizeof cc, &b, nullptr, 0);
  check_status(sa);
  require(sa == sb, "fj_ctrl_init and fj_ctrl_create disagree");
  if (sa != FJ_OK) {
    require(a == nullptr && b == nullptr, "failed ctrl init/create must set *out = NULL");
    // configure of a live default controller with the same config: rejected, nothing changes.
    fj_config def;
    fj_config_default(&def, sizeof def);
    fj_ctrl* c = nullptr;
    require(fj_ctrl_create(&def, sizeof def, &c, nullptr, 0) == FJ_OK, "default ctrl create");
    fj_config before, after;
    fj_ctrl_get_config(c, &before, sizeof before);
    require(fj_ctrl_configure(c, &cc, sizeof cc) < 0, "configure accepted what init rejected");
    fj_ctrl_get_config(c, &after, sizeof after);
    require(std::memcmp(&before, &after, sizeof before) == 0, "rejected ctrl configure changed the config");
    fj_ctrl_destroy(c);
    return;
  }
  // The configure-free twin: a's export data loaded by fj_ctrl_init_exported (steps in lockstep below).
  size_t n_data = 0, n_ints = 0;
  require(fj_ctrl_export_size(a, &n_data, &n_ints) == FJ_OK && n_data >= 1 && n_ints >= 8, "export size");
  std::vector<double> data(n_data);
  std::vector<int64_t> ints(n_ints);
  require(fj_ctrl_export(a, data.data(), n_data, ints.data(), n_ints) == FJ_OK, "export");
  alignas(FJ_CTRL_STORAGE_ALIGN) static unsigned char mem_e[FJ_CTRL_STORAGE_BYTES];
  fj_ctrl* e = nullptr;
  require(fj_ctrl_init_exported(mem_e, sizeof mem_e, &cc, sizeof cc, data.data(), n_data, ints.data(), n_ints, &e,
                                err, sizeof err) == FJ_OK,
          "fj_ctrl_init_exported refused fj_ctrl_export's data of the same config");
  // Corrupted export data (one double and one integer from the bytes): refused with *out = NULL, or a
  // controller whose every step has a known status and a finite u.
  if (tail_len >= sizeof(double) + 3) {
    std::vector<double> bad_data = data;
    std::vector<int64_t> bad_ints = ints;
    double v;
    std::memcpy(&v, tail + 3, sizeof v);
    bad_data[tail[0] % n_data] = v;
    bad_ints[tail[1] % n_ints] ^= static_cast<int64_t>(tail[2]) << (tail[0] % 40);
    alignas(FJ_CTRL_STORAGE_ALIGN) static unsigned char mem_c[FJ_CTRL_STORAGE_BYTES];
    fj_ctrl* c = reinterpret_cast<fj_ctrl*>(mem_e);  // poison: must be overwritten
    const int32_t sc = fj_ctrl_init_exported(mem_c, sizeof mem_c, &cc, sizeof cc, bad_data.data(), n_data,
                                             bad_ints.data(), n_ints, &c, err, sizeof err);
    check_status(sc);
    if (sc != FJ_OK) {
      require(c == nullptr, "a refused fj_ctrl_init_exported must set *out = NULL");
    } else {
      fj_ctrl_input ci;
      fj_ctrl_output co;
      std::memset(&ci, 0, sizeof ci);
      for (int k = 0; k < 50; ++k) {
        ci.y = ci.y_motor = 0.01 * k;
        for (int i = 0; i < 4; ++i) ci.x[i] = 0.01 * k;
        ci.y_ref[0] = 0.02 * k;
        const int32_t r = fj_ctrl_step(c, &ci, sizeof ci, &co, sizeof co);
        check_status(r);
        require(std::isfinite(co.u), "a controller from corrupted export data gave a non-finite u");
        if (r == FJ_CONTROLLER_FAULT) fj_ctrl_reset(c);
      }
      require(fj_ctrl_destroy(c) == FJ_OK, "destroy of an exported controller");
    }
  }
  int32_t order = -1;
  require(fj_ctrl_reference_order(a, &order) == FJ_OK && order >= 0 && order <= 4, "reference order");
  size_t n_state = 0;
  require(fj_ctrl_state_size(a, &n_state) == FJ_OK && n_state <= FJ_CTRL_MAX_STATE, "state size");
  fj_ctrl_input in;
  fj_ctrl_output oa, ob;
  for (int k = 0; k < 200; ++k) {
    const double t = k * (std::isfinite(cc.simulation_dt) ? cc.simulation_dt : 1e-3);
    in.y = 0.5 * std::sin(t);
    for (int i = 0; i < 4; ++i) in.x[i] = 0.5 * std::sin(t + i);
    for (int m = 0; m < 5; ++m) in.y_ref[m] = std::sin(t + m * 1.5707963267948966);
    if (tail_len >= sizeof(double) && (k % 7) == 3) {  // a reading from the bytes: NaN, inf, a jump
      std::memcpy(&in.y, tail, sizeof(double));
      std::memcpy(&in.x[k % 4], tail, sizeof(double));
      tail += sizeof(double);
      tail_len -= sizeof(double);
    }
    const int32_t ra = fj_ctrl_step(a, &in, sizeof in, &oa, sizeof oa);
    const int32_t rb = fj_ctrl_step(b, &in, sizeof in, &ob, sizeof ob);
    check_status(ra);
    require(ra == rb && same_output(oa, ob), "placed and heap controllers disagree");
    fj_ctrl_output oe;
    require(fj_ctrl_step(e, &in, sizeof in, &oe, sizeof oe) == ra && same_output(oa, oe),
            "the exported twin (fj_ctrl_init_exported) and the configured controller disagree");
    require(std::isfinite(oa.u), "fj_ctrl_step gave a non-finite u");
    if (ra == FJ_CONTROLLER_FAULT) {
      require(oa.u == 0.0, "fault: u must be 0");
      fj_ctrl_reset(a);
      fj_ctrl_reset(b);
      fj_ctrl_reset(e);
    }
  }
  require(fj_ctrl_destroy(e) == FJ_OK, "destroy of the exported twin");
  // State round trip: b continues from a's state bit-identically.
  double state[FJ_CTRL_MAX_STATE];
  require(fj_ctrl_get_state(a, state, n_state) == FJ_OK, "get_state");
  require(fj_ctrl_set_state(b, state, n_state) == FJ_OK, "set_state of get_state");
  // A state from the bytes: validated; on failure nothing changes.
  if (tail_len >= n_state * sizeof(double)) {
    double junk[FJ_CTRL_MAX_STATE], again[FJ_CTRL_MAX_STATE];
    std::memcpy(junk, tail, n_state * sizeof(double));
    if (fj_ctrl_set_state(b, junk, n_state) != FJ_OK) {
      require(fj_ctrl_get_state(b, again, n_state) == FJ_OK, "get_state");
      require(std::memcmp(again, state, n_state * sizeof(double)) == 0, "rejected set_state changed the state");
    } else {
      require(fj_ctrl_set_state(b, state, n_state) == FJ_OK, "set_state back");
    }
  }
  for (int k = 0; k < 20; ++k) {
    require(fj_ctrl_step(a, &in, sizeof in, &oa, sizeof oa) == fj_ctrl_step(b, &in, sizeof in, &ob, sizeof ob) &&
                same_output(oa, ob), "state round trip is not bit-identical");
  }
  // Batch replay of 50 samples.
  const size_t n = 50;
  std::vector<double> y(n), x(4 * n), yr(5 * n), u(n), th(4 * n);
  std::vector<int32_t> stat(n), flags(n);
  for (size_t k = 0; k < n; ++k) {
    y[k] = 0.1 * static_cast<double>(k);
    for (int i = 0; i < 4; ++i) x[4 * k + i] = y[k];
    for (int m = 0; m < 5; ++m) yr[5 * k + m] = 0.0;
  }
  fj_ctrl_run_buffers rb;
  std::memset(&rb, 0, sizeof rb);
  rb.y = y.data();
  rb.y_len = n;
  rb.x = x.data();
  rb.x_len = 4 * n;
  rb.y_ref = yr.data();
  rb.y_ref_len = 5 * n;
  rb.y_ref_order = 4;
  rb.u = u.data();
  rb.u_len = n;
  rb.status = stat.data();
  rb.status_len = n;
  rb.flags = flags.data();
  rb.flags_len = n;
  rb.theta_hat = th.data();
  rb.theta_hat_len = 4 * n;
  size_t done = 0;
  const int32_t rr = fj_ctrl_run(a, n, &rb, sizeof rb, &done);
  check_status(rr);
  if (rr >= 0) {
    require(done == n, "run stepped fewer samples");
    for (size_t k = 0; k < n; ++k) require(std::isfinite(u[k]), "fj_ctrl_run gave a non-finite u");
  }
  rb.u_len = n - 1;
  require(fj_ctrl_run(a, n, &rb, sizeof rb, &done) < 0, "short ctrl run buffer accepted");
  require(fj_ctrl_destroy(a) == FJ_OK && fj_ctrl_destroy(b) == FJ_OK, "ctrl destroy");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fj_config cfg;
  require(fj_config_default(&cfg, sizeof cfg) == FJ_OK, "default config");
  constexpr size_t kHeader = offsetof(fj_config, struct_size) + sizeof(uint32_t);
  const size_t n_cfg = size < sizeof cfg - kHeader ? size : sizeof cfg - kHeader;
  std::memcpy(reinterpret_cast<unsigned char*>(&cfg) + kHeader, data, n_cfg);
  const uint8_t* tail = data + n_cfg;
  size_t tail_len = size - n_cfg;
  // Keep the run cheap: at most 20 RK4 sub-steps (the range check itself is fuzzed by the bytes: only
  // valid counts are clamped).
  if (cfg.simulation_plant_substeps > 20 && cfg.simulation_plant_substeps <= 1000) cfg.simulation_plant_substeps = 20;
  if (size > 0 && size % 97 == 0) {  // a header fj_config_default did not write: refused everywhere
    fj_config bad = cfg;
    bad.abi_version ^= data[0] | 1u;
    fj_sim* s = nullptr;
    fj_ctrl* c = nullptr;
    require(fj_sim_create(&bad, sizeof bad, &s, nullptr, 0) == FJ_ERR_ABI_MISMATCH && s == nullptr,
            "a corrupted header was accepted by fj_sim_create");
    require(fj_ctrl_create(&bad, sizeof bad, &c, nullptr, 0) == FJ_ERR_ABI_MISMATCH && c == nullptr,
            "a corrupted header was accepted by fj_ctrl_create");
    require(fj_config_set_double(&bad, sizeof bad, "plant.K", 1.0) == FJ_ERR_ABI_MISMATCH,
            "a corrupted header was accepted by fj_config_set_double");
  }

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
    if (tail_len > 4 * sizeof(double)) {
      tail += 4 * sizeof(double);  // the state
      tail_len -= 4 * sizeof(double);
      fj_config cc;  // a default configuration with the tail laid over its controller section
      fj_config_default(&cc, sizeof cc);
      const size_t from = offsetof(fj_config, controller_kind);
      const size_t used = tail_len < sizeof cc - from ? tail_len : sizeof cc - from;
      std::memcpy(reinterpret_cast<unsigned char*>(&cc) + from, tail, used);
      tail += used;
      tail_len -= used;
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
    if (tail_len > 1 + 2 * sizeof(double)) {
      // reference samples from the rest: one byte for the degree (-1..10: both ends out of range too) and
      // the tolerance's sign, then doubles: breaks first, then the coefficients (a short or long count too)
      const int degree = static_cast<int>(tail[0] % 12) - 1;
      const double tol = (tail[0] & 0x80) ? -1.0 : 1e-6;
      std::vector<double> vals((tail_len - 1) / sizeof(double));
      std::memcpy(vals.data(), tail + 1, vals.size() * sizeof(double));
      const size_t per = degree >= 0 ? static_cast<size_t>(degree) + 1 : 1;
      const size_t n_breaks = vals.size() / (per + 1) + 1;
      const size_t n_coefs = vals.size() - (n_breaks < vals.size() ? n_breaks : vals.size());
      const double* coefs = vals.data() + (n_breaks < vals.size() ? n_breaks : vals.size());
      fj_sim_get_config(a, &before, sizeof before);
      const int32_t ss = fj_sim_set_reference_samples(a, vals.data(), n_breaks, coefs, n_coefs, degree, tol);
      check_status(ss);
      require(fj_sim_set_reference_samples(b, vals.data(), n_breaks, coefs, n_coefs, degree, tol) == ss,
              "set_reference_samples differs between twins");
      if (ss != FJ_OK) {
        fj_sim_get_config(a, &after, sizeof after);
        require(std::memcmp(&before, &after, sizeof before) == 0, "rejected set_reference_samples changed the config");
      }
      step_both(a, b, 50);
    }
    require(fj_sim_reset(a) == FJ_OK && fj_sim_reset(b) == FJ_OK, "reset");
    step_both(a, b, 20);
  }
  fj_sim_destroy(sim);
  fj_sim_destroy(a);
  fj_sim_destroy(b);
  fuzz_ctrl(cfg, data + n_cfg, size - n_cfg);
  return 0;
}
