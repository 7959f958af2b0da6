// pinna — the computational-geometry kernel behind a header of plain types.
//
// All CGAL code lives in src/kernel/; nothing here names a CGAL type, so
// CGAL's heavy headers are compiled in as few translation units as possible.
#pragma once

#include <array>
#include <vector>

#include "pinna/math.hpp"
#include "pinna/mesh.hpp"

namespace pinna {

/// Triangulates a simple polygon (concave and overhanging shapes allowed) by a
/// constrained Delaunay triangulation, keeping the triangles inside it.
/// Triangles index into `polygon` and run counterclockwise. Returns false if
/// the polygon crosses itself or repeats a point.
bool triangulatePolygon(const std::vector<Vec2>& polygon, std::vector<std::array<int, 3>>& triangles);

/// Whether any two faces of `mesh` (triangulated) intersect other than at
/// shared vertices and edges. Uses CGAL's Polygon Mesh Processing with exact
/// predicates; cost O(n log n) in the number of triangles.
bool selfIntersects(const Mesh& mesh);

}  // namespace pinna
