// flexjoint: a configured controller's computed data as two flat arrays, and back (issue 23 item 2:
// `flexjoint export-c`, fj_ctrl_export / fj_ctrl_init_exported).
//
// configure() runs the heavy numerics (matrix exponentials, the lqg's Riccati equation, the dob's
// pole placement); the firmware need not: the host configures, exports every member configure()
// computed, and the firmware loads them (init_exported: validate the config, load, reset).
//
// Each law class lists those members once, in one member template
//   template <class V> void visit_data(V& v) { v(member_a); v(member_b); sub.visit_data(v); ... }
// (the configuration members only: the state is what reset() sets). A visitor V is a DataVisitor
// below; it flattens
//   floating point (double, float)           -> data  (a double each: exact for float too)
//   integers, bool, enums                    -> ints  (an int64 each: a sample index such as the
//                                               aof's k_commit_ sentinel exceeds 2^53)
//   fixed-size Eigen matrices / arrays       -> their coefficients, column-major
//   C arrays                                 -> their elements in order
//   ControllerConfig                         -> nothing: it comes from the exported fj_config (the
//                                               reader assigns the validated setup's)
//   any other class                          -> its own visit_data
// Format of the arrays (kExportFormat):
//   ints[0..7] = {kExportMagic, kExportFormat, kind, FJ ABI version, n_data, n_ints,
//                 sizeof(Scalar) of the writer (8: double), the writer's kStateSize total}
//   data[0]    = dt (checked against the config's: the data belong to that config)
//   then the visited members in visit order (Controller::visit_data).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include "flexjoint/controller_config.hpp"
#include "flexjoint/eigen.hpp"

namespace flexjoint {

inline constexpr std::int64_t kExportMagic = 0x666a6578;  // "fjex"
inline constexpr std::int64_t kExportFormat = 1;
inline constexpr int kExportHeaderInts = 8;
enum : int {
  kExportIntMagic = 0,
  kExportIntFormat = 1,
  kExportIntKind = 2,
  kExportIntAbi = 3,
  kExportIntNData = 4,
  kExportIntNInts = 5,
  kExportIntScalar = 6,
  kExportIntStateSize = 7
};

namespace detail {
template <typename T, typename = void>
struct IsEigenDense : std::false_type {};
template <typename T>
struct IsEigenDense<T, std::void_t<typename T::Scalar, decltype(std::declval<T&>().data()),
                                   decltype(T::RowsAtCompileTime)>>
    : std::bool_constant<std::is_base_of_v<Eigen::DenseBase<T>, T>> {};
}  // namespace detail

/// The dispatch of a visited member to Derived's real(x) / integer(x) / config(x) (see top of file).
template <class Derived>
struct DataVisitor {
  template <typename T>
  void operator()(T& x) noexcept {
    if constexpr (std::is_floating_point_v<T>) {
      derived().real(x);
    } else if constexpr (std::is_integral_v<T> || std::is_enum_v<T>) {
      derived().integer(x);
    } else if constexpr (std::is_array_v<T>) {
      for (auto& e : x) (*this)(e);
    } else if constexpr (detail::IsEigenDense<T>::value) {
      static_assert(T::SizeAtCompileTime > 0, "only fixed-size matrices are exported");
      static_assert(!(T::Flags & Eigen::RowMajorBit) || T::RowsAtCompileTime == 1 || T::ColsAtCompileTime == 1,
                    "matrices are exported column-major");
      for (Eigen::Index i = 0; i < x.size(); ++i) (*this)(x.data()[i]);
    } else if constexpr (std::is_same_v<T, ControllerConfig>) {
      derived().config(x);
    } else {
      x.visit_data(derived());
    }
  }

 private:
  Derived& derived() noexcept { return static_cast<Derived&>(*this); }
};

/// Counts (data == nullptr) or writes the visited members; a write past a capacity is counted,
/// never stored (the caller compares the counts with the capacities).
class ExportWriter : public DataVisitor<ExportWriter> {
 public:
  ExportWriter(double* data, std::size_t n_data, std::int64_t* ints, std::size_t n_ints) noexcept
      : data_(data), cap_data_(n_data), ints_(ints), cap_ints_(n_ints) {}
  template <typename T>
  void real(T& x) noexcept {
    if (data_ != nullptr && n_data_ < cap_data_) data_[n_data_] = static_cast<double>(x);
    ++n_data_;
  }
  template <typename T>
  void integer(T& x) noexcept {
    if (ints_ != nullptr && n_ints_ < cap_ints_) ints_[n_ints_] = static_cast<std::int64_t>(x);
    ++n_ints_;
  }
  void config(ControllerConfig&) noexcept {}
  std::size_t n_data() const noexcept { return n_data_; }
  std::size_t n_ints() const noexcept { return n_ints_; }

 private:
  double* data_;
  std::size_t cap_data_;
  std::int64_t* ints_;
  std::size_t cap_ints_;
  std::size_t n_data_ = 0, n_ints_ = 0;
};

/// Loads the visited members from arrays of the counts a writer produced (checked by the caller);
/// ok() turns false at the first value that does not fit its member (an integer out of range, a
/// bool not 0 / 1, a float overflowing), and *index says where.
class ExportReader : public DataVisitor<ExportReader> {
 public:
  ExportReader(const double* data, std::size_t n_data, const std::int64_t* ints, std::size_t n_ints,
               const ControllerConfig& config) noexcept
      : data_(data), cap_data_(n_data), ints_(ints), cap_ints_(n_ints), config_(config) {}
  template <typename T>
  void real(T& x) noexcept {
    if (n_data_ >= cap_data_) {
      truncated_ = true;
      fail(false, n_data_);
    } else {
      const double v = data_[n_data_];
      if constexpr (!std::is_same_v<T, double>) {
        if (std::isfinite(v) && !(std::fabs(v) <= static_cast<double>(std::numeric_limits<T>::max())))
          fail(false, n_data_);
      }
      if (ok_) x = static_cast<T>(v);
    }
    ++n_data_;
  }
  template <typename T>
  void integer(T& x) noexcept {
    if (n_ints_ >= cap_ints_) {
      truncated_ = true;
      fail(true, n_ints_);
    } else {
      const std::int64_t v = ints_[n_ints_];
      if constexpr (std::is_same_v<T, bool>) {
        if (v != 0 && v != 1) fail(true, n_ints_);
        if (ok_) x = v != 0;
      } else {
        using U = std::conditional_t<std::is_enum_v<T>, std::underlying_type<T>, std::common_type<T>>;
        using I = typename U::type;
        if (v < static_cast<std::int64_t>(std::numeric_limits<I>::min()) ||
            v > static_cast<std::int64_t>(std::numeric_limits<I>::max()))
          fail(true, n_ints_);
        if (ok_) x = static_cast<T>(static_cast<I>(v));
      }
    }
    ++n_ints_;
  }
  /// A law's copy of the configuration: the setup's (its kind is the law's: the controller's).
  void config(ControllerConfig& c) noexcept { c = config_; }
  bool ok() const noexcept { return ok_; }
  /// A member past the end of an array (the arrays are shorter than the kind's).
  bool truncated() const noexcept { return truncated_; }
  /// The first value refused: in ints (true) or data (false), at this index.
  bool bad_is_int() const noexcept { return bad_int_; }
  std::size_t bad_index() const noexcept { return bad_index_; }
  std::size_t n_data() const noexcept { return n_data_; }
  std::size_t n_ints() const noexcept { return n_ints_; }

 private:
  void fail(bool is_int, std::size_t i) noexcept {
    if (!ok_) return;
    ok_ = false;
    bad_int_ = is_int;
    bad_index_ = i;
  }
  const double* data_;
  std::size_t cap_data_;
  const std::int64_t* ints_;
  std::size_t cap_ints_;
  const ControllerConfig& config_;
  std::size_t n_data_ = 0, n_ints_ = 0;
  bool ok_ = true;
  bool truncated_ = false;
  bool bad_int_ = false;
  std::size_t bad_index_ = 0;
};

}  // namespace flexjoint
