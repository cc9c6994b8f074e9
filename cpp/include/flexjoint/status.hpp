// flexjoint: status codes and the fixed-capacity diagnostic that explains them.
#pragma once

#include <cstdarg>
#include <cstdint>
#include <cstdio>

#include "flexjoint/status.def"

namespace flexjoint {

/// Result of every fallible call. 0 = ok, negative = rejected (nothing
/// changed), positive = an event of the run. The values are the C API's: both
/// come from the one list in status.def.
enum class Status : std::int32_t {
#define FJ_X(C, name, value, message, doc) name = value,
  FJ_STATUS_LIST(FJ_X)
#undef FJ_X
};

constexpr bool is_error(Status s) noexcept { return static_cast<std::int32_t>(s) < 0; }

/// Static text for a status; never null.
inline const char* status_string(Status s) noexcept {
  switch (s) {
#define FJ_X(C, name, value, message, doc) \
  case Status::name: return message;
    FJ_STATUS_LIST(FJ_X)
#undef FJ_X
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
