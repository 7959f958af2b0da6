// CGAL-backed kernel operations (see include/pinna/kernel.hpp).
//
// GCC 12 reports a "may be used uninitialized" in CGAL's self-intersection
// callback (self_intersections.h, its empty output iterator), where nothing
// is uninitialized; the warning is turned off for CGAL's headers only.
// (Clang, which builds the fuzzer, has no such warning.)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>
#include <CGAL/convex_hull_2.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#include <algorithm>
#include <array>
#include <list>
#include <stdexcept>

#include "pinna/fault.hpp"
#include "pinna/kernel.hpp"
#include "surface_mesh.hpp"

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

bool triangulatePolygon(const std::vector<Vec2>& polygon, std::vector<std::array<int, 3>>& triangles,
                        const std::vector<Vec2>& inner) {
  triangles.clear();
  const int n = static_cast<int>(polygon.size());
  const int k = static_cast<int>(inner.size());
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
  for (int i = 0; i < k; ++i) cdt.insert(K::Point_2(inner[i].x, inner[i].y))->info() = n + i;
  // An inner point on an outline point, or on the outline, is refused.
  if (static_cast<int>(cdt.number_of_vertices()) != n + k) return false;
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
  // A simple polygon with k points inside it has n - 2 + 2k triangles; an
  // inner point outside the polygon leaves fewer.
  return static_cast<int>(triangles.size()) == n - 2 + 2 * k;
}

bool selfIntersects(const Mesh& mesh) {
  kernel::SurfaceMesh sm;
  if (!kernel::toSurfaceMesh(mesh, sm)) return true;  // not even a valid polygon mesh
  return CGAL::Polygon_mesh_processing::does_self_intersect(sm);
}

const char* describe(SolidProblem p) {
  switch (p) {
    case SolidProblem::None: return "fine";
    case SolidProblem::Empty: return "empty";
    case SolidProblem::Open: return "not closed";
    case SolidProblem::NonManifold: return "not manifold";
    case SolidProblem::SelfIntersecting: return "self-intersecting";
    case SolidProblem::NoVolume: return "not bounding a volume";
  }
  return "invalid";
}

SolidProblem checkSolid(const Mesh& mesh) {
  namespace PMP = CGAL::Polygon_mesh_processing;
  if (mesh.faceSizes.empty()) return SolidProblem::Empty;
  kernel::SurfaceMesh sm;
  if (!kernel::toSurfaceMesh(mesh, sm)) return SolidProblem::NonManifold;
  if (!CGAL::is_closed(sm)) return SolidProblem::Open;
  if (PMP::does_self_intersect(sm)) return SolidProblem::SelfIntersecting;
  if (!PMP::does_bound_a_volume(sm)) return SolidProblem::NoVolume;
  return SolidProblem::None;
}

namespace {

// Carries each face's part through corefinement, and whether it lies on a
// hollow an input already had: split faces keep those of the face they
// split, copied faces those of their source. CGAL copies the visitor, so the
// state lives behind a pointer.
template <typename SM>
struct PartVisitor : CGAL::Polygon_mesh_processing::Corefinement::Default_visitor<SM> {
  using Face = typename SM::Face_index;
  using PartMap = typename SM::template Property_map<Face, int32_t>;
  using FlagMap = typename SM::template Property_map<Face, bool>;
  struct Maps {
    PartMap part;
    FlagMap ownHollow;
  };
  struct State {
    std::map<const SM*, Maps> maps;
    int32_t splitting = 0;
    bool splittingHollow = false;
  };
  std::shared_ptr<State> st = std::make_shared<State>();
  void before_subface_creations(Face f, SM& tm) {
    const Maps& m = st->maps.at(&tm);
    st->splitting = m.part[f];
    st->splittingHollow = m.ownHollow[f];
  }
  void after_subface_created(Face f, SM& tm) {
    Maps& m = st->maps.at(&tm);
    m.part[f] = st->splitting;
    m.ownHollow[f] = st->splittingHollow;
  }
  void after_face_copy(Face src, const SM& tsrc, Face dst, SM& tdst) {
    const Maps& from = st->maps.at(&tsrc);
    Maps& to = st->maps.at(&tdst);
    to.part[dst] = from.part[src];
    to.ownHollow[dst] = from.ownHollow[src];
  }
};

}  // namespace

std::vector<Vec2> convexHull(const std::vector<Vec2>& points) {
  std::vector<K::Point_2> in;
  in.reserve(points.size());
  for (const Vec2& p : points) in.emplace_back(p.x, p.y);
  std::sort(in.begin(), in.end());
  in.erase(std::unique(in.begin(), in.end()), in.end());
  std::vector<K::Point_2> h;
  if (in.size() < 3) h = in;
  else CGAL::convex_hull_2(in.begin(), in.end(), std::back_inserter(h));
  std::rotate(h.begin(), std::min_element(h.begin(), h.end()), h.end());
  std::vector<Vec2> out;
  out.reserve(h.size());
  for (const K::Point_2& p : h) out.emplace_back(p.x(), p.y());
  return out;
}

struct ExactSolid {
  kernel::ExactSurfaceMesh sm;
};

namespace {

// A copy of `m` with its vertices in the order of their exact positions and
// its faces in the order of their vertices (each from its smallest), the
// faces' parts kept. CGAL's corefinement leaves its result in an order that
// can depend on where its boxes were allocated (so on what else the process
// is doing), and two things downstream see that order: the next join, which
// triangulates differently, not only in another order, when its input comes
// in another order; and the rounded output, whose canonical order sorts by
// double positions, where two distinct exact vertices can round to the same
// doubles and then keep whatever order they came in. Every join's result
// goes through this copy, so neither sees CGAL's order.
kernel::ExactSurfaceMesh canonicalExact(const kernel::ExactSurfaceMesh& m) {
  using SM = kernel::ExactSurfaceMesh;
  std::vector<SM::Vertex_index> vs(m.vertices().begin(), m.vertices().end());
  std::stable_sort(vs.begin(), vs.end(), [&](SM::Vertex_index a, SM::Vertex_index b) {
    return CGAL::compare_xyz(m.point(a), m.point(b)) == CGAL::SMALLER;
  });
  std::vector<uint32_t> newIndex(m.num_vertices(), 0);
  for (size_t i = 0; i < vs.size(); ++i) newIndex[vs[i]] = static_cast<uint32_t>(i);
  auto part = m.property_map<SM::Face_index, int32_t>("f:part");
  // Corefinement leaves triangles only.
  struct Face {
    std::array<uint32_t, 3> v;
    int32_t part;
  };
  std::vector<Face> faces;
  faces.reserve(m.number_of_faces());
  for (SM::Face_index f : m.faces()) {
    Face face{{}, part.second ? part.first[f] : 0};
    size_t k = 0;
    for (SM::Vertex_index v : CGAL::vertices_around_face(m.halfedge(f), m)) {
      if (k == 3) throw std::logic_error("a joined face is not a triangle");
      face.v[k++] = newIndex[v];
    }
    if (k != 3) throw std::logic_error("a joined face is not a triangle");
    std::rotate(face.v.begin(), std::min_element(face.v.begin(), face.v.end()), face.v.end());
    faces.push_back(face);
  }
  std::stable_sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) {
    return a.v != b.v ? a.v < b.v : a.part < b.part;
  });
  SM c;
  c.reserve(static_cast<SM::size_type>(vs.size()), static_cast<SM::size_type>(m.number_of_edges()),
            static_cast<SM::size_type>(faces.size()));
  for (SM::Vertex_index v : vs) c.add_vertex(m.point(v));
  auto cpart = c.add_property_map<SM::Face_index, int32_t>("f:part", 0).first;
  for (const Face& f : faces) {
    SM::Face_index nf = c.add_face(SM::Vertex_index(f.v[0]), SM::Vertex_index(f.v[1]), SM::Vertex_index(f.v[2]));
    // The same faces of a valid mesh, so this cannot happen; if it does, the
    // join's stage reports it as pinna's fault.
    if (nf == SM::null_face()) throw std::logic_error("a joined face could not be copied in canonical order");
    cpart[nf] = f.part;
  }
  return c;
}

// Rounding an exact result to doubles can put the three corners of a sliver
// on one line, or two of them on one point, and the faces around such a
// degenerate face then cross. Collapsing the degenerate faces (CGAL's
// repair) leaves a closed, manifold surface that does not. A result without
// any is left as it is; most have none.
void removeRoundedSlivers(Mesh& out) {
  auto at = [&](size_t k) {
    const Vec3& p = out.positions[static_cast<size_t>(out.faceVerts[k])];
    return kernel::K::Point_3(p.x, p.y, p.z);
  };
  bool degenerate = false;
  for (size_t k = 0; k + 2 < out.faceVerts.size() && !degenerate; k += 3)
    degenerate = CGAL::collinear(at(k), at(k + 1), at(k + 2));
  if (!degenerate) return;
  kernel::SurfaceMesh sm;
  if (!kernel::toSurfaceMesh(out, sm)) return;
  CGAL::Polygon_mesh_processing::remove_degenerate_faces(sm);
  sm.collect_garbage();
  std::vector<std::string> names = std::move(out.partNames);
  kernel::fromSurfaceMesh(sm, out);
  out.partNames = std::move(names);
}

}  // namespace

// Booleans run with exact constructions, folded without rounding between
// steps: a chain of unions rounded to doubles after every step left crossing
// slivers at triple junctions.
bool joinSolids(bool difference, const std::vector<const Mesh*>& inputs, Mesh& out, std::vector<SeamSegment>& seam,
                JoinResult& result, const std::vector<bool>& checked, const std::vector<const ExactSolid*>& exact,
                const JoinWants& wants) {
  namespace PMP = CGAL::Polygon_mesh_processing;
  namespace params = CGAL::parameters;
  using SM = kernel::ExactSurfaceMesh;
  using Face = SM::Face_index;
  result = JoinResult{};
  if (faultRequested("union", "cgal"))
    throw CGAL::Failure_exception("CGAL", "injected", __FILE__, __LINE__, "a fault injected by PINNA_FAULT");
  result.touched.assign(inputs.size(), true);
  result.separate.assign(inputs.size(), false);
  if (inputs.empty()) return false;
  auto exactOf = [&](size_t k) { return k < exact.size() ? exact[k] : nullptr; };
  auto load = [&](size_t k, SM& sm) {
    if (const ExactSolid* e = exactOf(k)) {
      sm = e->sm;  // canonical: made by a join below
      return true;
    }
    return kernel::toSurfaceMesh(*inputs[k], sm);
  };
  SM acc;
  if (!load(0, acc)) {
    result.error = "it is not a valid polygon mesh";
    return false;
  }
  std::vector<std::string> names = inputs[0]->partNames;
  auto countComponents = [](SM& m) {
    auto fcc = m.add_property_map<Face, std::size_t>("f:cc", 0).first;
    std::size_t n = PMP::connected_components(m, fcc);
    m.remove_property_map(fcc);
    return n;
  };
  // The volume of each connected component of `m` (negative for a closed
  // shell facing inward: a hollow), in doubles: a hollow's volume, not its
  // sign at a tie, is what matters, and one of zero volume is left alone.
  auto componentVolumes = [](SM& m, SM::Property_map<Face, std::size_t> fcc) {
    std::size_t n = PMP::connected_components(m, fcc);
    std::vector<double> volume(n, 0.0);
    if (n < 2) return volume;  // one component: the solid itself
    for (Face f : m.faces()) {
      std::array<Vec3, 3> c;
      int k = 0;
      for (auto v : CGAL::vertices_around_face(m.halfedge(f), m)) {
        const auto& p = m.point(v);
        c[static_cast<size_t>(k++)] = Vec3(kernel::toDouble(p.x()), kernel::toDouble(p.y()), kernel::toDouble(p.z()));
      }
      volume[fcc[f]] += glm::dot(c[0], glm::cross(c[1], c[2])) / 6.0;
    }
    return volume;
  };
  // Marks the faces of `m`'s own hollows (as a difference cuts them), so the
  // union that takes `m` keeps them; with `look` false, none.
  auto markOwnHollows = [&](SM& m, bool look) {
    auto own = m.add_property_map<Face, bool>("f:ownHollow", false).first;
    if (!look) return own;
    auto fcc = m.add_property_map<Face, std::size_t>("f:cc", 0).first;
    std::vector<double> volume = componentVolumes(m, fcc);
    for (Face f : m.faces()) own[f] = volume.size() > 1 && volume[fcc[f]] < 0;
    m.remove_property_map(fcc);
    return own;
  };
  // A union of solids is solid inside: a shell the two inputs enclose
  // between them without filling (a closed component facing inward) is a
  // hollow no one can reach, and it is filled by removing that shell. A
  // hollow an input already had is kept, even where the other input reaches
  // into it: it was asked for.
  auto fillHollows = [&](SM& m, SM::Property_map<Face, bool> own) {
    auto fcc = m.add_property_map<Face, std::size_t>("f:cc", 0).first;
    std::vector<double> volume = componentVolumes(m, fcc);
    std::size_t n = volume.size();
    std::vector<bool> kept(n, false);
    for (Face f : m.faces())
      if (own[f]) kept[fcc[f]] = true;
    std::vector<std::size_t> hollow;
    for (std::size_t c = 0; c < n && n > 1; ++c)
      if (volume[c] < 0 && !kept[c]) {
        hollow.push_back(c);
        result.hollows.push_back(-volume[c]);
      }
    if (!hollow.empty()) {
      PMP::remove_connected_components(m, hollow, fcc);
      m.collect_garbage();
      n -= hollow.size();
    }
    m.remove_property_map(fcc);
    return n;
  };
  std::size_t comps = countComponents(acc);
  for (size_t i = 1; i < inputs.size(); ++i) {
    result.failed = i;
    SM next, mo;
    if (!load(i, next)) {
      result.error = "it is not a valid polygon mesh";
      return false;
    }
    auto pn = next.property_map<Face, int32_t>("f:part").first;
    for (Face f : next.faces()) pn[f] += static_cast<int32_t>(names.size());
    PartVisitor<SM> vis;
    vis.st->maps[&acc] = {acc.property_map<Face, int32_t>("f:part").first,
                           markOwnHollows(acc, !difference && comps > 1)};
    vis.st->maps[&next] = {pn, markOwnHollows(next, !difference)};
    auto moOwn = mo.add_property_map<Face, bool>("f:ownHollow", false).first;
    vis.st->maps[&mo] = {mo.add_property_map<Face, int32_t>("f:part", 0).first, moOwn};
    auto seamMap = mo.add_property_map<SM::Edge_index, bool>("e:seam", false).first;
    // CGAL's look for crossings near the intersection costs as much as the
    // corefinement itself: ask for it only in a mesh that holds an input not
    // known to be clean. The fold of clean inputs stays clean: it is exact.
    auto known = [&](size_t k) { return (k < checked.size() && checked[k]) || exactOf(k); };
    const bool checkAcc = !known(0), checkNext = !known(i);
    bool ok = false;
    try {
      ok = difference ? PMP::corefine_and_compute_difference(acc, next, mo,
                                                             params::visitor(vis).throw_on_self_intersection(checkAcc),
                                                             params::throw_on_self_intersection(checkNext),
                                                             params::edge_is_constrained_map(seamMap))
                      : PMP::corefine_and_compute_union(acc, next, mo,
                                                        params::visitor(vis).throw_on_self_intersection(checkAcc),
                                                        params::throw_on_self_intersection(checkNext),
                                                        params::edge_is_constrained_map(seamMap));
    } catch (const PMP::Corefinement::Self_intersection_exception&) {
      result.error = "a solid intersects itself where the two meet";
      return false;
    }
    if (!ok) {
      result.error = std::string("the ") + (difference ? "difference" : "union") +
                     " is not a manifold surface (the solids touch along a line or at a point)";
      return false;
    }
    std::size_t now = difference ? countComponents(mo) : fillHollows(mo, moOwn);
    mo.remove_property_map(moOwn);
    bool met = false;
    for (SM::Edge_index e : mo.edges()) {
      if (!seamMap[e]) continue;
      met = true;
      if (!wants.seamPoints) break;
      const auto& p = mo.point(mo.vertex(e, 0));
      const auto& q = mo.point(mo.vertex(e, 1));
      seam.push_back({Vec3(kernel::toDouble(p.x()), kernel::toDouble(p.y()), kernel::toDouble(p.z())),
                      Vec3(kernel::toDouble(q.x()), kernel::toDouble(q.y()), kernel::toDouble(q.z()))});
    }
    mo.remove_property_map(seamMap);
    result.touched[i] = met;
    result.separate[i] = now > comps;
    comps = now;
    names.insert(names.end(), inputs[i]->partNames.begin(), inputs[i]->partNames.end());
    acc = canonicalExact(mo);
  }
  if (wants.rounded) {
    kernel::fromSurfaceMesh(acc, out);
    removeRoundedSlivers(out);
    // The order of doubles, ties kept in the exact order `acc` already has.
    canonicalOrder(out);
  } else {
    out = Mesh{};
  }
  out.partNames = names;
  result.exact = std::make_shared<const ExactSolid>(ExactSolid{std::move(acc)});
  // The seam too: sort its segments, each from its smaller end.
  for (SeamSegment& sg : seam) {
    auto less = [](const Vec3& a, const Vec3& b) {
      return a.x != b.x ? a.x < b.x : a.y != b.y ? a.y < b.y : a.z < b.z;
    };
    if (less(sg[1], sg[0])) std::swap(sg[0], sg[1]);
  }
  std::sort(seam.begin(), seam.end(), [](const SeamSegment& a, const SeamSegment& b) {
    for (int e = 0; e < 2; ++e)
      for (int k = 0; k < 3; ++k)
        if (a[e][k] != b[e][k]) return a[e][k] < b[e][k];
    return false;
  });
  return true;
}

bool unionSolids(const Mesh& a, const Mesh& b, Mesh& out, std::vector<SeamSegment>& seam, std::string& error) {
  JoinResult r;
  bool ok = joinSolids(false, {&a, &b}, out, seam, r);
  error = r.error;
  return ok;
}

bool differenceSolids(const Mesh& a, const Mesh& b, Mesh& out, std::vector<SeamSegment>& seam, std::string& error) {
  JoinResult r;
  bool ok = joinSolids(true, {&a, &b}, out, seam, r);
  error = r.error;
  return ok;
}

}  // namespace pinna
