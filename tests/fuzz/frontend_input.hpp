// One fuzz input through the front end: parse, evaluate and sweep any bytes.
//
// Shared by the libFuzzer target (fuzz_frontend.cpp) and the unit test that
// replays every kept finding and seed. Imports resolve only to an in-memory
// `lib.ear`, so the fuzzer never reads the file system. Sweeps are clamped to
// preview size (few samples, few sections between keys) so that each input
// runs in milliseconds; the limits the clamp hides are held by unit tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "pinna/eval.hpp"
#include "pinna/sweep.hpp"

namespace pinna::fuzz {

inline constexpr int kFuzzSamples = 12;
inline constexpr int kFuzzBetween = 3;
inline constexpr size_t kFuzzSweeps = 32;

namespace detail {

inline const char* kLib = R"(section lib_round {
  start (1, 0)
  curve (1, 0.55), (0.55, 1), (0, 1)
  curve (-0.55, 1), (-1, 0.55), (-1, 0)
  curve (-1, -0.55), (-0.55, -1), (0, -1)
  curve (0.55, -1), (1, -0.55), (1, 0)
}
rule lib_tube(p, r) = sweep p {
  key 0 lib_round scale r
  key 1 lib_round scale r
}
)";

}  // namespace detail

/// Runs one fuzz input through parse, evaluate and (clamped) sweep.
inline void runFrontEnd(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  pinna::EvalOptions opts;
  opts.readFile = [](const std::string& path, std::string& out, std::string& err) {
    if (path.size() >= 7 && path.compare(path.size() - 7, 7, "lib.ear") == 0) {
      out = detail::kLib;
      return true;
    }
    err = "no such file";
    return false;
  };
  pinna::Diagnostics diags;
  pinna::Scene scene = pinna::evaluateSource("fuzz.ear", text, opts, diags);
  (void)diags.format();
  if (diags.hasErrors()) return;
  size_t sweeps = 0;
  for (size_t i = 0; i < scene.solids.size() && sweeps < kFuzzSweeps; ++i) {
    pinna::Solid& s = scene.solids[i];
    if (s.kind != pinna::Solid::Kind::Sweep) continue;
    ++sweeps;
    if (s.settings.samples > kFuzzSamples) s.settings.samples = kFuzzSamples;
    if (s.settings.between > kFuzzBetween) s.settings.between = kFuzzBetween;
    pinna::PartMesh pm;
    pinna::Diagnostics sd;
    pinna::sweepSolid(scene, static_cast<int>(i), pinna::SweepOptions{}, sd, pm);
    (void)sd.format();
  }
}

}  // namespace pinna::fuzz
