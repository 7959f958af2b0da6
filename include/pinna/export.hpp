// pinna — writing meshes to files.
//
// Consumes named meshes in mm; produces file bytes: glTF 2.0 (.glb, .gltf:
// metres, +Y up, one node and mesh per part, normals and indices, a skin-tone
// PBR material), binary STL, OBJ and binary PLY (mm, model axes). Encoding
// is deterministic: the same meshes give the same bytes. Files are written
// atomically: a temporary file in the same folder, then a rename.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "pinna/mesh.hpp"

namespace pinna {

enum class Format { Glb, Gltf, Stl, Obj, Ply };

struct ExportNode {
  std::string name;
  Mesh mesh;
};

struct ExportModel {
  std::vector<ExportNode> nodes;
  /// Named points in mm (the script's landmarks); glTF carries them in the
  /// scene's extras, {"pinna_landmarks": {"NAME": [x, y, z], ...}}, in glTF
  /// axes and metres, so `pinna measure` can read a built file on its own.
  std::map<std::string, Vec3> landmarks;
};

/// The format named by a path's extension; false if it names none.
bool formatFromPath(const std::string& path, Format& format);

/// The file contents of `model` in `format`. Throws std::runtime_error if
/// tinygltf fails, std::bad_alloc if memory runs out.
std::string encodeModel(const ExportModel& model, Format format);

/// Model axes (x forward, y to the left of the head, z up, mm) to glTF's
/// (metres, +Y up, +Z out of the right ear toward a viewer): (x, z, -y) / 1000.
Vec3 toGltf(const Vec3& p);
Vec3 fromGltf(const Vec3& p);

/// Writes `bytes` to `path` through a temporary file and a rename, so `path`
/// is either left as it was or replaced whole. False (with `error`) on failure.
bool writeFileAtomic(const std::string& path, const std::string& bytes, std::string& error);

/// Reads the triangles of every mesh of a .glb or .gltf file into one Mesh in
/// model axes and mm (the inverse of toGltf). False (with `error`) on failure.
bool readGltf(const std::string& path, Mesh& out, std::string& error,
              std::map<std::string, Vec3>* landmarks = nullptr);

}  // namespace pinna
