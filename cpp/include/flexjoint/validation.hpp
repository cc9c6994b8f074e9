// flexjoint: small checks shared by every parameter struct's validate().
// Each returns Status::ok or fills the diagnostic with a message that names
// the field. Real-time safe (no allocation, no exception).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdio>

#include "flexjoint/status.hpp"

namespace flexjoint {

inline Status check_finite(double v, const char* name, Diagnostic* diag) noexcept {
  if (!std::isfinite(v)) return fail(diag, Status::not_finite, "%s must be finite (got %g)", name, v);
  return Status::ok;
}

inline Status check_positive(double v, const char* name, Diagnostic* diag) noexcept {
  if (Status s = check_finite(v, name, diag); s != Status::ok) return s;
  if (!(v > 0.0)) return fail(diag, Status::non_positive, "%s must be > 0 (got %g)", name, v);
  return Status::ok;
}

inline Status check_non_negative(double v, const char* name, Diagnostic* diag) noexcept {
  if (Status s = check_finite(v, name, diag); s != Status::ok) return s;
  if (v < 0.0) return fail(diag, Status::negative, "%s must be >= 0 (got %g)", name, v);
  return Status::ok;
}

/// Checks every element of a fixed-size array; the message names `name[i]`.
template <typename Check>
inline Status check_each(const double* v, int n, const char* name, Diagnostic* diag, Check check) noexcept {
  for (int i = 0; i < n; ++i) {
    char field[64];
    std::snprintf(field, sizeof(field), "%s[%d]", name, i);
    if (Status s = check(v[i], field, diag); s != Status::ok) return s;
  }
  return Status::ok;
}

/// An enum-valued key outside its choices: "<key> must be a, b or c (got value)". Real-time safe.
template <int N>
inline Status fail_choice(Diagnostic* diag, const char* key, int value, const char* const (&choices)[N]) noexcept {
  char list[192] = {0};
  std::size_t used = 0;
  for (int i = 0; i < N && used < sizeof(list); ++i) {
    const char* sep = i == 0 ? "" : (i == N - 1 ? " or " : ", ");
    const int w = std::snprintf(list + used, sizeof(list) - used, "%s%s", sep, choices[i]);
    if (w < 0) break;
    used += static_cast<std::size_t>(w);
  }
  return fail(diag, Status::bad_kind, "%s must be %s (got %d)", key, list, value);
}

}  // namespace flexjoint
