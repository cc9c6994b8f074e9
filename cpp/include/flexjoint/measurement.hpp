// flexjoint: what the controller reads of q1 (and q2): real encoders' angles.
//   a_k = Q(q(t_k) + n_k),  y_k = a_{max(k - N, 0)}      (delay N = 0..16 samples)
//   Q(a) = floor(a / delta + 1/2) delta,  delta = 2 pi / counts_per_rev
//   n_k ~ N(0, noise_std^2), a seeded deterministic generator (xoshiro256**,
//   Box-Muller): the same seed gives the same noise after every reset.
// counts_per_rev = 0 means no quantization; noise_std = 0 no noise. During the
// first N samples the reading is the first sample's (a_0: the sensor's value at
// power-on; delay 1 as before). plant.sensors selects the measured angles:
// link (q1, y), motor (q2, y_motor) or both; the motor encoder has the same
// counts and noise std and its own noise stream, seeded with
// noise_seed XOR 0x6d6f746f72 ("motor"). An angle not measured reads NaN.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "flexjoint/kinds.def"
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

/// Which angles are measured (plant.sensors).
enum class PlantSensors : std::int32_t {
#define FJ_X(C, name, text, value, doc) name = value,
  FJ_PLANT_SENSORS_LIST(FJ_X)
#undef FJ_X
};

inline constexpr int kMaxMeasurementDelay = 16;
inline constexpr std::uint64_t kMotorNoiseSeedXor = 0x6d6f746f72ULL;  ///< "motor"

struct MeasurementParams {
  std::int32_t encoder_counts_per_rev = 0;  ///< 0: ideal (no quantization)
  double noise_std = 0.0;                   ///< rad, >= 0
  std::uint64_t noise_seed = 1;
  std::int32_t delay_samples = 0;           ///< 0..kMaxMeasurementDelay
  PlantSensors sensors = PlantSensors::link;

  bool link() const noexcept { return sensors != PlantSensors::motor; }
  bool motor() const noexcept { return sensors != PlantSensors::link; }

  Status validate(Diagnostic* diag) const noexcept {
    if (encoder_counts_per_rev < 0)
      return fail(diag, Status::negative, "plant.encoder_counts_per_rev must be >= 0 (got %d)",
                  static_cast<int>(encoder_counts_per_rev));
    if (Status s = check_non_negative(noise_std, "plant.measurement_noise_std", diag); s != Status::ok) return s;
    if (delay_samples < 0 || delay_samples > kMaxMeasurementDelay)
      return fail(diag, Status::out_of_range, "plant.measurement_delay must be 0..%d samples (got %d)",
                  kMaxMeasurementDelay, static_cast<int>(delay_samples));
    if (sensors != PlantSensors::link && sensors != PlantSensors::motor && sensors != PlantSensors::both)
      return fail(diag, Status::bad_kind, "plant.sensors must be link, motor or both (got %d)",
                  static_cast<int>(sensors));
    return Status::ok;
  }
};

/// One encoder: noise, quantization, delay line (preallocated ring). Real-time safe.
class Encoder {
 public:
  void configure(const MeasurementParams& p, std::uint64_t seed) noexcept {
    p_ = p;
    seed_ = seed;
    delta_ = p.encoder_counts_per_rev > 0 ? 6.283185307179586 / p.encoder_counts_per_rev : 0.0;
    inv_delta_ = p.encoder_counts_per_rev > 0 ? 1.0 / delta_ : 0.0;
  }

  void reset() noexcept {
    noise_.seed(seed_);
    count_ = 0;
  }

  /// The undelayed reading a_k of the true angle q [rad].
  double read(double q) noexcept {
    double a = q;
    if (p_.noise_std > 0.0) a += p_.noise_std * noise_.gaussian();
    if (delta_ > 0.0) a = std::floor(a * inv_delta_ + 0.5) * delta_;
    return a;
  }

  /// The reading at this sample, y_k = a_{max(k - N, 0)}.
  double measure(double q) noexcept {
    const double a = read(q);
    const int n = p_.delay_samples;
    if (n == 0) return a;
    // ring_[k mod (N + 1)] = a_k; the oldest slot holds a_{k - N}
    const std::int64_t k = count_++;
    ring_[k % (n + 1)] = a;
    return k < n ? ring_[0] : ring_[(k - n) % (n + 1)];
  }

 private:
  MeasurementParams p_{};
  std::uint64_t seed_ = 1;
  double delta_ = 0.0, inv_delta_ = 0.0;
  NoiseSource noise_{};
  double ring_[kMaxMeasurementDelay + 1] = {};
  std::int64_t count_ = 0;
};

class Measurement {
 public:
  Status configure(const MeasurementParams& p, Diagnostic* diag) noexcept {
    if (Status s = p.validate(diag); s != Status::ok) return s;
    p_ = p;
    link_.configure(p, p.noise_seed);
    motor_.configure(p, p.noise_seed ^ kMotorNoiseSeedXor);
    return Status::ok;
  }

  void reset() noexcept {
    link_.reset();
    motor_.reset();
  }

  /// The reading of q1 at this sample (NaN when the link is not measured). Real-time safe.
  double measure(double q1) noexcept {
    return p_.link() ? link_.measure(q1) : std::numeric_limits<double>::quiet_NaN();
  }
  /// The reading of q2 at this sample (NaN when the motor is not measured). Real-time safe.
  double measure_motor(double q2) noexcept {
    return p_.motor() ? motor_.measure(q2) : std::numeric_limits<double>::quiet_NaN();
  }

  const MeasurementParams& params() const noexcept { return p_; }

 private:
  MeasurementParams p_{};
  Encoder link_{};
  Encoder motor_{};
};

}  // namespace flexjoint
