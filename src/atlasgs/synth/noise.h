// Counter-based random numbers and smooth value noise. Everything the generator draws inside a
// parallel loop comes from a hash of (seed, indices), so the output does not depend on threads.
#pragma once

#include <cmath>
#include <cstdint>

namespace atlasgs::synth_noise {

inline uint64_t Mix(uint64_t x) {  // splitmix64 finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline uint64_t Hash(uint64_t a, uint64_t b) { return Mix(a ^ Mix(b)); }
inline uint64_t Hash(uint64_t a, uint64_t b, uint64_t c) { return Hash(Hash(a, b), c); }
inline uint64_t Hash(uint64_t a, uint64_t b, uint64_t c, uint64_t d) { return Hash(Hash(a, b, c), d); }
// Uniform in [0, 1).
inline double Unit(uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }
// Standard normal from two hashes (Box-Muller).
inline double Gaussian(uint64_t h) {
  const double u1 = 1.0 - Unit(h), u2 = Unit(Mix(h + 1));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

inline double Lattice2(int64_t x, int64_t y, uint64_t seed) {
  return 2.0 * Unit(Hash(seed, static_cast<uint64_t>(x), static_cast<uint64_t>(y))) - 1.0;
}
// Smooth value noise in [-1, 1] with unit lattice spacing (quintic fade, so C2).
inline double ValueNoise2(double x, double y, uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * tx * (tx * (tx * 6 - 15) + 10), sy = ty * ty * ty * (ty * (ty * 6 - 15) + 10);
  const double a = Lattice2(ix, iy, seed), b = Lattice2(ix + 1, iy, seed);
  const double c = Lattice2(ix, iy + 1, seed), d = Lattice2(ix + 1, iy + 1, seed);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}
// Fractal sum of `octaves` octaves, each at twice the frequency and half the amplitude; ~[-1, 1].
inline double Fbm2(double x, double y, uint64_t seed, int octaves) {
  double sum = 0, amplitude = 0.5, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amplitude * ValueNoise2(x, y, seed + 7919 * o);
    norm += amplitude;
    x = 2.0 * x + 0.37;
    y = 2.0 * y + 0.71;
    amplitude *= 0.5;
  }
  return sum / norm;
}

}  // namespace atlasgs::synth_noise
