// pinna — subdivision smoothing with OpenSubdiv.
//
// Consumes a closed Mesh; produces the mesh refined `level` times (Loop when
// every face is a triangle, Catmull-Clark otherwise) with positions moved to
// the limit surface and limit normals attached. Faces keep their parts. No
// creases are added: the limit surface is smooth everywhere. Cost: 4^level
// times the faces.
#pragma once

#include <string>

#include "pinna/mesh.hpp"

namespace pinna {

struct SmoothOptions {
  int level = 2;  // refinement levels, 0 to 4; 0 only projects to the limit
};

/// False (with `error`) when OpenSubdiv cannot refine the mesh.
bool smoothMesh(const Mesh& in, const SmoothOptions& opts, Mesh& out, std::string& error);

}  // namespace pinna
