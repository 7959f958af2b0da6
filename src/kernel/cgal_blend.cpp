// Seam blending: remesh the band around a join's seam, then fair it (see
// include/pinna/kernel.hpp). The second and last CGAL translation unit.
#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_segment_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Polygon_mesh_processing/bbox.h>
#include <CGAL/Polygon_mesh_processing/fair.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>

#include <cmath>
#include <cstdio>
#include <iterator>
#include <set>
#include <stdexcept>

#include "pinna/kernel.hpp"
#include "surface_mesh.hpp"

namespace pinna {

namespace {

using kernel::K;
using kernel::SurfaceMesh;
using Segment = K::Segment_3;
using SegIt = std::vector<Segment>::const_iterator;
using Primitive = CGAL::AABB_segment_primitive<K, SegIt>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
using Vertex = SurfaceMesh::Vertex_index;
using Face = SurfaceMesh::Face_index;
using FacePrimitive = CGAL::AABB_face_graph_triangle_primitive<SurfaceMesh>;
using FaceTree = CGAL::AABB_tree<CGAL::AABB_traits<K, FacePrimitive>>;

// Faces made by remeshing have no part yet: give each the part of the
// nearest face of the surface as it was before. Remeshing keeps its faces on
// the band (`band`, faces of `before`), so the nearest is looked for among
// the band and the faces touching it; for every remeshed face of the shipped
// models that is the face the whole surface gives. A tie on the band's rim
// could go either way.
void restoreParts(SurfaceMesh& sm, const SurfaceMesh& before, const std::vector<Face>& band) {
  auto part = sm.property_map<Face, int32_t>("f:part").first;
  auto oldPart = before.property_map<Face, int32_t>("f:part").first;
  std::set<Face> near(band.begin(), band.end());
  for (Face f : band)
    for (Vertex v : CGAL::vertices_around_face(before.halfedge(f), before))
      for (Face g : CGAL::faces_around_target(before.halfedge(v), before))
        if (g != SurfaceMesh::null_face()) near.insert(g);
  FaceTree tree(near.begin(), near.end(), before);
  tree.accelerate_distance_queries();
  for (Face f : sm.faces()) {
    if (part[f] >= 0) continue;
    K::Point_3 c = CGAL::centroid(sm.point(sm.target(sm.halfedge(f))), sm.point(sm.target(sm.next(sm.halfedge(f)))),
                                  sm.point(sm.source(sm.halfedge(f))));
    part[f] = oldPart[tree.closest_point_and_primitive(c).second];
  }
}

// Fairing can leave a few tiny folds where seams meet closely. Each vertex of
// a face folded by more than 60 degrees against a neighbour, and its ring,
// moves to the mean of its neighbours for a few rounds; only vertices of the
// faired band move.
void unfold(SurfaceMesh& sm, const std::set<Vertex>& movable) {
  auto normal = [&](Face f) {
    auto h = sm.halfedge(f);
    const K::Point_3 &a = sm.point(sm.source(h)), &b = sm.point(sm.target(h)), &c = sm.point(sm.target(sm.next(h)));
    K::Vector_3 n = CGAL::cross_product(b - a, c - a);
    double l = std::sqrt(n.squared_length());
    return l > 0 ? n / l : n;
  };
  for (int round = 0; round < 3; ++round) {
    std::set<Vertex> bad;
    for (SurfaceMesh::Edge_index e : sm.edges()) {
      auto h = sm.halfedge(e);
      if (sm.is_border(e)) continue;
      Face f = sm.face(h), g = sm.face(sm.opposite(h));
      if (normal(f) * normal(g) > 0.5) continue;  // within 60 degrees
      for (Face x : {f, g})
        for (Vertex v : CGAL::vertices_around_face(sm.halfedge(x), sm)) bad.insert(v);
    }
    std::set<Vertex> ring = bad;
    for (Vertex v : bad)
      for (Vertex w : CGAL::vertices_around_target(sm.halfedge(v), sm)) ring.insert(w);
    std::vector<Vertex> move;
    for (Vertex v : ring)
      if (movable.count(v)) move.push_back(v);
    if (move.empty()) return;
    for (int it = 0; it < 10; ++it) {
      std::vector<K::Point_3> next;
      next.reserve(move.size());
      for (Vertex v : move) {
        double x = 0, y = 0, z = 0;
        int n = 0;
        for (Vertex w : CGAL::vertices_around_target(sm.halfedge(v), sm)) {
          const K::Point_3& p = sm.point(w);
          x += p.x(), y += p.y(), z += p.z(), ++n;
        }
        next.emplace_back(x / n, y / n, z / n);
      }
      for (size_t i = 0; i < move.size(); ++i) sm.point(move[i]) = next[i];
    }
  }
}

}  // namespace

BlendStatus blendSeam(Mesh& mesh, const std::vector<SeamSegment>& seam, const BlendOptions& opts,
                      std::string& error) {
  namespace PMP = CGAL::Polygon_mesh_processing;
  namespace params = CGAL::parameters;
  // No seam: every input lies inside the others (parts that do not meet at
  // all are refused by the join), so the union has no crease to round.
  if (seam.empty()) return BlendStatus::Ok;
  SurfaceMesh sm;
  if (!kernel::toSurfaceMesh(mesh, sm)) {
    error = "the joined mesh is not a valid polygon mesh";
    return BlendStatus::Failed;
  }
  std::vector<Segment> segs;
  segs.reserve(seam.size());
  for (const SeamSegment& s : seam) segs.emplace_back(K::Point_3(s[0].x, s[0].y, s[0].z), K::Point_3(s[1].x, s[1].y, s[1].z));
  Tree tree(segs.begin(), segs.end());
  tree.accelerate_distance_queries();
  const double r = opts.radius, r2 = r * r;
  // Whether a vertex is within the radius of the seam: most of the surface
  // is outside the seam's box grown by the radius, which is a cheaper test
  // than the distance to the seam.
  const CGAL::Bbox_3 seamBox = tree.bbox();
  auto near = [&](Vertex v) {
    const K::Point_3& p = sm.point(v);
    if (p.x() < seamBox.xmin() - r || p.x() > seamBox.xmax() + r || p.y() < seamBox.ymin() - r ||
        p.y() > seamBox.ymax() + r || p.z() < seamBox.zmin() - r || p.z() > seamBox.zmax() + r)
      return false;
    return tree.squared_distance(p) <= r2;
  };

  // The band: every face with a vertex within the radius of the seam (each
  // vertex is asked once, though several faces share it).
  std::vector<Face> band;
  {
    std::vector<signed char> isNear(sm.number_of_vertices() + sm.number_of_removed_vertices(), -1);
    for (Face f : sm.faces()) {
      for (Vertex v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
        signed char& n = isNear[v.idx()];
        if (n < 0) n = near(v) ? 1 : 0;
        if (n) {
          band.push_back(f);
          break;
        }
      }
    }
  }
  if (band.size() * 10 > sm.number_of_faces() * 9) {
    error = "the band within the radius covers " + std::to_string(100 * band.size() / sm.number_of_faces()) +
            "% of the surface";
    return BlendStatus::TooWide;
  }
  const double edge = std::max(0.1, opts.radius / 4);
  // Where the blend can change the surface: remeshing keeps the band's
  // vertices on the band as it was, so inside the band's box, and fairing
  // moves only the band's inner vertices, whose new places are added below.
  CGAL::Bbox_3 changed;
  for (Face f : band) changed += PMP::face_bbox(f, sm);
  try {
    SurfaceMesh before = sm;
    // CGAL 5.5's remeshing of a part of a mesh can ask, in its edge flips,
    // for the patch of a face outside the part, and throw std::out_of_range
    // ("map::at"; seen in a narrow ear with a narrow cavum, d6 25 and d3
    // 10 mm). The band is remeshed again from the same start at a slightly
    // shorter, then longer edge, which meets other flips.
    const double tries[] = {edge, 0.9 * edge, 1.1 * edge};
    for (size_t t = 0;; ++t) {
      try {
        PMP::isotropic_remeshing(band, tries[t], sm, params::number_of_iterations(3));
        break;
      } catch (const std::out_of_range& e) {
        if (t + 1 == std::size(tries)) {
          char lengths[96];
          std::snprintf(lengths, sizeof lengths, "%.2f, %.2f and %.2f mm", tries[0], tries[1], tries[2]);
          error = std::string("remeshing the rounded band failed at edge lengths of ") + lengths +
                  " (CGAL: " + e.what() + "); a slightly different radius meets other flips";
          return BlendStatus::Failed;
        }
        sm = before;
      }
    }
    sm.collect_garbage();
    restoreParts(sm, before, band);
    if (opts.fair) {
      // Fair the vertices strictly inside the band; its rim stays fixed, so the
      // surface outside the band does not move and meets the fillet tangentially.
      std::set<Vertex> region;
      for (Vertex v : sm.vertices())
        if (near(v) && !sm.is_border(v)) region.insert(v);
      std::set<Vertex> inside;
      for (Vertex v : region) {
        bool rim = false;
        for (Vertex w : CGAL::vertices_around_target(sm.halfedge(v), sm)) rim = rim || !region.count(w);
        if (!rim) inside.insert(v);
      }
      std::vector<Vertex> verts(inside.begin(), inside.end());
      if (!verts.empty() && !PMP::fair(sm, verts, params::fairing_continuity(1))) {
        error = "fairing found no solution for this band";
        return BlendStatus::Failed;
      }
      unfold(sm, inside);
      for (Vertex v : inside) changed += sm.point(v).bbox();
    }
  } catch (const std::exception& e) {
    error = std::string("the blend failed: ") + e.what();
    return BlendStatus::Failed;
  }
  // The surface outside the band is as the join made it, so a crossing the
  // blend made has a face in the changed box: only the faces whose boxes
  // meet it are tested against each other.
  std::vector<Face> nearChanged;
  for (Face f : sm.faces())
    if (CGAL::do_overlap(PMP::face_bbox(f, sm), changed)) nearChanged.push_back(f);
  std::vector<std::pair<Face, Face>> crossing;
  PMP::self_intersections(nearChanged, sm, std::back_inserter(crossing));
  if (!crossing.empty()) {
    auto p = sm.point(sm.target(sm.halfedge(crossing.front().first)));
    char at[96];
    std::snprintf(at, sizeof at, " near (%.1f, %.1f, %.1f) mm", p.x(), p.y(), p.z());
    error = std::string("the rounded band folds over itself") + at;
    return BlendStatus::TooWide;
  }
  Mesh out;
  kernel::fromSurfaceMesh(sm, out);
  out.partNames = mesh.partNames;
  mesh = std::move(out);
  return BlendStatus::Ok;
}

}  // namespace pinna
