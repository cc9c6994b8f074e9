// flexjoint: what the controller reads of q1: a real encoder's angle.
//   y_k = Q(q1(t_k) + n_k)          (delay 0), or the previous sample's (delay 1)
//   Q(a) = floor(a / delta + 1/2) delta,  delta = 2 pi / counts_per_rev
//   n_k ~ N(0, noise_std^2), a seeded deterministic generator (xoshiro256**,
//   Box-Muller): the same seed gives the same noise after every reset.
// counts_per_rev = 0 means no quantization; noise_std = 0 no noise.
#pragma once

#include <cmath>
#include <cstdint>

#include "flexjoint/validation.hpp"

namespace flexjoint {

/// Deterministic uniform/Gaussian generator; no allocation, O(1).
class NoiseSource {
 public:
  void seed(std::uint64_t s) noexcept {
    // splitmix64 expands the seed into the 256-bit state.
    for (std::uint64_t& w : state_) {
      s += 0x9E3779B97F4A7C15ULL;
      std::uint64_t z = s;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      w = z ^ (z >> 31);
    }
    has_spare_ = false;
  }

  /// Uniform in (0, 1): 53 random bits, never 0.
  double uniform() noexcept { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; }

  /// Standard normal (Box-Muller; the second value of each pair is kept).
  double gaussian() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double a = 6.283185307179586 * uniform();
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  std::uint64_t next() noexcept {  // xoshiro256**
    const std::uint64_t result = rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = rotl(state_[3], 45);
    return result;
  }
  std::uint64_t state_[4] = {1, 2, 3, 4};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

struct MeasurementParams {
  std::int32_t encoder_counts_per_rev = 0;  ///< 0: ideal (no quantization)
  double noise_std = 0.0;                   ///< rad, >= 0
  std::uint64_t noise_seed = 1;
  std::int32_t delay_samples = 0;           ///< 0 or 1

  Status validate(Diagnostic* diag) const noexcept {
    if (encoder_counts_per_rev < 0)
      return fail(diag, Status::negative, "plant.encoder_counts_per_rev must be >= 0 (got %d)",
                  static_cast<int>(encoder_counts_per_rev));
    if (Status s = check_non_negative(noise_std, "plant.measurement_noise_std", diag); s != Status::ok) return s;
    if (delay_samples != 0 && delay_samples != 1)
      return fail(diag, Status::out_of_range, "plant.measurement_delay must be 0 or 1 samples (got %d)",
                  static_cast<int>(delay_samples));
    return Status::ok;
  }
};

class Measurement {
 public:
  Status configure(const MeasurementParams& p, Diagnostic* diag) noexcept {
    if (Status s = p.validate(diag); s != Status::ok) return s;
    p_ = p;
    delta_ = p.encoder_counts_per_rev > 0 ? 6.283185307179586 / p.encoder_counts_per_rev : 0.0;
    inv_delta_ = p.encoder_counts_per_rev > 0 ? 1.0 / delta_ : 0.0;
    return Status::ok;
  }

  void reset() noexcept {
    noise_.seed(p_.noise_seed);
    first_ = true;
    held_ = 0.0;
  }

  /// The reading at this sample for the true angle q1 [rad]. Real-time safe.
  double measure(double q1) noexcept {
    double a = q1;
    if (p_.noise_std > 0.0) a += p_.noise_std * noise_.gaussian();
    if (delta_ > 0.0) a = std::floor(a * inv_delta_ + 0.5) * delta_;
    if (p_.delay_samples == 0) return a;
    const double out = first_ ? a : held_;
    held_ = a;
    first_ = false;
    return out;
  }

  const MeasurementParams& params() const noexcept { return p_; }

 private:
  MeasurementParams p_{};
  double delta_ = 0.0, inv_delta_ = 0.0;
  NoiseSource noise_{};
  double held_ = 0.0;
  bool first_ = true;
};

}  // namespace flexjoint
