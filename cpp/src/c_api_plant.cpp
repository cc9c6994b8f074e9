// flexjoint C API: the plant and its encoders alone (fj_plant_*), for identification and
// experiments. The same Plant and Measurement as the closed loop (closed_loop.hpp), in the same order
// per sample: check the state, measure at t_k, then integrate over [t_k, t_k + dt) with u[k] held.
#include <cmath>
#include <cstring>

#include "c_api_internal.hpp"

using flexjoint::Diagnostic;
using flexjoint::SimConfig;
using flexjoint::Status;

namespace {

fj_plant* live_plant(const fj_plant* h) noexcept {
  return static_cast<fj_plant*>(fjc::lookup_handle(reinterpret_cast<std::uintptr_t>(h), fjc::HandleKind::plant));
}

int32_t resolve(const fj_plant* h, fj_plant** out) noexcept {
  *out = live_plant(h);
  if (*out != nullptr) return FJ_OK;
  return h == nullptr ? FJ_ERR_NULL_POINTER : FJ_ERR_BAD_HANDLE;
}

int32_t record(fj_plant* p, const Diagnostic& d) noexcept {
  p->last_error = d;
  return fjc::code(d.status);
}

int32_t record(fj_plant* p, Status s, const char* message) noexcept {
  p->last_error.status = s;
  std::snprintf(p->last_error.message, sizeof(p->last_error.message), "%s", message);
  return fjc::code(s);
}

void restart(fj_plant* p, const flexjoint::Vec4& x0, double tau0) noexcept {
  p->plant.reset(x0, tau0);
  p->measurement.reset();
  p->k = 0;
  p->stopped = false;
  p->last_error.clear();
}

// An optional output array: NULL with length 0 skips it; else it must hold n * width values.
bool check_out(fj_plant* p, const double* a, size_t len, size_t n, size_t width, const char* name) noexcept {
  Diagnostic d;
  if (a == nullptr && len != 0) {
    flexjoint::fail(&d, Status::null_pointer, "fj_plant_run: %s is NULL but its length is %zu", name, len);
    record(p, d);
    return false;
  }
  if (a != nullptr && n > len / width) {
    flexjoint::fail(&d, Status::bad_length, "fj_plant_run: %s holds %zu values, %zu samples need %zu", name, len, n,
                    n * width);
    record(p, d);
    return false;
  }
  return true;
}

}  // namespace

extern "C" {

int32_t fj_plant_create(const fj_config* cfg, size_t cfg_size, fj_plant** out, char* err, size_t err_len) {
  if (out == nullptr) return fjc::say(err, err_len, FJ_ERR_NULL_POINTER, "fj_plant_create: out is NULL");
  *out = nullptr;
  return fjc::guard([&]() -> int32_t {
    Diagnostic d;
    fj_config full;
    if (const int32_t s = fjc::read_config(cfg, cfg_size, &full, "fj_plant_create", &d); s != FJ_OK)
      return fjc::say(err, err_len, s, d.message);
    SimConfig sc;
    if (const Status s = fjc::to_sim_config(full, &sc, &d); s != Status::ok)
      return fjc::say(err, err_len, fjc::code(s), d.message);
    if (const Status s = sc.validate_plant(&d); s != Status::ok)
      return fjc::say(err, err_len, fjc::code(s), d.message);
    fj_plant* p = new (std::nothrow) fj_plant();
    if (p == nullptr) return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_plant_create: out of memory");
    if (const Status s = p->plant.configure(sc.plant, sc.disturbance, sc.plant_substeps, &d); s != Status::ok) {
      delete p;
      return fjc::say(err, err_len, fjc::code(s), d.message);
    }
    if (const Status s = p->measurement.configure(sc.measurement, &d); s != Status::ok) {
      delete p;
      return fjc::say(err, err_len, fjc::code(s), d.message);
    }
    p->x0 = sc.x0;
    p->dt = sc.dt;
    p->divergence_bound = sc.divergence_bound;
    restart(p, sc.x0, 0.0);
    const std::uintptr_t token = fjc::register_handle(p, fjc::HandleKind::plant);
    if (token == 0) {
      delete p;
      return fjc::say(err, err_len, FJ_ERR_ALLOCATION, "fj_plant_create: out of memory (handle table)");
    }
    *out = reinterpret_cast<fj_plant*>(token);
    return FJ_OK;
  }, [&](Status s, const char* m) { fjc::say(err, err_len, fjc::code(s), m); });
}

int32_t fj_plant_destroy(fj_plant* h) {
  if (h == nullptr) return FJ_OK;
  void* obj = fjc::release_handle(reinterpret_cast<std::uintptr_t>(h), fjc::HandleKind::plant);
  if (obj == nullptr) return FJ_ERR_BAD_HANDLE;
  delete static_cast<fj_plant*>(obj);
  return FJ_OK;
}

int32_t fj_plant_reset(fj_plant* h, const double* x0, size_t x0_len) {
  fj_plant* p = nullptr;
  if (const int32_t s = resolve(h, &p); s != FJ_OK) return s;
  if (x0 == nullptr) {
    if (x0_len != 0) return record(p, Status::null_pointer, "fj_plant_reset: x0 is NULL but x0_len is not 0");
    restart(p, p->x0, 0.0);
    return FJ_OK;
  }
  if (x0_len != 4 && x0_len != 5)
    return record(p, Status::bad_length,
                  "fj_plant_reset: x0 must hold 4 values [q1, q1', q2, q2'] or 5 (with the torque lag's tau)");
  Diagnostic d;
  if (flexjoint::check_each(x0, static_cast<int>(x0_len), "fj_plant_reset: x0", &d, flexjoint::check_finite) !=
      Status::ok)
    return record(p, d);
  restart(p, flexjoint::Vec4(x0[0], x0[1], x0[2], x0[3]), x0_len == 5 ? x0[4] : 0.0);
  return FJ_OK;
}

int32_t fj_plant_run(fj_plant* h, size_t n, const double* u, size_t u_len, double* x, size_t x_len, double* y,
                     size_t y_len, double* y_motor, size_t y_motor_len) {
  fj_plant* p = nullptr;
  if (const int32_t s = resolve(h, &p); s != FJ_OK) return s;
  if (u == nullptr && (n != 0 || u_len != 0))
    return record(p, Status::null_pointer, "fj_plant_run: u is NULL");
  if (n > u_len) {
    Diagnostic d;
    flexjoint::fail(&d, Status::bad_length, "fj_plant_run: u holds %zu values, %zu samples need %zu", u_len, n, n);
    return record(p, d);
  }
  if (!check_out(p, x, x_len, n, 4, "x") || !check_out(p, y, y_len, n, 1, "y") ||
      !check_out(p, y_motor, y_motor_len, n, 1, "y_motor"))
    return fjc::code(p->last_error.status);
  for (size_t k = 0; k < n; ++k) {
    if (!std::isfinite(u[k])) {
      Diagnostic d;
      flexjoint::fail(&d, Status::not_finite, "fj_plant_run: u[%zu] = %g is not finite (nothing was run)", k, u[k]);
      return record(p, d);
    }
  }
  if (p->stopped)
    return record(p, Status::stopped, "fj_plant_run: the plant has diverged; call fj_plant_reset");
  for (size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(p->k) * p->dt;
    const flexjoint::Vec4& s = p->plant.state();
    bool bad = false;
    for (int i = 0; i < 4; ++i)
      if (!std::isfinite(s(i)) || std::fabs(s(i)) > p->divergence_bound) bad = true;
    if (bad) {
      for (size_t j = k; j < n; ++j) {
        if (x != nullptr)
          for (int i = 0; i < 4; ++i) x[4 * j + i] = fjc::kNan;
        if (y != nullptr) y[j] = fjc::kNan;
        if (y_motor != nullptr) y_motor[j] = fjc::kNan;
      }
      p->stopped = true;
      Diagnostic d;
      flexjoint::fail(&d, Status::diverged,
                      "fj_plant_run: stopped at t = %.6g s: state non-finite or beyond simulation.divergence_bound "
                      "= %g",
                      t, p->divergence_bound);
      return record(p, d);
    }
    if (x != nullptr)
      for (int i = 0; i < 4; ++i) x[4 * k + i] = s(i);
    const double a = p->measurement.measure(s(0));
    const double b = p->measurement.measure_motor(s(2));
    if (y != nullptr) y[k] = a;
    if (y_motor != nullptr) y_motor[k] = b;
    p->plant.step(t, u[k], p->dt);
    ++p->k;
  }
  return FJ_OK;
}

int32_t fj_plant_state(const fj_plant* h, double* x, size_t len, double* t) {
  fj_plant* p = nullptr;
  if (const int32_t s = resolve(h, &p); s != FJ_OK) return s;
  if (x == nullptr) return record(p, Status::null_pointer, "fj_plant_state: x is NULL");
  if (len != 4 && len != 5)
    return record(p, Status::bad_length, "fj_plant_state: x must hold 4 values (or 5: with tau)");
  for (int i = 0; i < 4; ++i) x[i] = p->plant.state()(i);
  if (len == 5) x[4] = p->plant.torque();
  if (t != nullptr) *t = static_cast<double>(p->k) * p->dt;
  return FJ_OK;
}

const char* fj_plant_last_error(const fj_plant* h) {
  if (h == nullptr) return "NULL handle";
  const fj_plant* p = live_plant(h);
  if (p == nullptr) return "not a live plant handle (destroyed or never created)";
  return p->last_error.message;
}

}  // extern "C"
