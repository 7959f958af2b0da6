// pinna — the polygon mesh passed between the geometry stages.
//
// Consumed and produced by sweep, join, smooth and export. Positions are in
// mm. Faces are CCW seen from outside, stored flattened: face f has
// faceSizes[f] vertices (4 = quad, kept for subdivision; 3 = triangle)
// starting at the running sum of the sizes before it. Each face remembers the
// part it came from (an index into partNames).
#pragma once

#include <cstdint>
#include <set>
#include <utility>
#include <string>
#include <vector>

#include "pinna/math.hpp"

namespace pinna {

using PartId = int32_t;

/// An edge the script asked to keep sharp, by its two end positions (so it
/// survives the renumbering of later joins), with its OpenSubdiv sharpness
/// (0 smooth ... 10 infinitely sharp).
struct Crease {
  Vec3 a, b;
  float sharpness = 10;
};

struct Mesh {
  std::vector<Vec3> positions;
  std::vector<int32_t> faceSizes;
  std::vector<int32_t> faceVerts;
  std::vector<PartId> facePart;
  std::vector<std::string> partNames;
  /// Optional unit normals, one per position (the limit normals after
  /// smoothing). Empty: normals come from the faces.
  std::vector<Vec3> normals;
  /// Edges to keep sharp when smoothing; an entry whose positions are no
  /// longer an edge (a later join split it) is ignored.
  std::vector<Crease> creases;

  size_t faceCount() const { return faceSizes.size(); }
  /// Appends `other`, offsetting its indices and part ids.
  void append(const Mesh& other);
};

/// The same surface with every face split into triangles (a quad along its
/// shorter diagonal, a larger polygon as a fan).
Mesh triangulated(const Mesh& m);

/// Puts a mesh in canonical order: vertices sorted by position, each face
/// rotated to start at its smallest vertex, faces sorted. The same surface
/// then has the same arrays whatever order a library built it in.
void canonicalOrder(Mesh& m);

/// The mesh as a file of 32-bit floats holds it: positions rounded to float,
/// vertices that then coincide merged (the first one's normal kept), and the
/// faces that collapse (a sliver whose corners round together) dropped, so
/// no written face repeats a vertex.
Mesh weldedAsFloat(const Mesh& m);

/// Moves every position by `t` (mm); flips the winding when det(t) < 0 so the
/// faces stay CCW seen from outside.
Mesh transformed(const Mesh& m, const Mat4& t);

/// Per-corner normals for display: a corner averages the area-weighted
/// normals of the faces around its vertex that lie within `creaseAngle`
/// radians of its own face, so flat caps keep a sharp rim; a mesh that carries
/// its own normals uses them. Returns one normal per entry of faceVerts.
std::vector<Vec3> cornerNormals(const Mesh& m, double creaseAngle);

/// Topology and size figures of a mesh, computed independently of how it was made.
struct MeshStats {
  size_t vertices = 0, faces = 0, triangles = 0;  // triangles after splitting faces
  size_t boundaryEdges = 0;      // edges with one face: 0 when closed
  size_t nonManifoldEdges = 0;   // edges with more than two faces
  size_t misorientedEdges = 0;   // edges whose two faces run the same way along them
  size_t nonManifoldVertices = 0;  // vertices whose faces form more than one fan
  size_t components = 0;         // connected by shared edges
  size_t degenerateFaces = 0;    // faces of (near) zero area
  double area = 0;               // mm^2
  double volume = 0;             // mm^3, signed: positive when oriented outward
  Vec3 min{0}, max{0};           // bounding box
  bool closed() const { return boundaryEdges == 0 && faces > 0; }
  bool manifold() const { return nonManifoldEdges == 0 && nonManifoldVertices == 0 && misorientedEdges == 0; }
};

MeshStats meshStats(const Mesh& m);

/// The edges of `m` its creases name, as (smaller, larger) vertex index
/// pairs in order, with their sharpness (the largest given) when asked.
std::set<std::pair<int32_t, int32_t>> creaseEdges(const Mesh& m, std::vector<float>* sharpness = nullptr);

/// The distribution of dihedral angles (between the normals of the two faces
/// of each interior edge; 0 = flat), in degrees. Faces are triangulated
/// first, so a quad's own fold counts too. Edges the mesh lists as creases
/// are left out of the figures and counted apart, with their largest angle.
struct DihedralStats {
  size_t edges = 0;
  double mean = 0, p99 = 0, p999 = 0, max = 0;
  size_t creaseEdges = 0;
  double creaseMax = 0;
};
DihedralStats dihedralStats(const Mesh& m);

}  // namespace pinna
