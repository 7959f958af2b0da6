// Conversions between pinna's Mesh and CGAL's Surface_mesh, for the kernel's
// translation units only (never included outside src/kernel/).
#pragma once

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>

#include "pinna/mesh.hpp"

namespace pinna::kernel {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<K::Point_3>;
using EK = CGAL::Exact_predicates_exact_constructions_kernel;
using ExactSurfaceMesh = CGAL::Surface_mesh<EK::Point_3>;

/// Triangulates `m` into `sm`, with each face's part in the face property
/// "f:part". False when a face cannot be added (a non-manifold input).
template <typename SM>
bool toSurfaceMesh(const Mesh& m, SM& sm) {
  using Point = typename SM::Point;
  Mesh tri = triangulated(m);
  std::vector<typename SM::Vertex_index> vs;
  vs.reserve(tri.positions.size());
  for (const Vec3& p : tri.positions) vs.push_back(sm.add_vertex(Point(p.x, p.y, p.z)));
  // New faces made later (by remeshing) get -1: "part unknown".
  auto part = sm.template add_property_map<typename SM::Face_index, int32_t>("f:part", -1).first;
  for (size_t f = 0; f < tri.faceSizes.size(); ++f) {
    typename SM::Face_index fi =
        sm.add_face(vs[tri.faceVerts[3 * f]], vs[tri.faceVerts[3 * f + 1]], vs[tri.faceVerts[3 * f + 2]]);
    if (fi == SM::null_face()) return false;
    part[fi] = tri.facePart.empty() ? 0 : tri.facePart[f];
  }
  return true;
}

/// Copies `sm` (triangles) into `out`, keeping "f:part" when present.
/// The double nearest a coordinate. For lazy exact numbers the exact value is
/// computed first: their plain approximation depends on what was evaluated
/// before, which would make the output differ from run to run. A coordinate
/// whose interval is one double (every input point, most of the rest) is
/// that double exactly, so only the others pay for exact evaluation.
inline double toDouble(double x) { return x; }
inline double toDouble(const EK::FT& x) {
  const std::pair<double, double> i = CGAL::to_interval(x);
  if (i.first == i.second) return i.first;
  return CGAL::to_double(CGAL::exact(x));
}

template <typename SM>
void fromSurfaceMesh(const SM& sm, Mesh& out) {
  out.positions.clear();
  out.faceSizes.clear();
  out.faceVerts.clear();
  out.facePart.clear();
  std::vector<int32_t> index(sm.number_of_vertices() + sm.number_of_removed_vertices(), -1);
  for (auto v : sm.vertices()) {
    index[v.idx()] = static_cast<int32_t>(out.positions.size());
    const auto& p = sm.point(v);
    out.positions.emplace_back(toDouble(p.x()), toDouble(p.y()), toDouble(p.z()));
  }
  auto part = sm.template property_map<typename SM::Face_index, int32_t>("f:part");
  for (auto f : sm.faces()) {
    out.faceSizes.push_back(3);
    for (auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) out.faceVerts.push_back(index[v.idx()]);
    out.facePart.push_back(part.second ? part.first[f] : 0);
  }
}

}  // namespace pinna::kernel
