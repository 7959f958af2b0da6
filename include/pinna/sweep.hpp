// pinna — the sweep: keyed sections along Bezier paths into closed part meshes.
//
// Consumes a Scene (scene.hpp); produces one Mesh per swept part (mesh.hpp),
// in mm, quads kept, faces CCW seen from outside, closed by caps. Crimping
// (a section reaching past the path's centre of curvature, or rings that
// cross) is reported at the key involved, as a warning or, with `strict`, an
// error. Cost: O(rings x samples) per part.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pinna/diagnostics.hpp"
#include "pinna/mesh.hpp"
#include "pinna/scene.hpp"

namespace pinna {

// ---- Bezier chains -----------------------------------------------------------

/// Curvature (1/mm) of a 3D chain at (seg, u).
double curvature(const BezierChain<Vec3>& c, int seg, double u);

/// Arc length of a chain by 8-point Gauss-Legendre quadrature on 16 pieces
/// per segment (exact for the polynomial speed to ~1e-10 relative on smooth
/// segments), and its inverse by Newton's method.
template <typename V>
class ArcLength {
 public:
  explicit ArcLength(const BezierChain<V>& chain);
  double total() const { return cum_.back(); }
  /// Length from the chain's start to (seg, u).
  double at(int seg, double u) const;
  /// The (seg, u) at arc length s from the start (clamped to the chain).
  void invert(double s, int& seg, double& u) const;

 private:
  static constexpr int kPieces = 16;
  double piece(int seg, double u0, double u1) const;
  const BezierChain<V>* chain_;
  std::vector<double> cum_;  // length at each piece boundary
};

// ---- the stages of one sweep, exposed for tests -------------------------------

/// Samples every keyed section of a sweep to `samples` points, spread evenly
/// in arc length over the spans between the anchors all of its sections
/// share, all starting at the first shared anchor (or the start point) and
/// running counterclockwise in the section plane. Returns false (and reports)
/// when the sections' anchors disagree.
bool sampleSections(const Scene& scene, const Solid& sweep, std::vector<std::vector<Vec2>>& out,
                    Diagnostics& diags);

/// Marriott's G1 curve fit through the skeleton points s[0..n], exactly as
/// the thesis gives it (k = 0.25 at the ends, e = 1.25 inside): returns the
/// two inner control points of each of the n segments.
template <typename V>
void marriottControls(const std::vector<V>& s, std::vector<V>& c1, std::vector<V>& c2);

struct Frame {
  Vec3 p, t, n, b;  // position, tangent, normal, binormal (b = t x n)
};

/// Frames at the given arc lengths along a path: `rmf` by double reflection
/// (Wang, Juttler, Zheng, Liu 2008) over a fine grid, started from `up` when
/// given, else from the Frenet frame, else from the axis least aligned with
/// the tangent; `frenet` from the curve's derivatives, holding the last
/// normal where the curvature vanishes.
std::vector<Frame> sweepFrames(const BezierChain<Vec3>& path, const std::vector<double>& arcLengths,
                               FrameMethod method, const Vec3* up);

struct SweepOptions {
  bool strict = false;      // crimping is an error, not a warning
  int roundCapRings = 8;    // rings that close a `round` cap, apex excluded
};

/// One swept part, ready to export.
struct PartMesh {
  std::string name;
  int solid = -1;
  Mesh mesh;
  bool crimped = false;
};

/// The number of ring points the Sweep solid `sw` will have (caps aside),
/// known before anything is allocated.
size_t sweepPointCount(const Solid& sw);

/// Sweeps the Sweep solid `index` of the scene. Returns false on error
/// (including a sweep of more than kMaxSweepPoints points).
bool sweepSolid(const Scene& scene, int index, const SweepOptions& opts, Diagnostics& diags,
                PartMesh& out);

/// Every sweep of the scene as its own closed mesh, in the order of
/// Scene::solids (for checking parts one by one; the build joins them).
std::vector<PartMesh> sweepAll(const Scene& scene, const SweepOptions& opts, Diagnostics& diags);

}  // namespace pinna
