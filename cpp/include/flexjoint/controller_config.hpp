// flexjoint: the gains every controller of the library reads, one plain struct.
#pragma once

#include <cstdint>

#include "flexjoint/kfilters.hpp"
#include "flexjoint/signals.hpp"
#include "flexjoint/types.hpp"
#include "flexjoint/validation.hpp"

namespace flexjoint {

enum class ControllerKind : std::int32_t { open_loop = 0, backstepping = 1, dsc = 2, adsc = 3 };

inline const char* controller_kind_name(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::open_loop: return "open-loop";
    case ControllerKind::backstepping: return "backstepping";
    case ControllerKind::dsc: return "dsc";
    case ControllerKind::adsc: return "adsc";
  }
  return "unknown";
}

/// Defaults: the paper's printed gains (section 4.2).
struct ControllerConfig {
  ControllerKind kind = ControllerKind::adsc;
  /// k of the K-filters (eq. 12); A0 = A - k e1^T must be Hurwitz.
  KFilterParams observer{};
  /// ADSC: l1..l4 (eq. 16, 22, 26, 30). Baselines: c1..c4. All >= 0.
  Vec4 surface_gains = Vec4(10.0, 9.0, 6.0, 4.0);
  /// ADSC: tau2..tau4 (eq. 19, 23, 27); DSC: the filters of alpha1..alpha3. [s], >= dt.
  Vec3 filter_time_constants = Vec3(0.2, 0.2, 0.2);
  /// Diagonal of Lambda (eq. 18), >= 0.
  Vec4 adaptation_gains = Vec4(950.0, 60.0, 830.0, 0.3);
  /// eta >= 0 (eq. 18).
  double leakage = 0.0;
  /// theta_hat(0) (eq. 18).
  Vec4 theta0 = Vec4::Zero();
  /// Delta [N m] (eq. 30), subtracted from u. A constant: acts as a bias.
  double robust_term = 0.0;
  /// u(t) for ControllerKind::open_loop [N m]; default sin t.
  SineSum open_loop_input{};

  /// Checks the fields the kind uses, against the sample period dt.
  Status validate(double dt, Diagnostic* diag) const noexcept {
    switch (kind) {
      case ControllerKind::open_loop:
        if (Status s = observer.validate(diag); s != Status::ok) return s;
        return open_loop_input.validate("controller.open_loop_input", diag);
      case ControllerKind::backstepping:
        return check_each(surface_gains.data(), 4, "controller.surface_gains", diag, check_non_negative);
      case ControllerKind::dsc:
        if (Status s = check_each(surface_gains.data(), 4, "controller.surface_gains", diag, check_non_negative);
            s != Status::ok)
          return s;
        return check_taus(dt, diag);
      case ControllerKind::adsc: {
        if (Status s = observer.validate(diag); s != Status::ok) return s;
        if (Status s = check_each(surface_gains.data(), 4, "controller.surface_gains", diag, check_non_negative);
            s != Status::ok)
          return s;
        if (Status s = check_taus(dt, diag); s != Status::ok) return s;
        if (Status s =
                check_each(adaptation_gains.data(), 4, "controller.adaptation_gains", diag, check_non_negative);
            s != Status::ok)
          return s;
        if (Status s = check_non_negative(leakage, "controller.leakage", diag); s != Status::ok) return s;
        if (Status s = check_each(theta0.data(), 4, "controller.theta0", diag, check_finite); s != Status::ok)
          return s;
        return check_finite(robust_term, "controller.robust_term", diag);
      }
    }
    return fail(diag, Status::bad_kind, "controller.kind must be open-loop, backstepping, dsc or adsc (got %d)",
                static_cast<int>(kind));
  }

 private:
  Status check_taus(double dt, Diagnostic* diag) const noexcept {
    static const char* const names[3] = {"controller.filter_time_constants[0]",
                                         "controller.filter_time_constants[1]",
                                         "controller.filter_time_constants[2]"};
    for (int i = 0; i < 3; ++i) {
      const double tau = filter_time_constants(i);
      if (Status s = check_positive(tau, names[i], diag); s != Status::ok) return s;
      if (tau < dt)
        return fail(diag, Status::tau_below_dt, "%s = %g s is below the sample period dt = %g s", names[i], tau,
                    dt);
    }
    return Status::ok;
  }
};

}  // namespace flexjoint
