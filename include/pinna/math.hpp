// pinna — vector types and cubic Bezier evaluation shared by every stage.
//
// Model unit: millimetres; angles: radians. Double precision throughout;
// float appears only when writing files.
#pragma once

#include <glm/glm.hpp>
#include <vector>

namespace pinna {

using Vec2 = glm::dvec2;
using Vec3 = glm::dvec3;
using Mat4 = glm::dmat4;

constexpr double kPi = 3.14159265358979323846;

/// A chain of cubic Bezier segments stored as 3n+1 control points
/// (p0 c1 c2 p1 c1 c2 p2 ...). Segment i uses points [3i, 3i+3].
template <typename V>
struct BezierChain {
  std::vector<V> points;

  int segments() const { return points.size() < 4 ? 0 : static_cast<int>((points.size() - 1) / 3); }
  /// Point of segment `seg` at u in [0, 1].
  V eval(int seg, double u) const;
  /// First and second derivatives with respect to u.
  V d1(int seg, double u) const;
  V d2(int seg, double u) const;
};

template <typename V>
V BezierChain<V>::eval(int seg, double u) const {
  const V* p = &points[3 * seg];
  double v = 1 - u;
  return v * v * v * p[0] + 3 * v * v * u * p[1] + 3 * v * u * u * p[2] + u * u * u * p[3];
}
template <typename V>
V BezierChain<V>::d1(int seg, double u) const {
  const V* p = &points[3 * seg];
  double v = 1 - u;
  return 3 * v * v * (p[1] - p[0]) + 6 * v * u * (p[2] - p[1]) + 3 * u * u * (p[3] - p[2]);
}
template <typename V>
V BezierChain<V>::d2(int seg, double u) const {
  const V* p = &points[3 * seg];
  return 6 * (1 - u) * (p[2] - 2.0 * p[1] + p[0]) + 6 * u * (p[3] - 2.0 * p[2] + p[1]);
}

/// Splits a chain position (segment + u, as in `key 1.35`) into segment and u.
/// Position n (the end of an n-segment chain) maps to (n-1, 1).
inline void splitPosition(double position, int segments, int& seg, double& u) {
  seg = static_cast<int>(position);
  if (seg >= segments) seg = segments - 1;
  if (seg < 0) seg = 0;
  u = position - seg;
}

}  // namespace pinna
