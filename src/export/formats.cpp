// STL, OBJ and PLY encoders, format dispatch and atomic file writing.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "pinna/export.hpp"
#include "pinna/fault.hpp"

namespace pinna {

std::string encodeGltf(const ExportModel& model, bool binary);  // tinygltf_impl.cpp

bool formatFromPath(const std::string& path, Format& format) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".glb") format = Format::Glb;
  else if (ext == ".gltf") format = Format::Gltf;
  else if (ext == ".stl") format = Format::Stl;
  else if (ext == ".obj") format = Format::Obj;
  else if (ext == ".ply") format = Format::Ply;
  else return false;
  return true;
}

namespace {

template <typename T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // little-endian on every machine we build for
  out.append(b, sizeof(T));
}

std::string encodeStl(const ExportModel& model) {
  std::string out(80, '\0');
  std::string head = "binary STL written by pinna, millimetres";
  std::memcpy(out.data(), head.data(), head.size());
  uint32_t count = 0;
  std::vector<Mesh> tris;
  for (const ExportNode& n : model.nodes) {
    tris.push_back(triangulated(n.mesh));
    count += static_cast<uint32_t>(tris.back().faceSizes.size());
  }
  put(out, count);
  for (const Mesh& t : tris) {
    for (size_t f = 0; f < t.faceSizes.size(); ++f) {
      const Vec3& a = t.positions[t.faceVerts[3 * f]];
      const Vec3& b = t.positions[t.faceVerts[3 * f + 1]];
      const Vec3& c = t.positions[t.faceVerts[3 * f + 2]];
      Vec3 nrm = glm::cross(b - a, c - a);
      double l = glm::length(nrm);
      if (l > 0) nrm /= l;
      for (const Vec3& v : {nrm, a, b, c})
        for (int k = 0; k < 3; ++k) put(out, static_cast<float>(v[k]));
      put(out, static_cast<uint16_t>(0));
    }
  }
  return out;
}

void appendf(std::string& out, const char* fmt, double a, double b, double c) {
  char buf[128];
  int n = std::snprintf(buf, sizeof buf, fmt, a, b, c);
  out.append(buf, static_cast<size_t>(n));
}

std::string encodeObj(const ExportModel& model) {
  std::string out = "# written by pinna; millimetres; x forward, y left, z up\n";
  size_t base = 1;
  for (const ExportNode& n : model.nodes) {
    out += "o " + n.name + "\n";
    for (const Vec3& p : n.mesh.positions) appendf(out, "v %.6f %.6f %.6f\n", p.x, p.y, p.z);
    // Faces grouped by the swept part they came from (`g NAME`), in part order.
    std::vector<size_t> start(n.mesh.faceSizes.size());
    for (size_t f = 0, at = 0; f < start.size(); at += static_cast<size_t>(n.mesh.faceSizes[f]), ++f) start[f] = at;
    auto partOf = [&](size_t f) { return n.mesh.facePart.empty() ? 0 : static_cast<size_t>(n.mesh.facePart[f]); };
    size_t parts = std::max<size_t>(1, n.mesh.partNames.size());
    for (size_t f = 0; f < start.size(); ++f) parts = std::max(parts, partOf(f) + 1);
    for (size_t part = 0; part < parts; ++part) {
      bool named = false;
      for (size_t f = 0; f < start.size(); ++f) {
        if (partOf(f) != part) continue;
        if (!named && part < n.mesh.partNames.size()) out += "g " + n.mesh.partNames[part] + "\n";
        named = true;
        out += "f";
        for (int i = 0; i < n.mesh.faceSizes[f]; ++i)
          out += " " + std::to_string(base + static_cast<size_t>(n.mesh.faceVerts[start[f] + static_cast<size_t>(i)]));
        out += "\n";
      }
    }
    base += n.mesh.positions.size();
  }
  return out;
}

std::string encodePly(const ExportModel& model) {
  Mesh all;
  for (const ExportNode& n : model.nodes) all.append(n.mesh);
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment written by pinna, millimetres\n";
  out += "element vertex " + std::to_string(all.positions.size()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  out += "element face " + std::to_string(all.faceSizes.size()) + "\n";
  out += "property list uchar int vertex_indices\nproperty int part\nend_header\n";
  for (const Vec3& p : all.positions)
    for (int k = 0; k < 3; ++k) put(out, static_cast<float>(p[k]));
  size_t at = 0;
  for (size_t f = 0; f < all.faceSizes.size(); ++f) {
    put(out, static_cast<uint8_t>(all.faceSizes[f]));
    for (int i = 0; i < all.faceSizes[f]; ++i) put(out, static_cast<int32_t>(all.faceVerts[at + i]));
    put(out, static_cast<int32_t>(all.facePart[f]));
    at += static_cast<size_t>(all.faceSizes[f]);
  }
  return out;
}

}  // namespace

std::string encodeModel(const ExportModel& in, Format format) {
  injectAllocFault("encode");
  // Every format stores floats (OBJ six decimals of a mm, finer than a float
  // here): weld what rounds together, so no written face repeats a vertex.
  ExportModel model;
  model.landmarks = in.landmarks;
  for (const ExportNode& n : in.nodes) model.nodes.push_back({n.name, weldedAsFloat(n.mesh)});
  switch (format) {
    case Format::Glb: return encodeGltf(model, true);
    case Format::Gltf: return encodeGltf(model, false);
    case Format::Stl: return encodeStl(model);
    case Format::Obj: return encodeObj(model);
    case Format::Ply: return encodePly(model);
  }
  return {};
}

bool writeFileAtomic(const std::string& path, const std::string& bytes, std::string& error) {
  namespace fs = std::filesystem;
  fs::path target(path);
  fs::path dir = target.parent_path();
  std::error_code ec;
  if (!dir.empty() && !fs::is_directory(dir, ec)) {
    error = "folder '" + dir.string() + "' does not exist";
    return false;
  }
  std::string tmp = (dir / ("." + target.filename().string() + ".tmp-" + std::to_string(getpid()))).string();
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = std::strerror(errno);
    return false;
  }
  size_t done = 0;
  // PINNA_FAULT=write:truncate: the disk fills up half way through.
  const size_t room = faultRequested("write", "truncate") ? bytes.size() / 2 : bytes.size();
  while (done < bytes.size()) {
    if (done >= room) {
      errno = ENOSPC;
      ::close(fd);
      ::unlink(tmp.c_str());
      error = std::strerror(errno);
      return false;
    }
    ssize_t w = ::write(fd, bytes.data() + done, room - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      error = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return false;
    }
    done += static_cast<size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    error = std::strerror(errno);
    ::unlink(tmp.c_str());
    return false;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    error = std::strerror(errno);
    ::unlink(tmp.c_str());
    return false;
  }
  return true;
}

}  // namespace pinna
