// flexjoint: the loop's reference y_d(t), of one of three kinds (reference.kind):
//   sines   (0, default): y_d = sum_j A_j sin(w_j t + p_j)         (signals.hpp, SineSum);
//   moves   (1): from a start, after an initial hold, waypoints with dwell
//                times; each move the rest-to-rest degree-9 profile (y_d^(0..4)
//                continuous, at rest at both ends), as short as the velocity,
//                acceleration and jerk limits and the torque check against
//                the nominal model allow                       (trajectory.hpp);
//   samples (2): piecewise polynomials computed off line (from a CSV / npz
//                file), in segment storage the caller owns and attaches; the
//                same evaluator as moves                       (trajectory.hpp).
// The loop reads y_d^(0..order) once per sample t_k = k dt, in order from
// reset(): sines evaluate at t_k (exactly the former SineSum::derivatives
// call, so sine runs are bit-identical), moves and samples step the
// trajectory's cursor (O(1), no search). The start-up transition
// (reference.transition_time, signals.hpp) applies on top of every kind.
#pragma once

#include <cstdint>

#include "flexjoint/kinds.def"
#include "flexjoint/signals.hpp"
#include "flexjoint/trajectory.hpp"

namespace flexjoint {

enum class ReferenceKind : std::int32_t {
#define FJ_X(C, name, text, value, doc) name = value,
  FJ_REFERENCE_KIND_LIST(FJ_X)
#undef FJ_X
};

inline const char* reference_kind_name(ReferenceKind k) noexcept {
  switch (k) {
    case ReferenceKind::sines: return "sines";
    case ReferenceKind::moves: return "moves";
    case ReferenceKind::samples: return "samples";
  }
  return "unknown";
}

/// reference.kind = "samples": segments in the caller's storage (e.g. the C
/// API handle, filled from the file by the Python side). They must stay alive
/// and unchanged while a loop configured with them runs.
struct ReferenceSamples {
  const TrajSegment* segments = nullptr;
  int n_segments = 0;
  /// Largest accepted jump of y^(m) at a break, relative to max |y^(m)| at the breaks.
  double continuity_tolerance = 1e-6;

  Status validate(Diagnostic* diag) const noexcept {
    if (segments == nullptr || n_segments < 1)
      return fail(diag, segments == nullptr ? Status::null_pointer : Status::bad_length,
                  "reference.kind = samples needs its segments (got %d): attach them with "
                  "fj_sim_set_reference_samples (C; Python: simulate(..., reference_samples=)) or the C++ "
                  "SimConfig::reference_samples (fj_config cannot carry them)", n_segments);
    if (!std::isfinite(continuity_tolerance) || continuity_tolerance < 0.0)
      return fail(diag, Status::out_of_range, "reference samples: continuity tolerance must be >= 0 (got %g)",
                  continuity_tolerance);
    return Status::ok;
  }
};

/// The reference of a run. configure() may be slow (the moves' torque
/// search); reset() and next() are real-time safe.
class Reference {
 public:
  /// Installs the kind's source; model = the nominal plant and torque limit
  /// the moves are checked against; dt = the sample period. On failure
  /// nothing changes. No heap.
  Status configure(ReferenceKind kind, const SineSum& sines, const MovesSpec& moves, const ReferenceSamples& samples,
                   const TrajectoryModel& model, double dt, Diagnostic* diag) noexcept {
    switch (kind) {
      case ReferenceKind::sines:
        if (Status s = sines.validate("reference", diag); s != Status::ok) return s;
        sines_ = sines;
        break;
      case ReferenceKind::moves:
        if (Status s = trajectory_.configure_moves(moves, model, dt, diag); s != Status::ok) return s;
        break;
      case ReferenceKind::samples:
        if (Status s = samples.validate(diag); s != Status::ok) return s;
        if (Status s = trajectory_.configure_segments(samples.segments, samples.n_segments, dt,
                                                      samples.continuity_tolerance, diag);
            s != Status::ok)
          return s;
        break;
      default:
        return fail(diag, Status::bad_kind, "reference.kind must be sines, moves or samples (got %d)",
                    static_cast<int>(kind));
    }
    kind_ = kind;
    reset();
    return Status::ok;
  }

  /// Back to t = 0. Real-time safe.
  void reset() noexcept { trajectory_.reset(); }

  /// d[0..order] = y_d^(0..order) (order <= 4) at t = t_k, the next sample
  /// (k = 0 after reset, then 1, 2, ...; t is read by sines only). Real-time safe, O(1).
  void next(double t, int order, double* d) noexcept {
    if (kind_ == ReferenceKind::sines) {
      sines_.derivatives(t, order, d);
      return;
    }
    double all[kTrajOrder + 1];
    trajectory_.step(all);
    for (int m = 0; m <= order; ++m) d[m] = all[m];
  }

  ReferenceKind kind() const noexcept { return kind_; }
  const SineSum& sines() const noexcept { return sines_; }
  const Trajectory& trajectory() const noexcept { return trajectory_; }

 private:
  ReferenceKind kind_ = ReferenceKind::sines;
  SineSum sines_{};
  Trajectory trajectory_{};
};

}  // namespace flexjoint
