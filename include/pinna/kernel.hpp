// pinna — the computational-geometry kernel behind a header of plain types.
//
// All CGAL code lives in src/kernel/; nothing here names a CGAL type, so
// CGAL's heavy headers are compiled in as few translation units as possible.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "pinna/math.hpp"
#include "pinna/mesh.hpp"

namespace pinna {

/// Triangulates a simple polygon (concave and overhanging shapes allowed) by a
/// constrained Delaunay triangulation, keeping the triangles inside it, with
/// the points `inner` (strictly inside it) as further vertices. Triangles
/// index into `polygon` (0 .. n-1), then `inner` (n ..), and run
/// counterclockwise. Returns false if the polygon crosses itself or repeats a
/// point, or an inner point is not strictly inside it or repeats a point.
bool triangulatePolygon(const std::vector<Vec2>& polygon, std::vector<std::array<int, 3>>& triangles,
                        const std::vector<Vec2>& inner = {});

/// The convex hull of `points`: its corners counterclockwise from the
/// smallest (by x, then y), without points on its edges (CGAL's
/// `convex_hull_2`, exact predicates). Fewer than three distinct points come
/// back sorted.
std::vector<Vec2> convexHull(const std::vector<Vec2>& points);

/// Whether any two faces of `mesh` (triangulated) intersect other than at
/// shared vertices and edges. Uses CGAL's Polygon Mesh Processing with exact
/// predicates; cost O(n log n) in the number of triangles.
bool selfIntersects(const Mesh& mesh);

/// What is wrong with a mesh as an input to a boolean, if anything.
enum class SolidProblem { None, Empty, Open, NonManifold, SelfIntersecting, NoVolume };
SolidProblem checkSolid(const Mesh& mesh);
const char* describe(SolidProblem p);

/// A piece of the curve where two solids were joined (mm).
using SeamSegment = std::array<Vec3, 2>;

/// Joins closed solids by corefinement, in order: the union of all of them,
/// or (`difference`) the first with the others cut away. The fold runs in
/// exact arithmetic (exact predicates and constructions) and is rounded to
/// doubles once at the end. The result is triangles; each face keeps its part
/// (the inputs' partNames are concatenated); the intersection curves are
/// appended to `seam`. `touched[i]` (i >= 1) tells whether input i met the
/// solid before it, `separate[i]` whether it added a separate piece. False
/// (with `error` and `failed`, the input being joined) when CGAL fails.
/// `checked[i]` says input i is known to be free of self-intersection (a
/// checked sweep); CGAL looks for crossings, where the solids meet, only in
/// the others (such as a join's rounded output), and a crossing it finds is
/// an error. `exact[i]`, when given and not null, is input i as an earlier
/// join left it before rounding (`JoinResult::exact`): the join then starts
/// from that, so a chain of joins is rounded only once, at its end. A
/// rounding can make a surface cross itself where the next join meets it.
/// `wants` says what of the result the caller uses besides `exact`: without
/// `rounded`, `out` gets only the part names (a join whose result only other
/// joins take skips the rounding, which evaluates every new vertex exactly);
/// without `seamPoints`, `seam` is left as it is (`touched` is told all the
/// same). Either way the exact result, and so every later join and the
/// rounding at the end, is the same. A union is filled: a hollow its inputs
/// enclose between them (an inward-facing closed shell) is removed, and its
/// volume told in `hollows`; a hollow an input already has (a difference
/// keeps those it cuts) is kept, also where the other input reaches into it.
struct ExactSolid;  // opaque: CGAL's types stay in src/kernel/
struct JoinWants {
  bool rounded = true;
  bool seamPoints = true;
};
struct JoinResult {
  std::vector<bool> touched, separate;
  size_t failed = 0;
  std::string error;
  std::shared_ptr<const ExactSolid> exact;  // the result before rounding
  std::vector<double> hollows;  // mm^3: each hollow a union enclosed and filled
};
bool joinSolids(bool difference, const std::vector<const Mesh*>& inputs, Mesh& out, std::vector<SeamSegment>& seam,
                JoinResult& result, const std::vector<bool>& checked = {},
                const std::vector<const ExactSolid*>& exact = {}, const JoinWants& wants = {});

/// Two-input shorthands of joinSolids.
bool unionSolids(const Mesh& a, const Mesh& b, Mesh& out, std::vector<SeamSegment>& seam, std::string& error);
bool differenceSolids(const Mesh& a, const Mesh& b, Mesh& out, std::vector<SeamSegment>& seam, std::string& error);

struct BlendOptions {
  double radius = 1;   // mm: the band on each side of the seam that is rounded
  bool fair = true;    // false: remesh the band only (preview quality)
};
enum class BlendStatus { Ok, TooWide, Failed };

/// Rounds the creases along `seam`: the faces within `radius` of it are
/// remeshed to an edge length of radius / 4 (at least 0.1 mm), then the
/// vertices within the band are faired with tangential continuity (CGAL PMP
/// `fair`, continuity 1) while everything outside stays where it was. An
/// empty seam (an input wholly inside the others) leaves the mesh as it is.
BlendStatus blendSeam(Mesh& mesh, const std::vector<SeamSegment>& seam, const BlendOptions& opts,
                      std::string& error);

}  // namespace pinna
