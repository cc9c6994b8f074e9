// flexjoint: the controller as a component. One object owns one controller
// of any kind behind one interface, for a loop that reads a real sensor:
//
//   Controller c;  c.configure(setup, &diag);      // may be slow; no heap
//   each tick:     c.step(input, &output);         // noexcept, O(1), no heap
//
// Kinds (ControllerKind): backstepping (1), dsc (2), adsc (3), lqg (4, the
// known-model baseline, lqg.hpp), aof (5, adaptive output feedback, aof.hpp),
// dob (6, disturbance-observer output feedback, dob.hpp); lqg, aof and dob read
// y = q1 (dob with controller.dob.sensor = motor: y_motor = q2) and y_d up to
// its 4th derivative. Open-loop (0) is a
// simulation mode of ClosedLoop, not a controller.
//
// Input (ControllerInput), all at the sample time t_k:
//   - the measurement: y = q1 [rad] for ADSC (it reads nothing else); the full
//     state x = [q1, q1', q2, q2'] for backstepping and DSC (they need it);
//   - the reference yd[m] = d^m y_d / dt^m, m = 0..4: ADSC and DSC read y_d,
//     y_d' (m <= 1); backstepping reads up to y_d'''' (m <= 4, its analytic
//     virtual-control derivatives). reference_order(kind) says how many.
// Output (ControllerOutput): u [N m] (after the torque limit), flags, status;
// theta_hat, z_hat, surfaces through fill_diagnostics().
//
// Measurement faults, checked before anything touches a state. A reading is
// rejected when a component the kind reads is non-finite, or when a measured
// position (q1; q1 and q2 for the full state) moved by more than
//   bound (n + 1),   bound = controller.max_measurement_step
//                    (default controller.max_velocity dt, 100 rad/s x dt),
// from the last accepted reading, n = the number of consecutive rejections
// before this sample (a gap of n samples lets the joint travel n + 1 periods).
// A rejected sample returns Status::measurement_rejected (a positive event,
// not an error) with flag kFlagRejected and:
//   - u = the last applied torque, held (zero before the first accepted
//     reading): the zero-order hold the actuator applies anyway, and the input
//     the K-filters' v channel assumed;
//   - ADSC: the K-filters advance one period with y held at the last accepted
//     reading (their time stays on the sample grid; when readings return, the
//     usual first-order hold joins the held y to the new one); theta_hat, the
//     surface filters and the surfaces are frozen; DSC: its filters are frozen;
//     backstepping is stateless.
// Frozen sensor: a reading bit-identical to the last accepted one for more
// than controller.frozen_samples samples (default 50; 0: off) while the
// reference moved by more than controller.frozen_reference_change (default
// 0.01 rad) since the run began cannot come from a joint that tracks: from
// then on it is rejected (flags kFlagRejected | kFlagFrozen) and u is held at
// the torque applied before the run began (not the one the controller wound
// up on the frozen value). A joint at rest under a constant reference is never
// flagged. When the reading changes again it is checked as above.
// After a long gap (>= kLongGap = 0.1 s of consecutive rejections) the
// accepted reading restarts the filters at rest on it (ADSC: K-filters at
// rest for y, surface filters at rest, theta_hat kept; DSC: its filters),
// flag kFlagRestarted: their held-y extrapolation is stale by then. (A
// reference transition from the re-acquired reading was tried as well and
// made the recovery slower in the fault tests, so there is none.)
// Re-acquisition: after controller.max_rejections (default 100) consecutive
// rejections, the next finite reading is accepted whatever its jump (flag
// kFlagReacquired) and becomes the new reference for the jump check; the
// filters continue from their held state. Non-finite readings are never
// accepted, but the growing bound and the re-acquisition mean a controller
// is never locked out: the first finite reading after at most max_rejections
// samples is used.
//
// Adding a kind: one adapter below (configure / reset / step / hold / state)
// and one case in Controller::dispatch.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <variant>

#include "flexjoint/adsc.hpp"
#include "flexjoint/aof.hpp"
#include "flexjoint/baselines.hpp"
#include "flexjoint/canonical.hpp"
#include "flexjoint/dob.hpp"
#include "flexjoint/export.hpp"
#include "flexjoint/controller_config.hpp"
#include "flexjoint/flags.hpp"
#include "flexjoint/lqg.hpp"
#include "flexjoint/params.hpp"
#include "flexjoint/types.hpp"
#include "flexjoint/validation.hpp"

// Kinds compiled in (issue 23 item 3): the firmware library (cmake/flexjointFirmware.cmake,
// FLEXJOINT_FIRMWARE_KINDS) sets FJ_WITH_KIND_<KIND> = 0 for a kind it leaves out; the Controller
// then maps that kind to UnsupportedKind (configure refuses it, no code of the kind is linked).
// Every other build has every kind.
#ifndef FJ_WITH_KIND_BACKSTEPPING
#define FJ_WITH_KIND_BACKSTEPPING 1
#endif
#ifndef FJ_WITH_KIND_DSC
#define FJ_WITH_KIND_DSC 1
#endif
#ifndef FJ_WITH_KIND_ADSC
#define FJ_WITH_KIND_ADSC 1
#endif
#ifndef FJ_WITH_KIND_AOF
#define FJ_WITH_KIND_AOF 1
#endif
#ifndef FJ_WITH_KIND_LQG
#define FJ_WITH_KIND_LQG 1
#endif
#ifndef FJ_WITH_KIND_DOB
#define FJ_WITH_KIND_DOB 1
#endif

namespace flexjoint {

/// Whether kind k is one of the controller kinds (not open-loop, not another value).
constexpr bool controller_kind_is_controller(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::backstepping:
    case ControllerKind::dsc:
    case ControllerKind::adsc:
    case ControllerKind::aof:
    case ControllerKind::lqg:
    case ControllerKind::dob: return true;
    default: return false;
  }
}

/// Whether kind k's code is in this build (FJ_WITH_KIND_*).
constexpr bool controller_kind_compiled_in(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::backstepping: return FJ_WITH_KIND_BACKSTEPPING != 0;
    case ControllerKind::dsc: return FJ_WITH_KIND_DSC != 0;
    case ControllerKind::adsc: return FJ_WITH_KIND_ADSC != 0;
    case ControllerKind::aof: return FJ_WITH_KIND_AOF != 0;
    case ControllerKind::lqg: return FJ_WITH_KIND_LQG != 0;
    case ControllerKind::dob: return FJ_WITH_KIND_DOB != 0;
    default: return false;
  }
}

// ControllerSetup (dt, nominal model, gains): controller_config.hpp.

struct ControllerInput {
  double y = 0.0;              ///< measured q1 [rad] (ADSC)
  double y_motor = 0.0;        ///< measured q2 [rad] (motor encoder; dob with sensor = motor)
  Vec4 x = Vec4::Zero();       ///< measured [q1, q1', q2, q2'] (backstepping, DSC)
  double yd[5] = {0, 0, 0, 0, 0};  ///< y_d and its derivatives at t_k
};

struct ControllerOutput {
  double u = 0.0;               ///< torque to hold over [t_k, t_k + dt) [N m]
  std::int32_t flags = 0;       ///< Controller::kFlag* bits
  Status status = Status::ok;   ///< ok, measurement_rejected, controller_fault
  Vec4 theta_hat = Vec4::Zero();  ///< ADSC, else NaN
  Vec4 z_hat = Vec4::Zero();      ///< ADSC: K-filter estimate with theta_hat's parameters, else NaN
  Vec4 surfaces = Vec4::Zero();   ///< ADSC s1..s4; baselines e1..e4
};

namespace detail {

/// Kind adapters: the one interface the Controller dispatches to.
struct BacksteppingKind {
  static constexpr bool kFullState = true;
  static constexpr bool kClampsItself = false;  // the Controller applies the torque limit
  static constexpr int kReferenceOrder = 4;
  static constexpr int kStateSize = 4;  // e (diagnostic only)
  Backstepping law{};
  Vec4 e = Vec4::Zero();

  Status configure(const ControllerSetup& s, Diagnostic* diag) noexcept {
    return law.configure(s.controller, s.model, diag);
  }
  template <class V>
  void visit_data(V& v) noexcept {
    law.visit_data(v);
  }
  void reset() noexcept { e.setZero(); }
  Status step(const ControllerInput& in, double* u) noexcept { return law.step(in.x, in.yd, u, &e); }
  void hold(double) noexcept {}
  void restart() noexcept {}
  std::int32_t flags() const noexcept { return 0; }
  void diagnostics(ControllerOutput* out) const noexcept {
    out->theta_hat.setConstant(std::numeric_limits<double>::quiet_NaN());
    out->z_hat.setConstant(std::numeric_limits<double>::quiet_NaN());
    out->surfaces = e;
  }
  void get_state(double* v) const noexcept {
    for (int i = 0; i < 4; ++i) v[i] = e(i);
  }
  void set_state(const double* v) noexcept {
    for (int i = 0; i < 4; ++i) e(i) = v[i];
  }
  static bool state_valid(const double*) noexcept { return true; }
};

struct DscKind {
  static constexpr bool kFullState = true;
  static constexpr bool kClampsItself = false;
  static constexpr int kReferenceOrder = 1;
  static constexpr int kStateSize = Dsc::kStateSize;
  Dsc law{};

  Status configure(const ControllerSetup& s, Diagnostic* diag) noexcept {
    return law.configure(s.controller, s.model, s.dt, diag);
  }
  template <class V>
  void visit_data(V& v) noexcept {
    law.visit_data(v);
  }
  void reset() noexcept { law.reset(); }
  Status step(const ControllerInput& in, double* u) noexcept { return law.step(in.x, in.yd, u); }
  void hold(double) noexcept {}
  void restart() noexcept { law.reset(); }
  std::int32_t flags() const noexcept { return 0; }
  void diagnostics(ControllerOutput* out) const noexcept {
    out->theta_hat.setConstant(std::numeric_limits<double>::quiet_NaN());
    out->z_hat.setConstant(std::numeric_limits<double>::quiet_NaN());
    out->surfaces = law.errors();
  }
  void get_state(double* v) const noexcept { law.get_state(v); }
  void set_state(const double* v) noexcept { law.set_state(v); }
  static bool state_valid(const double* v) noexcept { return Dsc::state_valid(v); }
};

struct AdscKind {
  static constexpr bool kFullState = false;
  static constexpr bool kClampsItself = true;  // anti-windup needs the limit inside the law
  static constexpr int kReferenceOrder = 1;
  static constexpr int kStateSize = Adsc::kStateSize;
  Adsc law{};

  Status configure(const ControllerSetup& s, Diagnostic* diag) noexcept {
    return law.configure(s.controller, s.dt, diag);
  }
  template <class V>
  void visit_data(V& v) noexcept {
    law.visit_data(v);
  }
  void reset() noexcept { law.reset(); }
  Status step(const ControllerInput& in, double* u) noexcept { return law.step(in.y, in.yd[0], in.yd[1], u); }
  void hold(double u_next) noexcept { law.hold(u_next); }
  void restart() noexcept { law.restart(); }
  std::int32_t flags() const noexcept { return law.flags(); }
  void diagnostics(ControllerOutput* out) const noexcept {
    out->theta_hat = law.theta_hat();
    out->z_hat = law.state_estimate();
    out->surfaces = law.surfaces();
  }
  void get_state(double* v) const noexcept { law.get_state(v); }
  void set_state(const double* v) noexcept { law.set_state(v); }
  static bool state_valid(const double* v) noexcept { return Adsc::state_valid(v); }
};

struct AofKind {
  static constexpr bool kFullState = false;
  static constexpr bool kClampsItself = true;  // the observer needs the applied torque
  static constexpr int kReferenceOrder = 4;
  static constexpr int kStateSize = Aof::kStateSize;
  Aof law{};

  Status configure(const ControllerSetup& s, Diagnostic* diag) noexcept {
    return law.configure(s.controller, s.dt, diag);
  }
  template <class V>
  void visit_data(V& v) noexcept {
    law.visit_data(v);
  }
  void reset() noexcept { law.reset(); }
  Status step(const ControllerInput& in, double* u) noexcept { return law.step(in.y, in.yd, u); }
  void hold(double u_next) noexcept { law.hold(u_next); }
  void restart() noexcept { law.restart(); }
  std::int32_t flags() const noexcept { return law.flags(); }
  void diagnostics(ControllerOutput* out) const noexcept {
    out->theta_hat = law.theta_hat();
    out->z_hat = law.estimate(CanonicalParams::from_theta(law.theta_hat()));
    out->surfaces = law.error_estimate().head<4>();
  }
  void get_state(double* v) const noexcept { law.get_state(v); }
  void set_state(const double* v) noexcept { law.set_state(v); }
  static bool state_valid(const double* v) noexcept { return Aof::state_valid(v); }
};

/// lqg: reads y = q1 and y_d..y_d''''; the mid-sample feedforward comes from
/// the Taylor series of those derivatives (lqg.hpp). A rejected reading: the
/// Kalman filter predicts with the held torque and skips its correction.
struct LqgKind {
  static constexpr bool kFullState = false;
  static constexpr bool kClampsItself = true;  // the supervisor needs the limit inside the law
  static constexpr int kReferenceOrder = 4;
  static constexpr int kStateSize = Lqg::kStateSize;
  Lqg law{};
  Status configure(const ControllerSetup& s, Diagnostic* diag) noexcept {
    return law.configure(s.controller, s.model, s.dt, diag);
  }
  template <class V>
  void visit_data(V& v) noexcept {
    law.visit_data(v);
  }
  void reset() noexcept { law.reset(); }
  Status step(const ControllerInput& in, double* u) noexcept { return law.step(in.y, in.yd, u); }
  void hold(double u_next) noexcept { law.hold(u_next); }
  void restart() noexcept { law.restart(); }
  std::int32_t flags() const noexcept { return law.flags(); }
  void diagnostics(ControllerOutput* out) const noexcept {
    out->theta_hat.setConstant(std::numeric_limits<double>::quiet_NaN());
    out->z_hat = x_to_z(law.state_estimate(), law.model());
    out->surfaces = law.tracking_error();
  }
  void get_state(double* v) const noexcept { law.get_state(v); }
  void set_state(const double* v) noexcept { law.set_state(v); }
  static bool state_valid(const double* v) noexcept { return Lqg::state_valid(v); }
};

/// dob: reads y = q1 (or y_motor = q2, controller.dob.sensor) and y_d^(0..4). A
/// rejected reading: the observer predicts with the held torque and skips its
/// correction, the estimator's filters advance with y held.
struct DobKind {
  static constexpr bool kFullState = false;
  static constexpr bool kClampsItself = true;  // the observer needs the applied torque
  static constexpr int kReferenceOrder = 4;
  static constexpr int kStateSize = Dob::kStateSize;
  Dob law{};
  Status configure(const ControllerSetup& s, Diagnostic* diag) noexcept {
    return law.configure(s.controller, s.model, s.dt, diag);
  }
  template <class V>
  void visit_data(V& v) noexcept {
    law.visit_data(v);
  }
  void reset() noexcept { law.reset(); }
  /// The angle the configured sensor reads.
  double reading(const ControllerInput& in) const noexcept { return law.sensor_index() == 0 ? in.y : in.y_motor; }
  Status step(const ControllerInput& in, double* u) noexcept { return law.step(reading(in), in.yd, u); }
  void hold(double u_next) noexcept { law.hold(u_next); }
  void restart() noexcept { law.restart(); }
  std::int32_t flags() const noexcept { return law.flags(); }
  void diagnostics(ControllerOutput* out) const noexcept {
    out->theta_hat = law.theta_hat().head<4>();
    out->z_hat = x_to_z(law.state_estimate(), law.model());
    out->surfaces = law.tracking_error();
  }
  void get_state(double* v) const noexcept { law.get_state(v); }
  void set_state(const double* v) noexcept { law.set_state(v); }
  static bool state_valid(const double* v) noexcept { return Dob::state_valid(v); }
};

/// Stands for a kind the component does not run: configure rejects it.
struct UnsupportedKind {
  static constexpr bool kFullState = false;
  static constexpr bool kClampsItself = false;
  static constexpr int kReferenceOrder = 0;
  static constexpr int kStateSize = 0;
  Status configure(const ControllerSetup& s, Diagnostic* diag) noexcept {
    if (s.controller.kind == ControllerKind::open_loop)
      return fail(diag, Status::bad_kind,
                  "controller.kind open-loop is a simulation mode, not a controller (use backstepping, dsc, adsc, lqg, aof or dob)");
    if (controller_kind_is_controller(s.controller.kind))  // a controller kind left out of this build
      return fail(diag, Status::bad_kind,
                  "controller.kind %s is not compiled into this library (FLEXJOINT_FIRMWARE_KINDS)",
                  controller_kind_name(s.controller.kind));
    return fail(diag, Status::bad_kind, "controller.kind %d is not a controller kind of this library",
                static_cast<int>(s.controller.kind));
  }
  template <class V>
  void visit_data(V&) noexcept {}
  void reset() noexcept {}
  Status step(const ControllerInput&, double* u) noexcept {
    *u = 0.0;
    return Status::controller_fault;
  }
  void hold(double) noexcept {}
  void restart() noexcept {}
  std::int32_t flags() const noexcept { return 0; }
  void diagnostics(ControllerOutput* out) const noexcept {
    out->theta_hat.setConstant(std::numeric_limits<double>::quiet_NaN());
    out->z_hat.setConstant(std::numeric_limits<double>::quiet_NaN());
    out->surfaces.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  void get_state(double*) const noexcept {}
  void set_state(const double*) noexcept {}
  static bool state_valid(const double*) noexcept { return true; }
};

}  // namespace detail

class Controller {
 private:
  // The kinds share one storage (a variant: the Controller is as large as
  // its largest kind, not the sum of all of them; FJ_CTRL_STORAGE_BYTES).
  // Only the configured kind exists; configure() emplaces it.
  using Impl = std::variant<detail::UnsupportedKind, detail::BacksteppingKind, detail::DscKind, detail::AdscKind,
                            detail::AofKind, detail::LqgKind, detail::DobKind>;

  // A null pointer whose type names kind T's adapter, or UnsupportedKind's when the kind is left out
  // of the build (defined before with_kind: a deduced return type must be known where it is used).
  template <typename T, int Enabled>
  static constexpr auto kind_tag() noexcept {
    if constexpr (Enabled != 0)
      return static_cast<T*>(nullptr);
    else
      return static_cast<detail::UnsupportedKind*>(nullptr);
  }

  // The one place that maps a kind to its adapter. Adding a kind: an
  // alternative of Impl and one case here.
  template <typename F>
  static decltype(auto) with_kind(ControllerKind k, F&& f) noexcept {
    // A kind left out of the build (FJ_WITH_KIND_* = 0) is UnsupportedKind: its adapter is never
    // instantiated, so none of its code is compiled in.
    switch (k) {
      case ControllerKind::backstepping: return f(kind_tag<detail::BacksteppingKind, FJ_WITH_KIND_BACKSTEPPING>());
      case ControllerKind::dsc: return f(kind_tag<detail::DscKind, FJ_WITH_KIND_DSC>());
      case ControllerKind::adsc: return f(kind_tag<detail::AdscKind, FJ_WITH_KIND_ADSC>());
      case ControllerKind::aof: return f(kind_tag<detail::AofKind, FJ_WITH_KIND_AOF>());
      case ControllerKind::lqg: return f(kind_tag<detail::LqgKind, FJ_WITH_KIND_LQG>());
      case ControllerKind::dob: return f(kind_tag<detail::DobKind, FJ_WITH_KIND_DOB>());
      default: return f(static_cast<detail::UnsupportedKind*>(nullptr));
    }
  }

  // f(the adapter of kind k); the variant holds kind k (an invariant kept by
  // configure(), which emplaces it before the first dispatch).
  template <typename Self, typename F>
  static decltype(auto) dispatch(Self& self, ControllerKind k, F&& f) noexcept {
    return with_kind(k, [&](auto* tag) noexcept -> decltype(auto) {
      using T = std::remove_pointer_t<decltype(tag)>;
#if defined(__cpp_exceptions)
      return f(std::get<T>(self.impl_));  // checked: a broken invariant terminates, never a null access
#else
      // No exceptions (the firmware library): std::get would call abort() (and with it newlib's
      // raise, _kill, _getpid); a broken invariant traps instead, never a null access.
      auto* p = std::get_if<T>(&self.impl_);
      if (p == nullptr) __builtin_trap();
      return f(*p);
#endif
    });
  }

  // The angle a configured dob reads (its sensor); the caller checked that the kind is dob.
  double dob_reading(const ControllerInput& in) const noexcept {
    const auto* p = std::get_if<detail::DobKind>(&impl_);
    return p != nullptr ? p->reading(in) : in.y;
  }

  // The sections of step (see top of file).

  // The measurement guard's verdict on one reading.
  struct Screening {
    Vec4 m;          // the reading: the full state, or [the angle the kind reads, 0, 0, 0]
    bool finite;     // every component the kind reads is finite
    bool plausible;  // within the jump bound of the last accepted reading
    bool frozen;     // a frozen-sensor run past controller.frozen_samples while y_d moved
  };

  // Every reference value the kind reads is finite.
  bool reference_finite(const ControllerInput& in) const noexcept {
    const int order = reference_order();
    for (int m = 0; m <= order; ++m)
      if (!std::isfinite(in.yd[m])) return false;
    return true;
  }

  // Finiteness, the jump bound and the frozen-sensor detector (which counts the run here).
  Screening screen(const ControllerInput& in) noexcept {
    const bool full = reads_full_state();
    const double reading = kind() == ControllerKind::dob ? dob_reading(in) : in.y;  // the angle the kind reads
    Screening r{full ? in.x : Vec4(reading, 0.0, 0.0, 0.0), false, true, false};
    const Vec4& m = r.m;
    r.finite = full ? m.allFinite() : std::isfinite(reading);
    if (r.finite && have_last_ && !(full && setup_.full_state_is_exact)) {
      const double allowed = bound_ * (static_cast<double>(rejections_) + 1.0);
      r.plausible = std::fabs(m(0) - last_(0)) <= allowed && (!full || std::fabs(m(2) - last_(2)) <= allowed);
    }
    // Frozen-sensor run: readings bit-identical to the last accepted one.
    // (Not counted when the detector is off, so a loop at rest has a fixed point.)
    const bool same = setup_.controller.frozen_samples > 0 && r.finite && have_last_ &&
                      (full ? m == last_ : m(0) == last_(0));
    if (same) {
      if (frozen_run_ == 0) {
        frozen_yd_ = in.yd[0];
        frozen_u_ = u_;  // the torque applied before the run began
      }
      if (frozen_run_ < std::numeric_limits<std::int32_t>::max()) ++frozen_run_;
    } else {
      frozen_run_ = 0;
    }
    const std::int32_t frozen_limit = setup_.controller.frozen_samples;
    r.frozen = same && frozen_limit > 0 && frozen_run_ > frozen_limit &&
               std::fabs(in.yd[0] - frozen_yd_) > setup_.controller.frozen_reference_change;
    return r;
  }

  // A rejected reading: the law holds u (a frozen run: the torque from before it).
  Status reject(bool frozen, ControllerOutput* out) noexcept {
    if (rejections_ < std::numeric_limits<std::int32_t>::max()) ++rejections_;
    if (frozen) u_ = frozen_u_;
    if (have_last_) dispatch(*this, kind(), [&](auto& impl) noexcept { impl.hold(u_); });
    flags_ = frozen ? kFlagRejected | kFlagFrozen : kFlagRejected;
    status_ = Status::measurement_rejected;
    write(out);
    return status_;
  }

  // An accepted reading: the filters restart after a long gap, the law steps, the limit applies.
  Status accept(const ControllerInput& in, const Screening& r, ControllerOutput* out) noexcept {
    const ControllerKind k = kind();
    std::int32_t flags = r.plausible && !r.frozen ? std::int32_t{0} : std::int32_t{kFlagReacquired};  // long on arm-none-eabi
    if (have_last_ && rejections_ >= long_gap_) {
      // A long gap: the filters' held-y extrapolation is stale. Restart them
      // at rest on this reading (theta_hat kept).
      dispatch(*this, k, [](auto& impl) noexcept { impl.restart(); });
      flags |= kFlagRestarted;
    }
    rejections_ = 0;
    last_ = r.m;
    have_last_ = true;
    double u = 0.0;
    bool clamps_itself = false;
    Status s = dispatch(*this, k, [&](auto& impl) noexcept -> Status {
      clamps_itself = std::remove_reference_t<decltype(impl)>::kClampsItself;
      return impl.step(in, &u);
    });
    if (s == Status::ok) {
      if (clamps_itself) {
        flags |= dispatch(*this, k, [](auto& impl) noexcept { return impl.flags(); });
      } else {
        const double limit = setup_.controller.torque_limit;
        if (u > limit || u < -limit) {
          u = u > limit ? limit : -limit;
          flags |= kFlagSaturated;
        }
      }
    } else {
      u = 0.0;
    }
    u_ = u;
    flags_ = flags;
    status_ = s;
    write(out);
    return s;
  }


  // Makes the variant hold kind k (a default-constructed adapter when it
  // held another kind; kept as it is when it holds k).
  void select(ControllerKind k) noexcept {
    with_kind(k, [&](auto* tag) noexcept {
      using T = std::remove_pointer_t<decltype(tag)>;
      if (std::get_if<T>(&impl_) == nullptr) impl_.template emplace<T>();
    });
  }

  // The law of kind T: the configured one, or (when another kind is
  // configured) a default-constructed one.
  template <typename T>
  const auto& law_of() const noexcept {
    if (const T* p = std::get_if<T>(&impl_)) return p->law;
    static const T idle{};
    return idle.law;
  }

 public:
  /// Bits of ControllerOutput::flags (1 and 2 equal Adsc's and Sample's).
  enum : std::int32_t {
    kFlagSaturated = flag::saturated,
    kFlagProjection = flag::projection,
    kFlagRejected = flag::rejected,
    kFlagReacquired = flag::reacquired,
    kFlagFrozen = flag::frozen,
    kFlagRestarted = flag::restarted,
    kFlagReducedBandwidth = flag::reduced_bandwidth  ///< lqg: the saturation supervisor runs a lower rung; aof: the limit-cycle supervisor
  };

  /// Offsets of the common part of the flat state (see get_state); the kind's own state follows at
  /// kCommonStateSize.
  enum : int {
    kOffKind = 0,
    kOffHaveLast = 1,    ///< 0 / 1
    kOffLast = 2,        ///< 4: the last accepted measurement
    kOffRejections = 6,  ///< consecutive rejected samples
    kOffU = 7,
    kOffFlags = 8,       ///< [0, 127]
    kOffStatus = 9,      ///< ok, measurement_rejected or controller_fault
    kOffFrozenRun = 10,  ///< frozen run length
    kOffFrozenYd = 11,   ///< y_d at its start
    kOffFrozenU = 12,    ///< u at its start
    kCommonStateSize = 13
  };
  /// A gap of at least this long (rounded up to samples) restarts the filters.
  static constexpr double kLongGap = 0.1;
  /// Largest state_size() of any kind.
  static constexpr int kMaxStateSize =
      kCommonStateSize + std::max({detail::AdscKind::kStateSize, detail::AofKind::kStateSize,
                                   detail::DobKind::kStateSize});

  /// A default-constructed controller is the default configuration (ADSC,
  /// the paper's printed gains, dt = 1 ms).
  Controller() noexcept {
    Diagnostic ignored;
    (void)configure(ControllerSetup{}, &ignored);
  }

  /// A controller of no kind (UnsupportedKind): the storage fj_ctrl_init_exported fills with
  /// load_data, without the default configure() of the default constructor (its 12x12 matrix
  /// exponential). Anything but load_data or configure on it is refused (bad_kind / fault).
  struct Unconfigured {};
  explicit Controller(Unconfigured) noexcept { setup_.controller.kind = ControllerKind::open_loop; }

  /// export.hpp: every member configure() computed (the jump bound, the long gap, the kind's law);
  /// the setup itself is not visited (the exported fj_config carries it). V = ExportWriter only
  /// reads (call it on a const controller through const_cast), ExportReader writes.
  template <class V>
  void visit_data(V& v) noexcept {
    v(bound_), v(long_gap_);
    dispatch(*this, kind(), [&](auto& impl) noexcept { impl.visit_data(v); });
  }

  /// Installs `setup` (validated: setup.validate() is ok, the caller checked) and the data an
  /// ExportWriter produced from a controller configured with it, without configure()'s numerics,
  /// then reset(). The reader's counts are the caller's to check (r.n_data(), r.n_ints() against
  /// the arrays'); a value that does not fit its member returns out_of_range and leaves the
  /// controller unusable (configure or load again). No heap; O(data).
  Status load_data(const ControllerSetup& setup, ExportReader& r, Diagnostic* diag) noexcept {
    if (!controller_kind_is_controller(setup.controller.kind) || !controller_kind_compiled_in(setup.controller.kind)) {
      detail::UnsupportedKind u;
      return u.configure(setup, diag);
    }
    select(setup.controller.kind);
    setup_ = setup;
    configured_ = false;
    visit_data(r);
    if (!r.ok())
      return fail(diag, Status::out_of_range, "exported data: %s[%zu] does not fit its member (a bool not 0 / 1, an "
                  "integer or a value out of range: not from fj_ctrl_export of this config?)",
                  r.bad_is_int() ? "ints" : "data", r.bad_index());
    configured_ = true;
    reset();
    return Status::ok;
  }

  /// Validates everything, then installs it. On failure nothing changes.
  /// A running controller (stepped since the last reset) of the same kind
  /// keeps its states (filter discretizations recomputed: gains or limits
  /// changed at run time); otherwise it starts at rest with the new
  /// configuration (reset: theta0 etc. apply). No heap use; not meant for
  /// every sample (one 12x12 matrix exponential for ADSC).
  Status configure(const ControllerSetup& setup, Diagnostic* diag) noexcept {
    if (Status s = setup.validate(diag); s != Status::ok) return s;
    Controller next = *this;
    next.select(setup.controller.kind);
    const Status s = dispatch(next, setup.controller.kind,
                              [&](auto& impl) noexcept -> Status { return impl.configure(setup, diag); });
    if (s != Status::ok) return s;
    const bool running = have_last_ || rejections_ > 0;  // stepped since the last reset
    const bool keep = setup.controller.kind == setup_.controller.kind && configured_ && running;
    next.setup_ = setup;
    next.bound_ = setup.controller.measurement_step_bound(setup.dt);
    // Clamped before the conversion: a tiny dt (valid: > 0) makes the quotient exceed int32 (UB; found by
    // the C API fuzzer with dt = 1.7e-114).
    const double gap = std::ceil(kLongGap / setup.dt - 1e-9);
    next.long_gap_ = gap >= 2147483647.0 ? 2147483647 : (gap < 1.0 ? 1 : static_cast<std::int32_t>(gap));
    next.configured_ = true;
    *this = next;
    if (!keep) reset();
    return Status::ok;
  }

  /// Back to rest: no measurement accepted yet, u = 0, the kind's initial
  /// state. Real-time safe.
  void reset() noexcept {
    dispatch(*this, kind(), [](auto& impl) noexcept { impl.reset(); });
    have_last_ = false;
    last_.setZero();
    rejections_ = 0;
    u_ = 0.0;
    flags_ = 0;
    status_ = Status::ok;
    frozen_run_ = 0;
    frozen_yd_ = 0.0;
    frozen_u_ = 0.0;
  }

  /// One sample (see top of file). Returns ok, measurement_rejected (u held),
  /// controller_fault (the law gave a non-finite u: u = 0, reset to recover),
  /// or not_finite when a reference value the kind reads is not finite (the
  /// call is rejected: nothing changes, out->u = the held u). out may be null.
  /// Real-time safe: noexcept, no allocation, O(1).
  Status step(const ControllerInput& in, ControllerOutput* out) noexcept {
    if (!reference_finite(in)) {
      if (out != nullptr) {
        out->u = u_;
        out->flags = 0;
        out->status = Status::not_finite;
      }
      return Status::not_finite;
    }
    const Screening r = screen(in);
    if (!r.finite || ((!r.plausible || r.frozen) && rejections_ < setup_.controller.max_rejections))
      return reject(r.frozen, out);
    return accept(in, r, out);
  }

  /// theta_hat, z_hat and the surfaces of the last step into *out.
  void fill_diagnostics(ControllerOutput* out) const noexcept {
    dispatch(*this, kind(), [&](const auto& impl) noexcept { impl.diagnostics(out); });
  }

  /// Number of doubles of get_state / set_state for the configured kind.
  int state_size() const noexcept {
    return kCommonStateSize + dispatch(*this, kind(), [](const auto& impl) noexcept {
             return std::remove_reference_t<decltype(impl)>::kStateSize;
           });
  }

  /// The whole changing state (not the configuration) as doubles:
  /// [kind, have_last, last measurement (4), rejections, u, flags, status,
  ///  frozen run length, y_d and u at its start, the kind's state]. set_state(get_state()) continues bit-identically.
  void get_state(double* v) const noexcept {
    v[kOffKind] = static_cast<double>(kind());
    v[kOffHaveLast] = have_last_ ? 1.0 : 0.0;
    for (int i = 0; i < 4; ++i) v[kOffLast + i] = last_(i);
    v[kOffRejections] = static_cast<double>(rejections_);
    v[kOffU] = u_;
    v[kOffFlags] = static_cast<double>(flags_);
    v[kOffStatus] = static_cast<double>(status_);
    v[kOffFrozenRun] = static_cast<double>(frozen_run_);
    v[kOffFrozenYd] = frozen_yd_;
    v[kOffFrozenU] = frozen_u_;
    dispatch(*this, kind(), [&](const auto& impl) noexcept { impl.get_state(v + kCommonStateSize); });
  }

  /// Installs a state from get_state of a controller of the same kind: n must
  /// be state_size(), every value finite, the counters and booleans in range.
  /// On failure nothing changes. Real-time safe.
  Status set_state(const double* v, int n, Diagnostic* diag) noexcept {
    if (n != state_size())
      return fail(diag, Status::bad_length, "controller state: expected %d values for kind %s (got %d)",
                  state_size(), controller_kind_name(kind()), n);
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(v[i]))
        return fail(diag, Status::not_finite, "controller state[%d] is not finite (got %g)", i, v[i]);
    }
    if (v[kOffKind] != static_cast<double>(kind()))
      return fail(diag, Status::bad_kind, "controller state: saved for kind %g, the controller is %s", v[kOffKind],
                  controller_kind_name(kind()));
    constexpr double kInt32Max = static_cast<double>(std::numeric_limits<std::int32_t>::max());
    auto count = [](double x, double top) noexcept { return x >= 0.0 && x == std::floor(x) && x <= top; };
    const double status = v[kOffStatus];
    const bool common_ok = (v[kOffHaveLast] == 0.0 || v[kOffHaveLast] == 1.0) && count(v[kOffRejections], kInt32Max) &&
                           count(v[kOffFlags], 127.0) && count(v[kOffFrozenRun], kInt32Max) &&
                           (status == 0.0 || status == static_cast<double>(Status::measurement_rejected) ||
                            status == static_cast<double>(Status::controller_fault));
    const bool kind_ok = dispatch(*this, kind(), [&](const auto& impl) noexcept {
      return std::remove_reference_t<decltype(impl)>::state_valid(v + kCommonStateSize);
    });
    if (!common_ok || !kind_ok)
      return fail(diag, Status::out_of_range,
                  "controller state: a flag, counter or boolean entry is out of range (not from get_state?)");
    have_last_ = v[kOffHaveLast] != 0.0;
    for (int i = 0; i < 4; ++i) last_(i) = v[kOffLast + i];
    rejections_ = static_cast<std::int32_t>(v[kOffRejections]);
    u_ = v[kOffU];
    flags_ = static_cast<std::int32_t>(v[kOffFlags]);
    status_ = static_cast<Status>(static_cast<std::int32_t>(status));
    frozen_run_ = static_cast<std::int32_t>(v[kOffFrozenRun]);
    frozen_yd_ = v[kOffFrozenYd];
    frozen_u_ = v[kOffFrozenU];
    dispatch(*this, kind(), [&](auto& impl) noexcept { impl.set_state(v + kCommonStateSize); });
    return Status::ok;
  }

  ControllerKind kind() const noexcept { return setup_.controller.kind; }
  const ControllerSetup& setup() const noexcept { return setup_; }
  /// u, flags and status of the last step.
  double u() const noexcept { return u_; }
  std::int32_t flags() const noexcept { return flags_; }
  Status status() const noexcept { return status_; }
  /// Consecutive rejected samples so far.
  std::int32_t rejections() const noexcept { return rejections_; }
  /// The jump bound per sample in use [rad].
  double measurement_step_bound() const noexcept { return bound_; }
  /// The ADSC law: the configured one when kind() == adsc, else a default-constructed one.
  const Adsc& adsc() const noexcept { return law_of<detail::AdscKind>(); }
  /// The adaptive output-feedback law: the configured one when kind() == aof, else a default-constructed one.
  const Aof& aof() const noexcept { return law_of<detail::AofKind>(); }
  /// The lqg law: the configured one when kind() == lqg, else a default-constructed one.
  const Lqg& lqg() const noexcept { return law_of<detail::LqgKind>(); }
  /// The dob law: the configured one when kind() == dob, else a default-constructed one.
  const Dob& dob() const noexcept { return law_of<detail::DobKind>(); }

  /// Which derivatives of y_d the configured kind reads (yd[0..order]).
  int reference_order() const noexcept {
    return dispatch(*this, kind(), [](const auto& impl) noexcept {
      return std::remove_reference_t<decltype(impl)>::kReferenceOrder;
    });
  }
  /// True if the configured kind reads the full state x, false if y = q1.
  bool reads_full_state() const noexcept {
    return dispatch(*this, kind(), [](const auto& impl) noexcept {
      return std::remove_reference_t<decltype(impl)>::kFullState;
    });
  }

 private:
  void write(ControllerOutput* out) const noexcept {
    if (out == nullptr) return;
    out->u = u_;
    out->flags = flags_;
    out->status = status_;
  }

  ControllerSetup setup_{};
  Impl impl_{};  ///< the configured kind's adapter (see select)
  double bound_ = 0.0;
  Vec4 last_ = Vec4::Zero();
  double u_ = 0.0;
  std::int32_t rejections_ = 0;
  std::int32_t frozen_run_ = 0;  ///< consecutive readings equal to the last accepted one
  double frozen_yd_ = 0.0;       ///< y_d when that run began
  double frozen_u_ = 0.0;        ///< u applied before that run began
  std::int32_t long_gap_ = 100;  ///< kLongGap in samples
  std::int32_t flags_ = 0;
  Status status_ = Status::ok;
  bool have_last_ = false;
  bool configured_ = false;
};

}  // namespace flexjoint
