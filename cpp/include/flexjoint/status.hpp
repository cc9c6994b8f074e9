// flexjoint: status codes and the fixed-capacity diagnostic that explains them.
#pragma once

#include <cstdarg>
#include <cstdint>
#include <cstdio>

namespace flexjoint {

/// Result of every fallible call. 0 = ok, negative = rejected (nothing
/// changed), positive = an event of the run. Values equal the C API's.
enum class Status : std::int32_t {
  ok = 0,
  diverged = 1,
  controller_fault = 2,
  measurement_rejected = 3,
  null_pointer = -1,
  bad_length = -2,
  not_finite = -3,
  non_positive = -4,
  not_hurwitz = -5,
  tau_below_dt = -6,
  negative = -7,
  bad_kind = -8,
  out_of_range = -9,
  allocation = -10,
  internal = -11,
  abi_mismatch = -12,
  stopped = -13,
};

constexpr bool is_error(Status s) noexcept { return static_cast<std::int32_t>(s) < 0; }

/// Static text for a status; never null.
inline const char* status_string(Status s) noexcept {
  switch (s) {
    case Status::ok: return "ok";
    case Status::diverged: return "diverged: state non-finite or beyond the divergence bound";
    case Status::controller_fault: return "controller fault: non-finite control input";
    case Status::measurement_rejected:
      return "measurement rejected (non-finite or implausible jump): u held, estimates not updated";
    case Status::null_pointer: return "null pointer";
    case Status::bad_length: return "wrong array length or struct size";
    case Status::not_finite: return "value is not finite";
    case Status::non_positive: return "value must be positive";
    case Status::not_hurwitz: return "observer gains do not make A0 Hurwitz";
    case Status::tau_below_dt: return "filter time constant below the sample period";
    case Status::negative: return "value must be non-negative";
    case Status::bad_kind: return "unknown kind";
    case Status::out_of_range: return "value out of range";
    case Status::allocation: return "out of memory";
    case Status::internal: return "internal error";
    case Status::abi_mismatch: return "struct size differs from the library's (ABI mismatch)";
    case Status::stopped: return "the run has stopped; reset it";
  }
  return "unknown status";
}

/// A status with a human-readable message naming the offending field.
/// Fixed capacity: filling it never allocates.
struct Diagnostic {
  Status status = Status::ok;
  char message[256] = {0};

  void clear() noexcept {
    status = Status::ok;
    message[0] = '\0';
  }
};

/// Record `s` with a printf-style message in `diag` (if non-null); returns `s`.
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
inline Status fail(Diagnostic* diag, Status s, const char* fmt, ...) noexcept {
  if (diag != nullptr) {
    diag->status = s;
    va_list args;
    va_start(args, fmt);
    std::vsnprintf(diag->message, sizeof(diag->message), fmt, args);
    va_end(args);
  }
  return s;
}

}  // namespace flexjoint
