// flexjoint: the trajectory generator: a reference y_d(t) whose derivatives
// 0..4 are continuous (what the flatness feedforward of a flexible joint
// reads), evaluated one sample at a time, allocation-free, in fixed storage.
//
// Representation. y_d is piecewise polynomial: segment i covers
// [t0_i, t0_i + T_i) and
//   y_d(t) = sum_{j=0..9} c_ij sigma^j,   sigma = 2 (t - t0_i) / T_i - 1 in [-1, 1],
//   y_d^(m)(t) = (2 / T_i)^m d^m/dsigma^m (sum_j c_ij sigma^j),  m = 0..4.
// The centred variable sigma keeps the power basis well conditioned: in float
// the degree-9 move below evaluates to 1e-6 of each derivative's peak (in the
// basis s = (t - t0)/T on [0, 1] to 2e-4: its coefficients cancel up to 540x).
// Evaluation: for each m the sum of c_j j!/(j-m)! sigma^(j-m) by Estrin's
// scheme (five independent sums, straight-line code, ~25 ns in double).
// Before the first segment y_d holds the first value, after the last one the
// last value, with derivatives 0.
//
// Moves (reference.kind = "moves"). From a start position, after an initial
// hold (the idle start), each move i goes from y_(i-1) to its target y_i and
// then dwells (holds) for dwell_i. A move of duration T is the rest-to-rest
// profile
//   y(t) = y_(i-1) + Delta p(s),  s = (t - t_start)/T,  Delta = y_i - y_(i-1),
//   p(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9
//        = 1/2 + (315 sigma - 420 sigma^3 + 378 sigma^5 - 180 sigma^7 + 35 sigma^9)/256,
// the lowest-degree polynomial with p(0) = 0, p(1) = 1 and p', p'', p''',
// p'''' = 0 at both ends (so y_d^(0..4) are continuous at every break and the
// joint is at rest at both ends: velocity, acceleration, jerk and snap zero).
// Its peak derivatives on [0, 1] are
//   max|p'| = 315/128 = 2.4609375 (s = 1/2),  max|p''| = 9.3719762184941 (s = 0.3110),
//   max|p'''| = 78.75 (s = 1/2),  max|p''''| = 622.53273550542 (s = 0.3300),
// so the shortest duration within |y'| <= v_max, |y''| <= a_max, |y'''| <= j_max is
//   T_kin = max(T_given, |Delta| 2.4609 / v_max, sqrt(|Delta| 9.3720 / a_max), cbrt(|Delta| 78.75 / j_max))
// (each limit optional; T_given = moves[i].duration, a lower bound).
//
// Torque feasibility (against the nominal model, eq. 1). The flatness inverse
// dynamics along y(t):
//   q2 = y + (I y'' + Mgl sin y)/K,   u = J q2'' + K (q2 - y)
//      = theta1 y'' + theta2 (sin y)'' + theta3 sin y + theta4 y'''',
//   theta = [I + J, Mgl J/K, Mgl, I J/K],  (sin y)'' = cos y y'' - sin y y'^2.
// Along a move, with x = 1/T^2, y' = Delta p' / T, y'' = Delta p'' x, y'''' = Delta p'''' x^2:
//   u(s; x) = G(s) + P(s) x + Q(s) x^2,
//   G = theta3 sin y,  P = (theta1 + theta2 cos y) Delta p'' - theta2 sin y Delta^2 p'^2,
//   Q = theta4 Delta p''''.
// The limit is L = torque_fraction x torque_limit. At each s the move is
// feasible for x in [0, x*(s)), x*(s) = the smallest positive root of
// u(s; x) = +L or -L (closed form, a quadratic in x); so every duration
// T >= T_tq = 1/sqrt(min_s x*(s)) fits, and T_tq is the shortest duration from
// which every slower version of the move also fits. min_s runs over 512
// intervals of s, the smallest grid minima refined by golden-section search
// (to ~1e-13 in s). If |G| >= L somewhere on the path (holding still there
// needs more than L) no duration fits.
// feasibility = "off": no check; "error": the move at T_kin must fit
// (peak |u| <= L; peak = grid maximum refined the same way), else configure
// refuses naming the move, its peak torque, the limit and T_tq; "stretch": a
// move that does not fit at T_kin (or has no T_kin: no limit given, the
// "fastest profile for a torque budget") takes T = max(T_kin, T_tq).
// Friction hook: when the plant (issue 21, item 1) gains friction, its
// torque enters u(s; x) in MoveTorque::terms below. Viscous terms bring odd
// powers of 1/T (link viscous b1 q1': U1 += b1 Delta p', U3 += (J b1/K) Delta p''';
// motor viscous b2 q2': U1 += b2 Delta p' (1 + Mgl cos y / K), U2 += b2 b1 Delta p''/K,
// U3 += b2 I Delta p'''/K, with u = sum_k U_k T^-k), so x*(s) then becomes the
// smallest positive root of a quartic in 1/T; motor Coulomb friction f_c
// sign(q2') can enter as L - f_c (conservative).
//
// Samples (reference.kind = "samples"). Segments computed off line (phase 2:
// in Python from a CSV/npz), in caller-owned storage of any length:
// configure_segments() validates them (finite, durations > 0, contiguous
// breaks, degree <= 9, y^(0..4) continuous at every break within a relative
// tolerance of each derivative's peak over the segments; the worst jump is
// reported) and evaluates them like the moves. make_segment() converts the
// local power basis of scipy's PPoly (ascending powers of t - t_i) to the
// layout here.
//
// Storage and cost. kMaxMoves = 32 moves give at most 1 + 2 x 32 = 65
// segments (initial hold, then a move and a dwell each), 14 scalars each:
// 7.3 kB in double, 3.7 kB in float. 32 covers the issue-21 scenarios (an idle
// start and random waypoint sequences of ~10 moves) with margin, fits the RAM
// of a Cortex-M4 beside the controller, and matches the size of the other
// fixed tables (16 plant changes, 8 sine terms); a longer program is
// re-planned in pieces (configure_moves is allowed at any time outside the
// loop). Samples use the caller's storage (any length).
//   configure_*: may be slow (the torque search: about 2e3 evaluations of u
//     per move), no heap, no exception; validate-then-commit.
//   step(), evaluate(), reset(): noexcept, no heap, O(1) per sample: a cursor,
//     not a search (step() crosses segments shorter than dt in one call, so it
//     is O(1) amortized over a run; evaluate(t) falls back to a binary search
//     when t jumps outside the cursor's segment or its successor).
//   Time in step(): the local time of sample k in the current segment is
//   off + j dt, j the samples since entering it and off the entry offset
//   (< dt), carried from segment to segment as off' = tau - T. So the float
//   build never forms k dt itself; dt is split into float(dt) + the rest, so
//   that float's 1e-3 (4.7e-8 relative off) does not drift the breaks. What
//   remains in float is the rounding of the local time (its grain is 3.8 us
//   at 60 s): after a 60 s hold the next move is 0.3 us off the double one,
//   its y_d^(0..4) within 6.5e-6 of each peak (test_trajectory, FloatFollowsDouble).
// Scalar = double everywhere except the float firmware build; planning is in
// double, the segment coefficients are rounded once to Scalar.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>

#include "flexjoint/kinds.def"
#include "flexjoint/params.hpp"
#include "flexjoint/status.hpp"
#include "flexjoint/validation.hpp"

namespace flexjoint {

/// Highest polynomial degree of a segment, and its number of coefficients.
inline constexpr int kTrajDegree = 9;
inline constexpr int kTrajCoefficients = kTrajDegree + 1;
/// Highest derivative returned: y_d^(0..4).
inline constexpr int kTrajOrder = 4;
/// Most moves of one reference.kind = "moves" (see the top of the file for why 32).
inline constexpr int kMaxMoves = 32;
/// Segments of a moves trajectory: the initial hold, then a move and a dwell per move.
inline constexpr int kMaxMoveSegments = 2 * kMaxMoves + 1;

/// One polynomial piece: y = sum_j c[j] sigma^j, sigma = 2 (t - t0)/T - 1,
/// on [t0, t0 + T).
template <typename Scalar>
struct TrajSegmentT {
  Scalar t0 = Scalar(0);             ///< start [s]
  Scalar duration = Scalar(0);       ///< T [s], > 0
  std::int32_t degree = 0;           ///< 0..kTrajDegree; c[j] = 0 for j > degree
  Scalar c[kTrajCoefficients] = {};  ///< coefficients of sigma^j [rad]
};
using TrajSegment = TrajSegmentT<double>;

/// a0 + a1 x + ... + a9 x^9 by Estrin's scheme (x2 = x^2, x4, x8): short
/// dependency chains, and for |x| <= 1 as accurate as Horner's.
template <typename S>
inline S estrin10(S a0, S a1, S a2, S a3, S a4, S a5, S a6, S a7, S a8, S a9, S x, S x2, S x4, S x8) noexcept {
  return ((a0 + a1 * x) + (a2 + a3 * x) * x2) + ((a4 + a5 * x) + (a6 + a7 * x) * x2) * x4 + (a8 + a9 * x) * x8;
}

/// d[m] = y^(m) (m = 0..4) at local time tau in [0, T] of seg; rate = 2/T:
/// y^(m) = rate^m sum_j c_j j!/(j-m)! sigma^(j-m), the five sums by Estrin's
/// scheme, straight-line code (Horner's scheme run five times, one serial
/// chain, took 147 ns per step in double; a loop over the sums that the
/// compiler vectorized stalled on store forwarding: see docs/trajectories.md).
/// The same work whatever the degree. Real-time safe, O(1).
template <typename S>
inline void evaluate_segment(const TrajSegmentT<S>& seg, S tau, S rate, S* d) noexcept {
  const S x = tau * rate - S(1);
  const S x2 = x * x, x4 = x2 * x2, x8 = x4 * x4;
  const S* c = seg.c;
  const S z = S(0);
  const S r2 = rate * rate;
  d[0] = estrin10(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], x, x2, x4, x8);
  d[1] = rate * estrin10(c[1], S(2) * c[2], S(3) * c[3], S(4) * c[4], S(5) * c[5], S(6) * c[6], S(7) * c[7],
                         S(8) * c[8], S(9) * c[9], z, x, x2, x4, x8);
  d[2] = r2 * estrin10(S(2) * c[2], S(6) * c[3], S(12) * c[4], S(20) * c[5], S(30) * c[6], S(42) * c[7],
                       S(56) * c[8], S(72) * c[9], z, z, x, x2, x4, x8);
  d[3] = r2 * rate *
         estrin10(S(6) * c[3], S(24) * c[4], S(60) * c[5], S(120) * c[6], S(210) * c[7], S(336) * c[8],
                  S(504) * c[9], z, z, z, x, x2, x4, x8);
  d[4] = r2 * r2 *
         estrin10(S(24) * c[4], S(120) * c[5], S(360) * c[6], S(840) * c[7], S(1680) * c[8], S(3024) * c[9], z, z,
                  z, z, x, x2, x4, x8);
}

/// The rest-to-rest move profile p(s) (top of file).
namespace rest_to_rest {
/// p in sigma = 2 s - 1 (exact binary fractions).
inline constexpr double kSigmaCoefficients[kTrajCoefficients] = {
    0.5, 315.0 / 256.0, 0.0, -420.0 / 256.0, 0.0, 378.0 / 256.0, 0.0, -180.0 / 256.0, 0.0, 35.0 / 256.0};
/// max over [0, 1] of |p^(m)|, m = 0..4 (the roots of p^(m+1), by Newton in
/// exact rational arithmetic; the tests recompute them).
inline constexpr double kPeak[kTrajOrder + 1] = {1.0, 315.0 / 128.0, 9.3719762184941029, 78.75,
                                                 622.53273550542417};

/// p^(m)(s), m = 0..4, in double. Real-time safe.
inline void derivatives(double s, double* p) noexcept {
  TrajSegment seg;
  seg.duration = 1.0;
  seg.degree = kTrajDegree;
  for (int j = 0; j < kTrajCoefficients; ++j) seg.c[j] = kSigmaCoefficients[j];
  evaluate_segment(seg, s, 2.0, p);
}
}  // namespace rest_to_rest

/// Flatness inverse dynamics of eq. (1): the torque u that makes q1 follow y
/// with derivatives y[0..4] (no disturbance). Real-time safe.
inline double flatness_torque(const PlantParams& p, const double* y) noexcept {
  const double th1 = p.link_inertia + p.motor_inertia;
  const double th2 = p.gravity_torque * p.motor_inertia / p.stiffness;
  const double th3 = p.gravity_torque;
  const double th4 = p.link_inertia * p.motor_inertia / p.stiffness;
  const double sy = std::sin(y[0]), cy = std::cos(y[0]);
  return th1 * y[2] + th2 * (cy * y[2] - sy * y[1] * y[1]) + th3 * sy + th4 * y[4];
}

/// What the torque check compares against: the nominal plant of eq. (1) and
/// the controller's torque limit. (Friction hook: see the top of the file.)
struct TrajectoryModel {
  PlantParams plant{};
  double torque_limit = std::numeric_limits<double>::infinity();  ///< N m, > 0; inf: none
};

enum class Feasibility : std::int32_t {
#define FJ_X(C, name, text, value, doc) name = value,
  FJ_TRAJ_FEASIBILITY_LIST(FJ_X)
#undef FJ_X
};

inline const char* feasibility_name(Feasibility f) noexcept {
  switch (f) {
    case Feasibility::off: return "off";
    case Feasibility::error: return "error";
    case Feasibility::stretch: return "stretch";
  }
  return "unknown";
}

/// One waypoint: go to target, then hold it for dwell.
struct Move {
  double target = 0.0;    ///< rad
  double dwell = 0.0;     ///< hold after arriving [s], >= 0
  double duration = 0.0;  ///< lower bound of the move's duration [s], >= 0 (0: the limits decide)
};

/// One field of every move (the key table's list rows reference.move_targets,
/// move_dwells and move_durations convert to and from it: c_api_config.cpp).
struct MoveColumn {
  Move* moves;
  double Move::*field;
};
struct ConstMoveColumn {
  const Move* moves;
  double Move::*field;
};

/// reference.kind = "moves": every field is checked by validate().
struct MovesSpec {
  double start = 0.0;         ///< rad: y_d before the first move
  double initial_hold = 0.0;  ///< s, >= 0: hold at start before the first move (the idle start)
  int n_moves = 0;            ///< 0..kMaxMoves
  Move moves[kMaxMoves]{};
  double max_velocity = std::numeric_limits<double>::infinity();      ///< rad/s, > 0; inf: none
  double max_acceleration = std::numeric_limits<double>::infinity();  ///< rad/s^2, > 0; inf: none
  double max_jerk = std::numeric_limits<double>::infinity();          ///< rad/s^3, > 0; inf: none
  Feasibility feasibility = Feasibility::off;
  double torque_fraction = 1.0;  ///< (0, 1]: the moves may use this share of the torque limit

  MoveColumn column(double Move::*field) noexcept { return {moves, field}; }
  ConstMoveColumn column(double Move::*field) const noexcept { return {moves, field}; }

  Status validate(Diagnostic* diag) const noexcept {
    if (Status s = check_finite(start, "reference.start", diag); s != Status::ok) return s;
    if (Status s = check_non_negative(initial_hold, "reference.initial_hold", diag); s != Status::ok) return s;
    if (n_moves < 0 || n_moves > kMaxMoves)
      return fail(diag, Status::out_of_range, "reference.move_targets: at most %d moves (got %d)", kMaxMoves, n_moves);
    for (int i = 0; i < n_moves; ++i) {
      char name[64];
      std::snprintf(name, sizeof(name), "reference.move_targets[%d]", i);
      if (Status s = check_finite(moves[i].target, name, diag); s != Status::ok) return s;
      std::snprintf(name, sizeof(name), "reference.move_dwells[%d]", i);
      if (Status s = check_non_negative(moves[i].dwell, name, diag); s != Status::ok) return s;
      std::snprintf(name, sizeof(name), "reference.move_durations[%d]", i);
      if (Status s = check_non_negative(moves[i].duration, name, diag); s != Status::ok) return s;
    }
    const double limits[3] = {max_velocity, max_acceleration, max_jerk};
    const char* names[3] = {"reference.max_velocity", "reference.max_acceleration", "reference.max_jerk"};
    for (int k = 0; k < 3; ++k) {
      if (std::isnan(limits[k]) || !(limits[k] > 0.0))
        return fail(diag, std::isnan(limits[k]) ? Status::not_finite : Status::non_positive,
                    "%s must be > 0 (inf: no limit; got %g)", names[k], limits[k]);
    }
    if (feasibility != Feasibility::off && feasibility != Feasibility::error && feasibility != Feasibility::stretch)
      return fail(diag, Status::bad_kind, "reference.feasibility must be off, error or stretch (got %d)",
                  static_cast<int>(feasibility));
    if (!std::isfinite(torque_fraction) || !(torque_fraction > 0.0) || torque_fraction > 1.0)
      return fail(diag, Status::out_of_range, "reference.torque_fraction must be in (0, 1] (got %g)",
                  torque_fraction);
    return Status::ok;
  }
};

/// Which bound set a move's duration.
enum class MoveBound : std::int32_t { none = 0, duration = 1, velocity = 2, acceleration = 3, jerk = 4, torque = 5 };

inline const char* move_bound_name(MoveBound b) noexcept {
  switch (b) {
    case MoveBound::none: return "none";
    case MoveBound::duration: return "duration";
    case MoveBound::velocity: return "velocity";
    case MoveBound::acceleration: return "acceleration";
    case MoveBound::jerk: return "jerk";
    case MoveBound::torque: return "torque";
  }
  return "unknown";
}

/// The plan of one move (diagnostics; double in every build).
struct MovePlan {
  double start_time = 0.0;  ///< s
  double duration = 0.0;    ///< s (0: no motion)
  double peak_torque = 0.0;       ///< max |u| along the move on the nominal model [N m]
  double peak_torque_time = 0.0;  ///< s, where it occurs
  MoveBound bound = MoveBound::none;
};

/// u(s; x) = G(s) + P(s) x + Q(s) x^2 along one move (top of file), with the
/// grid-and-refine searches of the torque check. Double; configure-time only.
class MoveTorque {
 public:
  static constexpr int kGrid = 512;           ///< intervals of s in [0, 1]
  static constexpr int kRefineCandidates = 3;  ///< grid extrema refined
  static constexpr int kGoldenIterations = 60;

  MoveTorque(const PlantParams& p, double y0, double delta) noexcept
      : y0_(y0),
        delta_(delta),
        th1_(p.link_inertia + p.motor_inertia),
        th2_(p.gravity_torque * p.motor_inertia / p.stiffness),
        th3_(p.gravity_torque),
        th4_(p.link_inertia * p.motor_inertia / p.stiffness) {}

  /// G, P, Q at s. (Friction hook: the plant's friction terms go here.)
  void terms(double s, double* g, double* pc, double* qc) const noexcept {
    double p[kTrajOrder + 1];
    rest_to_rest::derivatives(s, p);
    const double y = y0_ + delta_ * p[0];
    const double sy = std::sin(y), cy = std::cos(y);
    *g = th3_ * sy;
    *pc = (th1_ + th2_ * cy) * delta_ * p[2] - th2_ * sy * delta_ * delta_ * p[1] * p[1];
    *qc = th4_ * delta_ * p[4];
  }

  double torque(double s, double x) const noexcept {
    double g, pc, qc;
    terms(s, &g, &pc, &qc);
    return g + x * (pc + x * qc);
  }

  /// max over s of |u(s; x)|; *s_at = where. No heap; ~700 evaluations of u
  /// (the grid, then 3 x 62 golden-section steps): configure-time.
  double peak(double x, double* s_at) const noexcept {
    auto f = [this, x](double s) { return -std::fabs(torque(s, x)); };
    return -minimize(f, s_at);
  }

  /// min over s of x*(s) (top of file): every x in [0, result) fits |u| < limit.
  /// +inf: no x is infeasible; 0: the path holds a position that needs >= limit.
  double feasible_x(double limit, double* s_at) const noexcept {
    auto f = [this, limit](double s) {
      double g, pc, qc;
      terms(s, &g, &pc, &qc);
      if (!(std::fabs(g) < limit)) return 0.0;
      const double up = smallest_positive_root(qc, pc, g - limit);
      const double down = smallest_positive_root(qc, pc, g + limit);
      return up < down ? up : down;
    };
    return minimize(f, s_at);
  }

  /// Smallest positive root of a x^2 + b x + c (c != 0); +inf if none.
  static double smallest_positive_root(double a, double b, double c) noexcept {
    constexpr double inf = std::numeric_limits<double>::infinity();
    if (a == 0.0) {
      if (b == 0.0) return inf;
      const double r = -c / b;
      return r > 0.0 ? r : inf;
    }
    const double disc = b * b - 4.0 * a * c;
    if (disc < 0.0) return inf;
    const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));  // q != 0 since c != 0
    const double r1 = q / a, r2 = c / q;
    double r = inf;
    if (r1 > 0.0) r = r1;
    if (r2 > 0.0 && r2 < r) r = r2;
    return r;
  }

 private:
  /// min over s in [0, 1] of f: the grid, then golden-section search around
  /// the kRefineCandidates smallest local grid minima (and the ends).
  template <typename F>
  static double minimize(F f, double* s_at) noexcept {
    // One pass over the grid (no array: the stack of a firmware configure stays small).
    constexpr double h = 1.0 / kGrid;
    int cand[kRefineCandidates];
    double cand_v[kRefineCandidates];
    int n_cand = 0;
    double best = 0.0, best_s = 0.0;
    double v_prev = 0.0, v_cur = f(0.0);
    for (int i = 0; i <= kGrid; ++i) {
      const double v_next = i < kGrid ? f((i + 1) * h) : 0.0;
      if (i == 0 || v_cur < best) {
        best = v_cur;
        best_s = i * h;
      }
      const bool local = (i == 0 || v_cur <= v_prev) && (i == kGrid || v_cur <= v_next);
      if (local) {
        if (n_cand < kRefineCandidates) {
          cand[n_cand] = i;
          cand_v[n_cand++] = v_cur;
        } else {
          int worst = 0;
          for (int c = 1; c < n_cand; ++c)
            if (cand_v[c] > cand_v[worst]) worst = c;
          if (v_cur < cand_v[worst]) {
            cand[worst] = i;
            cand_v[worst] = v_cur;
          }
        }
      }
      v_prev = v_cur;
      v_cur = v_next;
    }
    constexpr double ratio = 0.6180339887498949;
    for (int c = 0; c < n_cand; ++c) {
      const int i = cand[c];
      double a = i > 0 ? (i - 1) * h : 0.0, b = i < kGrid ? (i + 1) * h : 1.0;
      double x1 = b - ratio * (b - a), x2 = a + ratio * (b - a);
      double f1 = f(x1), f2 = f(x2);
      for (int it = 0; it < kGoldenIterations; ++it) {
        if (f1 <= f2) {
          b = x2;
          x2 = x1;
          f2 = f1;
          x1 = b - ratio * (b - a);
          f1 = f(x1);
        } else {
          a = x1;
          x1 = x2;
          f1 = f2;
          x2 = a + ratio * (b - a);
          f2 = f(x2);
        }
      }
      const double s = f1 <= f2 ? x1 : x2, fs = f1 <= f2 ? f1 : f2;
      if (fs < best) {
        best = fs;
        best_s = s;
      }
    }
    if (s_at != nullptr) *s_at = best_s;
    return best;
  }

  double y0_, delta_, th1_, th2_, th3_, th4_;
};

/// Plans the duration of every move of spec (top of file). On success
/// plans[0, n_moves) are filled; on failure diag names the move and nothing
/// else is meaningful. Double, no heap; configure-time.
inline Status plan_moves(const MovesSpec& spec, const TrajectoryModel& model, MovePlan* plans,
                         Diagnostic* diag) noexcept {
  if (Status s = spec.validate(diag); s != Status::ok) return s;
  if (Status s = model.plant.validate(diag); s != Status::ok) return s;
  if (std::isnan(model.torque_limit) || !(model.torque_limit > 0.0))
    return fail(diag, Status::non_positive, "controller.torque_limit must be > 0 (got %g)", model.torque_limit);
  const bool check = spec.feasibility != Feasibility::off && std::isfinite(model.torque_limit);
  const double limit = spec.torque_fraction * model.torque_limit;
  const double mgl = model.plant.gravity_torque;
  if (check && !(std::fabs(mgl * std::sin(spec.start)) < limit))
    return fail(diag, Status::out_of_range,
                "reference.start = %g rad: holding it needs %.4g N m >= torque_fraction %g x torque_limit %g = %.4g N m",
                spec.start, std::fabs(mgl * std::sin(spec.start)), spec.torque_fraction, model.torque_limit, limit);
  double y_prev = spec.start;
  double t = spec.initial_hold;
  for (int i = 0; i < spec.n_moves; ++i) {
    const Move& mv = spec.moves[i];
    MovePlan& plan = plans[i];
    plan = MovePlan{};
    plan.start_time = t;
    const double delta = mv.target - y_prev;
    const double ad = std::fabs(delta);
    // Kinematic bounds (closed form).
    double tk = mv.duration;
    MoveBound bound = mv.duration > 0.0 ? MoveBound::duration : MoveBound::none;
    if (ad > 0.0) {
      const double cand[3] = {ad * rest_to_rest::kPeak[1] / spec.max_velocity,
                              std::sqrt(ad * rest_to_rest::kPeak[2] / spec.max_acceleration),
                              std::cbrt(ad * rest_to_rest::kPeak[3] / spec.max_jerk)};
      const MoveBound which[3] = {MoveBound::velocity, MoveBound::acceleration, MoveBound::jerk};
      for (int k = 0; k < 3; ++k)
        if (cand[k] > tk) {
          tk = cand[k];
          bound = which[k];
        }
    }
    double duration = tk;
    if (ad > 0.0) {
      const MoveTorque mt(model.plant, y_prev, delta);
      if (check) {
        double s_x = 0.0;
        const double xs = mt.feasible_x(limit, &s_x);
        if (!(xs > 0.0)) {
          double p[kTrajOrder + 1];
          rest_to_rest::derivatives(s_x, p);
          const double y = y_prev + delta * p[0];
          return fail(diag, Status::out_of_range,
                      "reference.moves[%d] (%g -> %g rad) passes y = %.4g rad, where holding needs %.4g N m >= "
                      "torque_fraction %g x torque_limit %g = %.4g N m: no duration fits",
                      i, y_prev, mv.target, y, std::fabs(mgl * std::sin(y)), spec.torque_fraction,
                      model.torque_limit, limit);
        }
        const double t_tq = std::isfinite(xs) ? 1.0 / std::sqrt(xs) : 0.0;
        bool fits = false;
        if (tk > 0.0) {
          double s_pk = 0.0;
          const double pk = mt.peak(1.0 / (tk * tk), &s_pk);
          fits = pk <= limit;
          if (!fits && spec.feasibility == Feasibility::error) {
            return fail(diag, Status::out_of_range,
                        "reference.moves[%d] (%g -> %g rad in %.4g s) needs %.4g N m (t = %.4g s) > torque_fraction "
                        "%g x torque_limit %g = %.4g N m; it fits from %.4g s on (feasibility = stretch)",
                        i, y_prev, mv.target, tk, pk, t + s_pk * tk, spec.torque_fraction, model.torque_limit,
                        limit, t_tq);
          }
        } else if (spec.feasibility == Feasibility::error) {
          return fail(diag, Status::out_of_range,
                      "reference.moves[%d] (%g -> %g rad) has no duration to check: set its duration, a velocity, "
                      "acceleration or jerk limit, or feasibility = stretch (the fastest move within the torque "
                      "limit: %.4g s)",
                      i, y_prev, mv.target, t_tq);
        }
        if (!fits && t_tq > duration) {  // stretch
          duration = t_tq;
          bound = MoveBound::torque;
        }
      } else if (!(tk > 0.0)) {
        return fail(diag, Status::out_of_range,
                    "reference.moves[%d] (%g -> %g rad) has no duration: set its duration, a velocity, acceleration "
                    "or jerk limit, or feasibility = stretch with a torque limit",
                    i, y_prev, mv.target);
      }
      if (!(duration > 0.0))
        return fail(diag, Status::out_of_range, "reference.moves[%d] (%g -> %g rad) has no duration", i, y_prev,
                    mv.target);
      double s_pk = 0.0;
      plan.peak_torque = mt.peak(1.0 / (duration * duration), &s_pk);
      plan.peak_torque_time = t + s_pk * duration;
      if (!std::isfinite(duration) || !std::isfinite(plan.peak_torque))
        return fail(diag, Status::out_of_range, "reference.moves[%d]: its duration %g s is not usable", i, duration);
    } else {
      plan.peak_torque = std::fabs(mgl * std::sin(y_prev));
      plan.peak_torque_time = t;
    }
    plan.duration = duration;
    plan.bound = bound;
    t += duration + mv.dwell;
    if (!std::isfinite(t))
      return fail(diag, Status::out_of_range, "reference.moves[%d]: the trajectory's end time overflows", i);
    y_prev = mv.target;
  }
  return Status::ok;
}

/// Worst discontinuity of a segment list (configure_segments).
struct ContinuityReport {
  double worst_relative = 0.0;  ///< jump / the derivative's peak
  double worst_jump = 0.0;      ///< in the derivative's units
  int worst_order = 0;          ///< m of y^(m)
  int worst_break = -1;         ///< i: between segments i and i + 1 (-1: none)
  double worst_time = 0.0;      ///< s
  double peak[kTrajOrder + 1] = {0.0, 0.0, 0.0, 0.0, 0.0};  ///< max |y^(m)| (TrajectoryT::kPeakPoints per segment)
};

/// Converts one piece in the local power basis, y = sum_j a[j] (t - t0)^j
/// (j = 0..degree, scipy PPoly's coefficients reversed), to the sigma
/// basis. Double, configure-time; false if degree is out of range or T <= 0.
template <typename Scalar>
bool make_segment(double t0, double duration, const double* a, int degree, TrajSegmentT<Scalar>* out) noexcept {
  if (degree < 0 || degree > kTrajDegree || !(duration > 0.0)) return false;
  // t - t0 = h (sigma + 1), h = T/2: c_k = sum_{j >= k} a_j h^j binom(j, k).
  const double h = 0.5 * duration;
  double c[kTrajCoefficients] = {};
  double hj = 1.0;
  for (int j = 0; j <= degree; ++j) {
    double binom = 1.0;  // binom(j, k)
    for (int k = 0; k <= j; ++k) {
      c[k] += a[j] * hj * binom;
      binom = binom * (j - k) / (k + 1);
    }
    hj *= h;
  }
  out->t0 = static_cast<Scalar>(t0);
  out->duration = static_cast<Scalar>(duration);
  out->degree = degree;
  for (int j = 0; j < kTrajCoefficients; ++j) out->c[j] = static_cast<Scalar>(c[j]);
  return true;
}

/// The generator: a piecewise-polynomial y_d with derivatives 0..4 (top of file).
template <typename Scalar>
class TrajectoryT {
 public:
  using S = Scalar;
  using Segment = TrajSegmentT<Scalar>;
  /// Points per segment (sigma = -1 .. 1, evenly) at which check_segments
  /// takes each derivative's peak, the scale of the continuity tolerance.
  static constexpr int kPeakPoints = 17;

  TrajectoryT() noexcept { reset(); }

  /// reference.kind = "moves": plans the durations (limits and torque check
  /// against model), then writes the segments into the object's own storage.
  /// dt = the sample period of step(). On failure nothing changes. No heap,
  /// no exception; may take milliseconds.
  Status configure_moves(const MovesSpec& spec, const TrajectoryModel& model, double dt, Diagnostic* diag) noexcept {
    if (Status s = check_positive(dt, "simulation.dt", diag); s != Status::ok) return s;
    MovePlan plans[kMaxMoves];
    if (Status s = plan_moves(spec, model, plans, diag); s != Status::ok) return s;
    int n = 0;
    auto hold = [this, &n](double t0, double duration, double y) {
      Segment& g = own_[n++];
      g = Segment{};
      g.t0 = static_cast<S>(t0);
      g.duration = static_cast<S>(duration);
      g.degree = 0;
      g.c[0] = static_cast<S>(y);
    };
    if (spec.initial_hold > 0.0) hold(0.0, spec.initial_hold, spec.start);
    double y_prev = spec.start;
    for (int i = 0; i < spec.n_moves; ++i) {
      const Move& mv = spec.moves[i];
      const MovePlan& p = plans[i];
      const double delta = mv.target - y_prev;
      if (p.duration > 0.0) {
        if (delta != 0.0) {
          Segment& g = own_[n++];
          g = Segment{};
          g.t0 = static_cast<S>(p.start_time);
          g.duration = static_cast<S>(p.duration);
          g.degree = kTrajDegree;
          for (int j = 0; j < kTrajCoefficients; ++j)
            g.c[j] = static_cast<S>(delta * rest_to_rest::kSigmaCoefficients[j]);
          g.c[0] = static_cast<S>(y_prev + 0.5 * delta);
        } else {
          hold(p.start_time, p.duration, y_prev);
        }
      }
      if (mv.dwell > 0.0) hold(p.start_time + p.duration, mv.dwell, mv.target);
      y_prev = mv.target;
    }
    for (int i = 0; i < spec.n_moves; ++i) plans_[i] = plans[i];
    n_plans_ = spec.n_moves;
    external_ = nullptr;
    n_ = n;
    dt_ = static_cast<S>(dt);
    dt_lo_ = static_cast<S>(dt - static_cast<double>(dt_));
    first_value_ = static_cast<S>(spec.start);
    end_value_ = static_cast<S>(y_prev);
    end_time_ = n > 0 ? own_[n - 1].t0 + own_[n - 1].duration : S(0);
    reset();
    return Status::ok;
  }

  /// reference.kind = "samples": segments[0, n) in the caller's storage, which
  /// must outlive this object's use of it and stay unchanged. Validated (top
  /// of file); continuity: every jump of y^(m) at a break <= tolerance x the
  /// peak of |y^(m)| over the segments (kPeakPoints per segment). report (optional) gets the worst jump,
  /// also on failure. On failure nothing changes. No heap; O(n).
  Status configure_segments(const Segment* segments, int n, double dt, double tolerance, Diagnostic* diag,
                            ContinuityReport* report = nullptr) noexcept {
    if (Status s = check_positive(dt, "simulation.dt", diag); s != Status::ok) return s;
    if (Status s = check_segments(segments, n, tolerance, diag, report); s != Status::ok) return s;
    external_ = segments;
    n_ = n;
    n_plans_ = 0;
    dt_ = static_cast<S>(dt);
    dt_lo_ = static_cast<S>(dt - static_cast<double>(dt_));
    double d[kTrajOrder + 1];
    value_at(segments[0], -1.0, d);
    first_value_ = static_cast<S>(d[0]);
    value_at(segments[n - 1], 1.0, d);
    end_value_ = static_cast<S>(d[0]);
    end_time_ = segments[n - 1].t0 + segments[n - 1].duration;
    reset();
    return Status::ok;
  }

  /// The checks of configure_segments without installing anything.
  static Status check_segments(const Segment* segments, int n, double tolerance, Diagnostic* diag,
                               ContinuityReport* report = nullptr) noexcept {
    ContinuityReport r;
    if (report != nullptr) *report = r;
    if (segments == nullptr) return fail(diag, Status::null_pointer, "reference samples: no segments given");
    if (n < 1) return fail(diag, Status::bad_length, "reference samples: at least one segment (got %d)", n);
    if (!std::isfinite(tolerance) || tolerance < 0.0)
      return fail(diag, Status::out_of_range, "reference samples: continuity tolerance must be >= 0 (got %g)",
                  tolerance);
    constexpr double eps = static_cast<double>(std::numeric_limits<S>::epsilon());
    for (int i = 0; i < n; ++i) {
      const Segment& g = segments[i];
      const double t0 = static_cast<double>(g.t0), dur = static_cast<double>(g.duration);
      if (!std::isfinite(t0) || !std::isfinite(dur))
        return fail(diag, Status::not_finite, "reference samples: segment %d has a non-finite start or duration", i);
      if (!(dur > 0.0))
        return fail(diag, Status::out_of_range,
                    "reference samples: segment %d (t = %.9g s) has duration %g s; the breaks must increase", i, t0,
                    dur);
      if (g.degree < 0 || g.degree > kTrajDegree)
        return fail(diag, Status::out_of_range, "reference samples: segment %d has degree %d (0..%d)", i,
                    static_cast<int>(g.degree), kTrajDegree);
      for (int j = 0; j < kTrajCoefficients; ++j) {
        const double c = static_cast<double>(g.c[j]);
        if (!std::isfinite(c))
          return fail(diag, Status::not_finite, "reference samples: segment %d (t = %.9g s), coefficient %d is %g", i,
                      t0, j, c);
        if (j > g.degree && c != 0.0)
          return fail(diag, Status::out_of_range,
                      "reference samples: segment %d has degree %d but coefficient %d = %g is not zero", i,
                      static_cast<int>(g.degree), j, c);
      }
      if (i > 0) {
        const double prev_end = static_cast<double>(segments[i - 1].t0) + static_cast<double>(segments[i - 1].duration);
        const double gap = std::fabs(t0 - prev_end);
        if (gap > 8.0 * eps * std::fmax(1.0, std::fabs(t0)))
          return fail(diag, Status::out_of_range,
                      "reference samples: segment %d starts at %.12g s, segment %d ends at %.12g s: the breaks must be "
                      "contiguous and increasing",
                      i, t0, i - 1, prev_end);
      }
    }
    // Continuity of y^(0..4) at every break, relative to each derivative's
    // peak over the samples (every segment evaluated at kPeakPoints points).
    for (int i = 0; i < n; ++i) {
      for (int q = 0; q < kPeakPoints; ++q) {
        double d[kTrajOrder + 1];
        value_at(segments[i], -1.0 + 2.0 * q / (kPeakPoints - 1), d);
        for (int m = 0; m <= kTrajOrder; ++m) r.peak[m] = std::fmax(r.peak[m], std::fabs(d[m]));
      }
    }
    for (int i = 0; i + 1 < n; ++i) {
      double end[kTrajOrder + 1], next[kTrajOrder + 1];
      value_at(segments[i], 1.0, end);
      value_at(segments[i + 1], -1.0, next);
      for (int m = 0; m <= kTrajOrder; ++m) {
        const double jump = std::fabs(next[m] - end[m]);
        const double rel = r.peak[m] > 0.0 ? jump / r.peak[m] : (jump > 0.0 ? std::numeric_limits<double>::infinity() : 0.0);
        if (r.worst_break < 0 || rel > r.worst_relative) {
          r.worst_relative = rel;
          r.worst_jump = jump;
          r.worst_order = m;
          r.worst_break = i;
          r.worst_time = static_cast<double>(segments[i + 1].t0);
        }
      }
    }
    if (report != nullptr) *report = r;
    if (!std::isfinite(r.worst_relative) || r.worst_relative > tolerance) {
      static const char* const units[kTrajOrder + 1] = {"rad", "rad/s", "rad/s^2", "rad/s^3", "rad/s^4"};
      return fail(diag, Status::out_of_range,
                  "reference samples: y_d^(%d) jumps by %.3g %s at t = %.9g s (from segment %d to %d of %d), %.3g of "
                  "its peak %.3g > tolerance %g: the data are too rough for a C4 reference",
                  r.worst_order, r.worst_jump, units[r.worst_order], r.worst_time, r.worst_break, r.worst_break + 1, n,
                  r.worst_relative, r.peak[r.worst_order], tolerance);
    }
    return Status::ok;
  }

  /// Back to sample k = 0 (t = 0). Real-time safe, O(log n).
  void reset() noexcept {
    k_ = 0;
    j_ = 0;
    hint_ = 0;
    hint_rate_ = S(0);
    off_ = S(0);
    rate_ = S(0);
    const Segment* g = segs();
    if (n_ == 0) {
      cur_ = 0;  // == n_: after the end
      return;
    }
    hint_rate_ = S(2) / g[0].duration;
    if (S(0) < g[0].t0) {
      cur_ = -1;
      off_ = -g[0].t0;
      return;
    }
    const int i = find(S(0));
    cur_ = i;
    if (i < n_) {
      off_ = S(0) - g[i].t0;
      rate_ = S(2) / g[i].duration;
    }
  }

  /// d[0..4] = y_d^(0..4) at t_k = k dt, then k advances. Call once per
  /// sample from reset(). Real-time safe, O(1) amortized.
  void step(S* d) noexcept {
    const Segment* g = segs();
    const S j = static_cast<S>(j_);
    S tau = off_ + (j * dt_ + j * dt_lo_);
    if (cur_ < 0 && tau >= S(0)) {
      cur_ = 0;
      off_ = tau;
      j_ = 0;
      rate_ = S(2) / g[0].duration;
    }
    while (cur_ >= 0 && cur_ < n_ && tau >= g[cur_].duration) {
      tau -= g[cur_].duration;
      off_ = tau;
      j_ = 0;
      ++cur_;
      if (cur_ < n_) rate_ = S(2) / g[cur_].duration;
    }
    ++j_;
    ++k_;
    if (cur_ < 0) {
      hold(first_value_, d);
    } else if (cur_ >= n_) {
      hold(end_value_, d);
    } else {
      evaluate_segment(g[cur_], tau, rate_, d);
    }
  }

  /// d[0..4] = y_d^(0..4) at any t [s]. Real-time safe: O(1) when t stays in
  /// the last segment used or moves to the next one, else O(log n).
  void evaluate(S t, S* d) noexcept {
    const Segment* g = segs();
    if (n_ == 0 || !(t >= g[0].t0)) {
      hold(n_ == 0 ? end_value_ : first_value_, d);
      return;
    }
    if (t >= end_time_) {
      hold(end_value_, d);
      return;
    }
    int i = hint_;
    if (!(t >= g[i].t0 && t < g[i].t0 + g[i].duration)) {
      if (i + 1 < n_ && t >= g[i + 1].t0 && t < g[i + 1].t0 + g[i + 1].duration) {
        i = i + 1;
      } else {
        i = find(t);
        if (i >= n_) i = n_ - 1;
      }
      hint_ = i;
      hint_rate_ = S(2) / g[i].duration;
    }
    evaluate_segment(g[i], t - g[i].t0, hint_rate_, d);
  }

  int n_segments() const noexcept { return n_; }
  const Segment& segment(int i) const noexcept { return segs()[i]; }
  /// Moves: the plan of move i (duration, the bound that set it, peak torque).
  int n_moves() const noexcept { return n_plans_; }
  const MovePlan& move_plan(int i) const noexcept { return plans_[i]; }
  /// End of the last segment [s]; y_d holds its last value after it.
  S end_time() const noexcept { return end_time_; }
  S end_value() const noexcept { return end_value_; }
  S sample_period() const noexcept { return dt_; }
  /// Samples stepped since reset().
  std::int64_t sample_index() const noexcept { return k_; }

 private:
  const Segment* segs() const noexcept { return external_ != nullptr ? external_ : own_; }

  static void hold(S y, S* d) noexcept {
    d[0] = y;
    for (int m = 1; m <= kTrajOrder; ++m) d[m] = S(0);
  }

  /// y^(0..4) of g at sigma = -1 or +1, in double (validation).
  static void value_at(const Segment& g, double sigma, double* d) noexcept {
    TrajSegment gd;
    gd.t0 = 0.0;
    gd.duration = static_cast<double>(g.duration);
    gd.degree = g.degree;
    for (int j = 0; j < kTrajCoefficients; ++j) gd.c[j] = static_cast<double>(g.c[j]);
    const double rate = 2.0 / gd.duration;
    evaluate_segment(gd, (sigma + 1.0) / rate, rate, d);
  }

  /// The last segment i with t0_i <= t (0 if t is before all); n_ > 0.
  int find(S t) const noexcept {
    const Segment* g = segs();
    int lo = 0, hi = n_ - 1;
    if (t >= g[hi].t0 + g[hi].duration) return n_;
    while (lo < hi) {
      const int mid = lo + (hi - lo + 1) / 2;
      if (g[mid].t0 <= t) {
        lo = mid;
      } else {
        hi = mid - 1;
      }
    }
    return lo;
  }

  Segment own_[kMaxMoveSegments]{};
  const Segment* external_ = nullptr;  ///< samples: the caller's storage
  int n_ = 0;
  MovePlan plans_[kMaxMoves]{};
  int n_plans_ = 0;
  S dt_ = S(0.001);
  S dt_lo_ = S(0);  ///< dt - dt_ (0 in double): float(1e-3) alone drifts 4.7e-8 s per sample
  S first_value_ = S(0), end_value_ = S(0), end_time_ = S(0);
  // Cursor of step(): segment cur_ (-1 before the first, n_ after the last),
  // j_ samples since entering it, off_ its local time at entry, rate_ = 2/T.
  int cur_ = 0;
  std::int64_t j_ = 0;
  std::int64_t k_ = 0;
  S off_ = S(0), rate_ = S(0);
  // Cursor of evaluate().
  int hint_ = 0;
  S hint_rate_ = S(0);
};

using Trajectory = TrajectoryT<double>;

}  // namespace flexjoint
