// pinna — the evaluated Scene: the value the front end hands to the sweep.
//
// Produced by evaluate() (eval.hpp). Every number is resolved: lengths in mm,
// angles in radians. Paths and sections are control points; parts are a small
// DAG of solids (sweeps at the leaves; union, blend, smooth and transforms
// above), each with the source range of the statement that made it, so later
// stages report errors at the right line.
#pragma once

#include <string>
#include <vector>

#include "pinna/diagnostics.hpp"
#include "pinna/math.hpp"

namespace pinna {

/// An open 3D chain of cubic Bezier segments (mm).
struct Path {
  std::string name;
  SourceRange range;
  BezierChain<Vec3> curve;
  std::vector<int> smoothJoints;  // indices of joints (segment starts) made by `smooth`
};

/// A named point of a section, at the start of segment `segment`.
struct Anchor {
  std::string name;
  int segment = 0;
  SourceRange range;
};

/// A closed 2D chain of cubic Bezier segments in the sweep frame (mm):
/// x along the frame's normal, y along its binormal. Last point == first.
struct Section {
  std::string name;
  SourceRange range;
  BezierChain<Vec2> curve;
  std::vector<Anchor> anchors;
};

struct Key {
  double position = 0;  // segment + u, as written
  int segment = 0;
  double u = 0;
  int section = -1;     // index into Scene::sections
  Vec2 scale{1, 1};
  double twist = 0;     // radians
  Vec2 offset{0, 0};    // mm, in the frame
  SourceRange range;
};

enum class Interpolation { Linear, Marriott };
enum class FrameMethod { Rmf, Frenet };
enum class CapStyle { Flat, Round, None };

struct SweepSettings {
  int samples = 64;   // points per section ring
  int between = 8;    // sections made between consecutive keys
  Interpolation interpolation = Interpolation::Marriott;
  FrameMethod frame = FrameMethod::Rmf;
  bool hasUp = false;
  Vec3 up{0, 0, 1};   // start frame's binormal hint where the path starts straight
  CapStyle capStart = CapStyle::Round;
  CapStyle capEnd = CapStyle::Round;
  double capStartRadius = 0;  // `cap round R` (mm): a rim of radius R, then flat; 0 = a dome
  double capEndRadius = 0;
};

/// Limits on sweep settings (documented in grammar/README.md).
constexpr int kMinSamples = 3, kMaxSamples = 4096;
constexpr int kMaxBetween = 1000;
constexpr int kMaxSmoothLevel = 4;
constexpr double kMaxCrease = 10;  // OpenSubdiv's infinitely sharp
/// Limits on sizes (documented in grammar/README.md): points of one sweep and
/// of all sweeps of a build, and faces a `smooth` may make. They keep a
/// build's memory bounded whatever the script asks for.
constexpr size_t kMaxSweepPoints = size_t(1) << 19;   // 524,288
constexpr size_t kMaxScenePoints = size_t(1) << 20;   // 1,048,576
constexpr size_t kMaxSmoothFaces = size_t(1) << 23;   // 8,388,608

struct Solid {
  enum class Kind { Sweep, Union, Blend, Difference, Smooth, Transform };
  Kind kind = Kind::Sweep;
  std::string name;        // the `part` name, or the rule that made it
  SourceRange range;       // the statement or expression that made it
  std::vector<Diagnostic> trace;  // rule expansions that led here, innermost first

  // Sweep
  int path = -1;
  std::vector<Key> keys;
  SweepSettings settings;
  // Union / Blend / Smooth / Transform
  std::vector<int> inputs;   // indices into Scene::solids, always smaller than this one's
  double radius = 0;         // Blend; Difference: rounding of the cut's rim (0 = sharp), mm
  double crease = 0;         // Union, Difference: sharpness of the seam when smoothed (0 = smooth, 10 = sharp)
  int level = 0;             // Smooth
  Mat4 matrix{1.0};          // Transform, applied to positions in mm
};

struct Landmark {
  enum class Kind { Point, OnPart };
  Kind kind = Kind::Point;
  std::string name;
  SourceRange range;
  Vec3 point{0};        // Point: mm
  int solid = -1;       // OnPart: the sweep solid
  double position = 0;  // OnPart: path position (segment + u)
  std::string anchor;   // OnPart: section anchor name
};

struct ParamInfo {
  std::string name;
  SourceRange range;
  int components = 1;   // 1 = number, 2 or 3 = vector
  Vec3 value{0};
  int lengthDim = 0, angleDim = 0;  // unit exponents: mm^a rad^b
  bool overridden = false;
};

struct Export {
  int solid = -1;
  SourceRange range;
};

struct Scene {
  std::vector<ParamInfo> params;
  std::vector<Path> paths;
  std::vector<Section> sections;
  std::vector<Solid> solids;      // topologically ordered: inputs come first
  std::vector<int> parts;         // solids named by `part` statements, in order
  std::vector<Landmark> landmarks;
  std::vector<Export> exports;    // from the main file only
};

}  // namespace pinna
