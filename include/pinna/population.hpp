// pinna — the CIPIC pinna population and ears drawn from it.
//
// Consumes nothing but a seed; produces the ten CIPIC pinna measures
// (d1-d8 in mm, theta1 and theta2 in degrees) of plausible ears. The
// population's means, spreads, ranges and the correlations between d1-d8
// are those of the 70 human ears of the CIPIC HRTF Database (Release 1.1,
// both sides pooled; Copyright (c) 2001 The Regents of the University of
// California. All Rights Reserved). No correlations with theta1 and theta2
// are published, so the angles are drawn independently.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace pinna {

constexpr int kMeasureCount = 10;
/// "d1" ... "d8", "theta1", "theta2".
extern const std::array<const char*, kMeasureCount> kMeasureNames;
/// "mm" for d1-d8, "deg" for the angles.
const char* measureUnit(int i);
/// A value of measure i as a -D value: "64.200000 mm".
std::string measureValueText(int i, double v);

using Measures = std::array<double, kMeasureCount>;

struct Population {
  Measures mean, sd, min, max;
  std::array<std::array<double, 8>, 8> corr;  // between d1 ... d8
};

/// The CIPIC population.
const Population& cipicPopulation();

/// Ear `index` of the sample with `seed`: a draw from the multivariate normal
/// of the population, redrawn until every measure lies inside the range seen
/// in the data. Depends only on (seed, index), so any ear of a sample can be
/// made again alone and the sample does not depend on how it is split among
/// threads. Uses its own generator (splitmix64, Box-Muller), so the values are
/// the same on every platform.
Measures drawEar(const Population& pop, uint64_t seed, uint64_t index);

}  // namespace pinna
