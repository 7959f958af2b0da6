// pinna — fitting a script's measure params to measured targets.
//
// Consumes a script whose params are named like CIPIC measures (d5, theta1,
// ...) and target values for some of them; produces the param values whose
// built surface measures (measure.hpp) as the targets ask. Each step builds
// at preview quality and measures; steps are Broyden's: the first moves each
// param by its own error, later ones learn how the measures move together.
// For a final-quality output the fit then polishes: a final build measures
// the preview of the same params plus an offset that changes slowly, so
// preview steps aim at the targets less that offset, and a final build
// checks each round. A step that carries a measure not asked for far from
// where the fit's first build put it is refused.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "pinna/build.hpp"
#include "pinna/eval.hpp"
#include "pinna/measure.hpp"

namespace pinna {

struct FitOptions {
  double lengthTolerance = 0.005;  // relative, for d1-d8
  double angleTolerance = 0.25;    // degrees, for theta1 and theta2
  double finalLengthTolerance = 0.015;  // the same, for the final builds' polish
  double finalAngleTolerance = 0.5;
  // Where an error starts to count linearly, not by its square, in how a
  // step is judged: relative for lengths, degrees for angles.
  double kneeLength = 0.03;
  double kneeAngle = 2.0;
  int maxSteps = 12;        // preview builds
  int threads = 0;
  Quality quality = Quality::Preview;  // Final: then polish with final builds
  int finalSteps = 6;       // final builds after the first, at most
  int polishSteps = 4;      // preview builds in each polish round, at most
};

struct FitResult {
  std::vector<Define> defines;      // the fitted params, as -D would give them
  Measurement measured;             // of the last build
  int builds = 0;                   // preview
  int finalBuilds = 0;
  bool converged = false;
  std::vector<std::string> unmeasured;  // targets measure cannot take yet: left as given
  // When the asked values did not build: how far toward the script's own
  // values the params were moved so that they do (0.5 halfway, 1 all the way).
  double homeward = 0;
  // The build `measured` is of, when it was at the quality the fit was asked
  // for (else empty): its output, what it reported and its stage times. It
  // is the build `defines` make (built without `strict`), so a caller need
  // not build them again.
  std::vector<ExportNode> nodes;
  Diagnostics diags = Diagnostics();
  BuildTimings timings;
};

/// One measure's share of how far a build is from the targets, as the fit
/// judges a step: its error in `tolerance`s, squared up to `knee` (an
/// error, in the same unit as `error`) and growing linearly beyond, with no
/// jump in value or slope at the knee.
double meritTerm(double error, double tolerance, double knee);

/// The targets a run asks for: the measure params of `script` that `defines`
/// override, with their values (mm, degrees). Empty when there are none.
std::map<int, double> measureTargets(const Scene& scene);

/// Fits the params named by `targets` (measure index -> value) of the script
/// at `path`, other params as `base` sets them. False, with the build's
/// diagnostics in `diags`, if a step fails to build.
bool fitToMeasures(const std::string& path, const EvalOptions& base, const std::map<int, double>& targets,
                   const FitOptions& opts, FitResult& out, Diagnostics& diags);

}  // namespace pinna
