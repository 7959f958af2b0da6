// pinna — the build: a Scene's solids made into meshes, stage after stage.
//
// Consumes a Scene; produces one closed mesh per export (or per named part
// when the script exports nothing). Sweeps come from the sweep stage; unions
// and blends from the kernel (CGAL), after every input is checked to be
// closed, free of self-intersection and bounding a volume; smoothing from
// OpenSubdiv. Every failure is a diagnostic at the statement that made the
// solid; nothing throws out of here.
#pragma once

#include <string>
#include <vector>

#include "pinna/diagnostics.hpp"
#include "pinna/export.hpp"
#include "pinna/scene.hpp"

namespace pinna {

enum class Quality {
  Preview,  // unions only: no blend fairing, no subdivision (fast editing)
  Final,    // everything the script asks for
};

struct BuildOptions {
  Quality quality = Quality::Final;
  bool strict = false;  // crimping is an error
  int threads = 0;      // threads for independent work (sweeps, input checks); 0 = one per core.
                        // The output does not depend on it.
};

/// Milliseconds spent in each stage, summed over the solids.
struct BuildTimings {
  double sweep = 0, check = 0, unite = 0, blend = 0, smooth = 0;
  BuildTimings& operator+=(const BuildTimings& o) {
    sweep += o.sweep, check += o.check, unite += o.unite, blend += o.blend, smooth += o.smooth;
    return *this;
  }
};

std::vector<ExportNode> buildScene(const Scene& scene, const BuildOptions& opts, Diagnostics& diags,
                                   BuildTimings* timings = nullptr);

}  // namespace pinna
