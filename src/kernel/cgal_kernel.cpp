// CGAL-backed kernel operations (see include/pinna/kernel.hpp).
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include <list>

#include "pinna/kernel.hpp"

namespace pinna {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
struct FaceInfo {
  int nesting = -1;
  bool inside() const { return nesting % 2 == 1; }
};
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, K>;
using Fbb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, K>;
using Fb = CGAL::Constrained_triangulation_face_base_2<K, Fbb>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using CDT = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::Exact_predicates_tag>;

// Flood fill from the infinite face: crossing a constraint raises the nesting.
void markDomains(CDT& ct, CDT::Face_handle start, int index, std::list<CDT::Edge>& border) {
  if (start->info().nesting != -1) return;
  std::list<CDT::Face_handle> queue;
  queue.push_back(start);
  while (!queue.empty()) {
    CDT::Face_handle fh = queue.front();
    queue.pop_front();
    if (fh->info().nesting != -1) continue;
    fh->info().nesting = index;
    for (int i = 0; i < 3; ++i) {
      CDT::Edge e(fh, i);
      CDT::Face_handle n = fh->neighbor(i);
      if (n->info().nesting == -1) {
        if (ct.is_constrained(e)) border.push_back(e);
        else queue.push_back(n);
      }
    }
  }
}

}  // namespace

bool triangulatePolygon(const std::vector<Vec2>& polygon, std::vector<std::array<int, 3>>& triangles) {
  triangles.clear();
  const int n = static_cast<int>(polygon.size());
  if (n < 3) return false;
  CDT cdt;
  std::vector<CDT::Vertex_handle> vh(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    vh[i] = cdt.insert(K::Point_2(polygon[i].x, polygon[i].y));
    vh[i]->info() = i;
  }
  if (static_cast<int>(cdt.number_of_vertices()) != n) return false;
  for (int i = 0; i < n; ++i) cdt.insert_constraint(vh[i], vh[(i + 1) % n]);
  // A crossing constraint adds a vertex at the crossing.
  if (static_cast<int>(cdt.number_of_vertices()) != n) return false;
  for (CDT::Face_handle f : cdt.all_face_handles()) f->info().nesting = -1;
  std::list<CDT::Edge> border;
  markDomains(cdt, cdt.infinite_face(), 0, border);
  while (!border.empty()) {
    CDT::Edge e = border.front();
    border.pop_front();
    CDT::Face_handle nb = e.first->neighbor(e.second);
    if (nb->info().nesting == -1) markDomains(cdt, nb, e.first->info().nesting + 1, border);
  }
  for (CDT::Face_handle f : cdt.finite_face_handles()) {
    if (!f->info().inside()) continue;
    triangles.push_back({f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()});
  }
  return static_cast<int>(triangles.size()) == n - 2;
}

bool selfIntersects(const Mesh& mesh) {
  Mesh tri = triangulated(mesh);
  std::vector<K::Point_3> points;
  points.reserve(tri.positions.size());
  for (const Vec3& p : tri.positions) points.emplace_back(p.x, p.y, p.z);
  std::vector<std::array<std::size_t, 3>> faces;
  faces.reserve(tri.faceSizes.size());
  for (size_t f = 0; f < tri.faceSizes.size(); ++f)
    faces.push_back({static_cast<std::size_t>(tri.faceVerts[3 * f]), static_cast<std::size_t>(tri.faceVerts[3 * f + 1]),
                     static_cast<std::size_t>(tri.faceVerts[3 * f + 2])});
  CGAL::Surface_mesh<K::Point_3> sm;
  CGAL::Polygon_mesh_processing::polygon_soup_to_polygon_mesh(points, faces, sm);
  return CGAL::Polygon_mesh_processing::does_self_intersect(sm);
}

}  // namespace pinna
