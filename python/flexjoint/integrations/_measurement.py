"""The measurement model of the library (cpp/include/flexjoint/measurement.hpp) in Python, for the
integrations that run their own plant (integrations/mujoco.py: the same readings flexjoint.simulate
makes): xoshiro256** seeded by splitmix64 with Box-Muller, bit for bit, then quantization and delay.
The NumPy mirror of the sampled loop (python/tests/verification/sampled.py) uses it too, so the tests
that compare that mirror with the C++ (noise, encoder, delay) check it against the library."""
from __future__ import annotations

import math

_M64 = (1 << 64) - 1


class NoiseSource:
    """xoshiro256** seeded by splitmix64, Box-Muller (measurement.hpp), bit-for-bit."""

    def __init__(self, seed):
        self.s = []
        x = seed & _M64
        for _ in range(4):
            x = (x + 0x9E3779B97F4A7C15) & _M64
            z = x
            z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
            z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
            self.s.append(z ^ (z >> 31))
        self.spare = None

    @staticmethod
    def _rotl(x, k):
        return ((x << k) | (x >> (64 - k))) & _M64

    def _next(self):
        s = self.s
        result = (self._rotl((s[1] * 5) & _M64, 7) * 9) & _M64
        t = (s[1] << 17) & _M64
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = self._rotl(s[3], 45)
        return result

    def uniform(self):
        return ((self._next() >> 11) + 0.5) * 2.0 ** -53

    def gaussian(self):
        if self.spare is not None:
            v, self.spare = self.spare, None
            return v
        r = math.sqrt(-2.0 * math.log(self.uniform()))
        a = 6.283185307179586 * self.uniform()
        self.spare = r * math.sin(a)
        return r * math.cos(a)


MOTOR_SEED_XOR = 0x6D6F746F72  # "motor": the motor encoder's stream is seeded with noise_seed ^ this


class Measurement:
    """The measured q1 of the plant section: Gaussian noise (seeded, the library's sequence), then the
    encoder's quantization, then the delay of N = 0..16 samples, y_k = a_max(k - N, 0)
    (measurement.hpp, same order). motor=True: the motor encoder (its own noise stream)."""

    def __init__(self, plant, motor=False):
        counts = plant["encoder_counts_per_rev"]
        self.delta = 6.283185307179586 / counts if counts > 0 else 0.0
        self.inv_delta = 1.0 / self.delta if counts > 0 else 0.0
        self.std = plant["measurement_noise_std"]
        self.delay = plant["measurement_delay"]
        self.noise = NoiseSource(plant["noise_seed"] ^ (MOTOR_SEED_XOR if motor else 0))
        self.history = []

    def measure(self, q1):
        a = q1
        if self.std > 0.0:
            a += self.std * self.noise.gaussian()
        if self.delta > 0.0:
            a = math.floor(a * self.inv_delta + 0.5) * self.delta
        if self.delay == 0:
            return a
        self.history.append(a)
        k = len(self.history) - 1
        out = self.history[max(k - self.delay, 0)]
        if k > self.delay:
            self.history[k - self.delay - 1] = None  # no longer read (keeps index k - delay valid)
        return out
