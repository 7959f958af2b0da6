#include "pinna/population.hpp"

#include <cmath>
#include <cstdio>

namespace pinna {

const std::array<const char*, kMeasureCount> kMeasureNames = {"d1", "d2", "d3", "d4", "d5",
                                                              "d6", "d7", "d8", "theta1", "theta2"};

const char* measureUnit(int i) { return i < 8 ? "mm" : "deg"; }

std::string measureValueText(int i, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f %s", v, measureUnit(i));
  return buf;
}

const Population& cipicPopulation() {
  // cipic_pinna_stats.csv (side LR, n = 70) and cipic_pinna_corr.csv, derived
  // from the CIPIC HRTF Database's anthro.mat. Copyright (c) 2001 The Regents
  // of the University of California. All Rights Reserved.
  static const Population pop = {
      {18.83, 6.89, 15.34, 14.94, 64.20, 29.14, 5.29, 9.75, 23.86, 27.68},
      {1.97, 1.32, 2.55, 3.54, 5.57, 2.78, 1.44, 1.81, 7.39, 7.37},
      {14.32, 3.78, 10.37, 5.81, 54.24, 21.84, 2.70, 3.65, 5.94, 5.81},
      {22.93, 10.46, 20.97, 22.37, 79.55, 35.34, 9.11, 13.11, 44.48, 50.10},
      {{{1.000, -0.028, 0.107, 0.208, 0.559, 0.245, 0.220, 0.257},
        {-0.028, 1.000, -0.017, 0.331, 0.444, 0.102, 0.212, 0.291},
        {0.107, -0.017, 1.000, 0.084, 0.207, 0.511, 0.625, 0.245},
        {0.208, 0.331, 0.084, 1.000, 0.694, 0.531, 0.073, 0.334},
        {0.559, 0.444, 0.207, 0.694, 1.000, 0.500, 0.339, 0.436},
        {0.245, 0.102, 0.511, 0.531, 0.500, 1.000, 0.237, 0.453},
        {0.220, 0.212, 0.625, 0.073, 0.339, 0.237, 1.000, 0.180},
        {0.257, 0.291, 0.245, 0.334, 0.436, 0.453, 0.180, 1.000}}}};
  return pop;
}

namespace {

struct SplitMix64 {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }  // (0, 1)
  double normal() {
    double u = uniform(), v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * 3.14159265358979323846 * v);
  }
};

// Lower-triangular L with L L^T = corr (Cholesky).
std::array<std::array<double, 8>, 8> cholesky(const std::array<std::array<double, 8>, 8>& a) {
  std::array<std::array<double, 8>, 8> l{};
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j <= i; ++j) {
      double s = a[i][j];
      for (int k = 0; k < j; ++k) s -= l[i][k] * l[j][k];
      l[i][j] = i == j ? std::sqrt(s) : s / l[j][j];
    }
  return l;
}

}  // namespace

Measures drawEar(const Population& pop, uint64_t seed, uint64_t index) {
  static const auto chol = cholesky(cipicPopulation().corr);
  const auto& l = &pop == &cipicPopulation() ? chol : cholesky(pop.corr);
  SplitMix64 rng{seed * 0xD1B54A32D192ED03ull ^ (index + 1) * 0x9E3779B97F4A7C15ull};
  for (int attempt = 0;; ++attempt) {
    std::array<double, kMeasureCount> z{};
    for (double& v : z) v = rng.normal();
    Measures m{};
    bool inside = true;
    for (int i = 0; i < kMeasureCount; ++i) {
      double c = z[static_cast<size_t>(i)];
      if (i < 8) {
        c = 0;
        for (int k = 0; k <= i; ++k) c += l[i][k] * z[static_cast<size_t>(k)];
      }
      m[static_cast<size_t>(i)] = pop.mean[static_cast<size_t>(i)] + pop.sd[static_cast<size_t>(i)] * c;
      inside = inside && m[static_cast<size_t>(i)] >= pop.min[static_cast<size_t>(i)] &&
               m[static_cast<size_t>(i)] <= pop.max[static_cast<size_t>(i)];
    }
    // The range holds about 90% of draws; after 1000 misses take the means.
    if (inside) return m;
    if (attempt == 1000) return pop.mean;
  }
}

}  // namespace pinna
