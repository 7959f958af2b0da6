// pinna — a sample of ears from the population, built and written.
//
// Consumes an ear script whose params include CIPIC measures (d5, theta1,
// ...); produces, for each drawn ear, DIR/ear-NNNN.glb and DIR/ear-NNNN.json
// (the seed, the index, the requested measures, which of them the script
// takes as params, the params fitted so the surface measures as requested,
// and the measures taken on the built surface). Ears are built in parallel, each alone: one that fails is
// reported by name and the others are kept. The same seed gives the same
// bytes, whatever the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pinna/build.hpp"
#include "pinna/eval.hpp"
#include "pinna/fit.hpp"
#include "pinna/measure.hpp"
#include "pinna/population.hpp"

namespace pinna {

struct SampleOptions {
  std::string script = "models/ear.ear";
  std::string outDir;
  int count = 10;
  uint64_t seed = 1;
  BuildOptions build;            // its `threads` is the number of ears built at once
  std::vector<Define> defines;   // applied to every ear, after the drawn measures
  bool fit = true;               // fit the measure params to the drawn values (else set them as drawn)
};

struct SampledEar {
  int index = 0;                 // 1-based
  std::string name;              // "ear-0001"
  Measures requested{};
  std::vector<std::string> applied;  // measures the script takes as params
  Measurement measured;              // on the built surface
  FitResult fit;                     // the script's params fitted to the requested measures
  bool ok = false;
  bool internal = false;         // failed by pinna's fault, not the script's
  std::string diagnostics;       // what building it reported, for people
  size_t triangles = 0;
  double ms = 0;
};

/// The JSON written beside each ear.
std::string sampledEarJson(const SampleOptions& opts, const SampledEar& ear);

/// Draws, builds and writes `opts.count` ears. `progress` is called (from one
/// thread at a time) after each ear with how many are done. Returns false
/// with `error` when nothing could be sampled (the script does not evaluate,
/// or the folder cannot be made); single ears that fail are in `ears`.
bool sampleEars(const SampleOptions& opts, std::vector<SampledEar>& ears, std::string& error,
                const std::function<void(const SampledEar&, int done)>& progress = {});

}  // namespace pinna
