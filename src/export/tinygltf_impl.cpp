// glTF reading and writing: the only file that sees tinygltf.
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "pinna/export.hpp"
#include "pinna/fault.hpp"

namespace pinna {

Vec3 toGltf(const Vec3& p) { return Vec3(p.x, p.z, -p.y) * 0.001; }
Vec3 fromGltf(const Vec3& p) { return Vec3(p.x, -p.z, p.y) * 1000.0; }

namespace {

template <typename T>
size_t appendBytes(std::vector<unsigned char>& buf, const std::vector<T>& v) {
  while (buf.size() % 4) buf.push_back(0);  // 4-byte alignment for every view
  size_t at = buf.size();
  buf.resize(at + v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(buf.data() + at, v.data(), v.size() * sizeof(T));
  return at;
}

}  // namespace

std::string encodeGltf(const ExportModel& model, bool binary) {
  tinygltf::Model gm;
  gm.asset.version = "2.0";
  gm.asset.generator = std::string("pinna ") + PINNA_VERSION;
  gm.defaultScene = 0;
  tinygltf::Material skin;
  skin.name = "skin";
  skin.pbrMetallicRoughness.baseColorFactor = {0.80, 0.57, 0.47, 1.0};
  skin.pbrMetallicRoughness.metallicFactor = 0.0;
  skin.pbrMetallicRoughness.roughnessFactor = 0.6;
  skin.doubleSided = false;
  gm.materials.push_back(skin);
  tinygltf::Buffer buffer;
  tinygltf::Scene scene;
  scene.name = "pinna";
  for (const ExportNode& node : model.nodes) {
    bool allTriangles = std::all_of(node.mesh.faceSizes.begin(), node.mesh.faceSizes.end(), [](int32_t n) { return n == 3; });
    Mesh split;
    if (!allTriangles) split = triangulated(node.mesh);
    const Mesh& tri = allTriangles ? node.mesh : split;
    std::vector<Vec3> normals = cornerNormals(tri, 50.0 * 3.14159265358979 / 180.0);
    // One glTF vertex per (position, normal) pair, in first-use order. Most
    // positions have one normal; `more` holds the others (at crease corners).
    std::vector<float> pos, nrm;
    std::vector<uint32_t> idx;
    idx.reserve(tri.faceVerts.size());
    const uint32_t none = UINT32_MAX;
    std::vector<uint32_t> first(tri.positions.size(), none);
    std::vector<std::vector<uint32_t>> more;
    std::vector<uint32_t> moreOf(tri.positions.size(), none);
    float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
    auto sameNormal = [&](uint32_t id, const std::array<float, 3>& nk) {
      return nrm[3 * id] == nk[0] && nrm[3 * id + 1] == nk[1] && nrm[3 * id + 2] == nk[2];
    };
    for (size_t c = 0; c < tri.faceVerts.size(); ++c) {
      const auto v = static_cast<size_t>(tri.faceVerts[c]);
      Vec3 gn = glm::normalize(Vec3(normals[c].x, normals[c].z, -normals[c].y));
      std::array<float, 3> nk = {float(gn.x), float(gn.y), float(gn.z)};
      uint32_t found = none;
      if (first[v] != none && sameNormal(first[v], nk)) found = first[v];
      if (found == none && moreOf[v] != none)
        for (uint32_t id : more[moreOf[v]])
          if (sameNormal(id, nk)) found = id;
      if (found == none) {
        found = static_cast<uint32_t>(pos.size() / 3);
        Vec3 g = toGltf(tri.positions[v]);
        for (int k = 0; k < 3; ++k) {
          float f = float(g[k]);
          pos.push_back(f);
          lo[k] = std::min(lo[k], f);
          hi[k] = std::max(hi[k], f);
          nrm.push_back(nk[static_cast<size_t>(k)]);
        }
        if (first[v] == none) {
          first[v] = found;
        } else {
          if (moreOf[v] == none) {
            moreOf[v] = static_cast<uint32_t>(more.size());
            more.emplace_back();
          }
          more[moreOf[v]].push_back(found);
        }
      }
      idx.push_back(found);
    }
    if (idx.empty()) continue;
    auto addView = [&](size_t offset, size_t length, int target) {
      tinygltf::BufferView v;
      v.buffer = 0;
      v.byteOffset = offset;
      v.byteLength = length;
      v.target = target;
      gm.bufferViews.push_back(v);
      return static_cast<int>(gm.bufferViews.size()) - 1;
    };
    auto addAccessor = [&](int view, int compType, size_t count, int type) {
      tinygltf::Accessor a;
      a.bufferView = view;
      a.componentType = compType;
      a.count = count;
      a.type = type;
      gm.accessors.push_back(a);
      return static_cast<int>(gm.accessors.size()) - 1;
    };
    size_t pOff = appendBytes(buffer.data, pos);
    int pAcc = addAccessor(addView(pOff, pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                           TINYGLTF_COMPONENT_TYPE_FLOAT, pos.size() / 3, TINYGLTF_TYPE_VEC3);
    gm.accessors[pAcc].minValues = {lo[0], lo[1], lo[2]};
    gm.accessors[pAcc].maxValues = {hi[0], hi[1], hi[2]};
    size_t nOff = appendBytes(buffer.data, nrm);
    int nAcc = addAccessor(addView(nOff, nrm.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                           TINYGLTF_COMPONENT_TYPE_FLOAT, nrm.size() / 3, TINYGLTF_TYPE_VEC3);
    size_t iOff = appendBytes(buffer.data, idx);
    int iAcc = addAccessor(addView(iOff, idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                           TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, idx.size(), TINYGLTF_TYPE_SCALAR);
    tinygltf::Primitive prim;
    prim.attributes["POSITION"] = pAcc;
    prim.attributes["NORMAL"] = nAcc;
    prim.indices = iAcc;
    prim.material = 0;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = node.name;
    mesh.primitives.push_back(prim);
    gm.meshes.push_back(mesh);
    tinygltf::Node n;
    n.name = node.name;
    n.mesh = static_cast<int>(gm.meshes.size()) - 1;
    gm.nodes.push_back(n);
    scene.nodes.push_back(static_cast<int>(gm.nodes.size()) - 1);
  }
  while (buffer.data.size() % 4) buffer.data.push_back(0);
  if (!buffer.data.empty()) gm.buffers.push_back(std::move(buffer));
  if (!model.landmarks.empty()) {
    tinygltf::Value::Object points;
    for (const auto& [name, p] : model.landmarks) {
      Vec3 g = toGltf(p);
      points[name] = tinygltf::Value(tinygltf::Value::Array{tinygltf::Value(g.x), tinygltf::Value(g.y), tinygltf::Value(g.z)});
    }
    tinygltf::Value::Object extras;
    extras["pinna_landmarks"] = tinygltf::Value(points);
    scene.extras = tinygltf::Value(extras);
  }
  gm.scenes.push_back(scene);
  tinygltf::TinyGLTF writer;
  std::ostringstream os;
  if (faultRequested("encode", "gltf")) os.setstate(std::ios::badbit);  // as if the stream failed
  bool ok = writer.WriteGltfSceneToStream(&gm, os, !binary, binary);
  if (!ok || !os) throw std::runtime_error("tinygltf could not write the glTF");
  return os.str();
}

bool readGltf(const std::string& path, Mesh& out, std::string& error, std::map<std::string, Vec3>* landmarks) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model gm;
  std::string warn;
  bool binary = path.size() >= 4 && path.compare(path.size() - 4, 4, ".glb") == 0;
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromFile(&gm, &error, &warn, path) : loader.LoadASCIIFromFile(&gm, &error, &warn, path);
  } catch (const std::exception& e) {  // a hostile file must not take the process down
    error = std::string("tinygltf failed to read it: ") + e.what();
    return false;
  }
  if (!ok) {
    if (error.empty()) error = "not a readable glTF file";
    return false;
  }
  auto readAccessor = [&](int index, int wantComps, std::vector<double>& vals) {
    if (index < 0 || index >= static_cast<int>(gm.accessors.size())) return false;
    const tinygltf::Accessor& a = gm.accessors[index];
    if (a.bufferView < 0 || a.bufferView >= static_cast<int>(gm.bufferViews.size())) return false;
    const tinygltf::BufferView& v = gm.bufferViews[a.bufferView];
    if (v.buffer < 0 || v.buffer >= static_cast<int>(gm.buffers.size())) return false;
    const std::vector<unsigned char>& data = gm.buffers[v.buffer].data;
    int comps = tinygltf::GetNumComponentsInType(a.type);
    int size = tinygltf::GetComponentSizeInBytes(a.componentType);
    if (comps != wantComps || size <= 0) return false;
    size_t stride = v.byteStride ? v.byteStride : static_cast<size_t>(comps * size);
    size_t base = v.byteOffset + a.byteOffset;
    if (a.count && base + stride * (a.count - 1) + static_cast<size_t>(comps * size) > data.size()) return false;
    vals.clear();
    for (size_t i = 0; i < a.count; ++i)
      for (int c = 0; c < comps; ++c) {
        const unsigned char* p = data.data() + base + i * stride + static_cast<size_t>(c * size);
        double x = 0;
        switch (a.componentType) {
          case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); x = f; break; }
          case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t u; std::memcpy(&u, p, 4); x = u; break; }
          case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t u; std::memcpy(&u, p, 2); x = u; break; }
          case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: x = *p; break;
          default: return false;
        }
        vals.push_back(x);
      }
    return true;
  };
  out = Mesh{};
  for (const tinygltf::Mesh& mesh : gm.meshes) {
    for (const tinygltf::Primitive& prim : mesh.primitives) {
      if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;
      auto it = prim.attributes.find("POSITION");
      if (it == prim.attributes.end()) continue;
      std::vector<double> p, idx;
      if (!readAccessor(it->second, 3, p)) {
        error = "mesh '" + mesh.name + "' has an unreadable POSITION accessor";
        return false;
      }
      if (prim.indices >= 0) {
        if (!readAccessor(prim.indices, 1, idx)) {
          error = "mesh '" + mesh.name + "' has unreadable indices";
          return false;
        }
      } else {
        for (size_t i = 0; i < p.size() / 3; ++i) idx.push_back(double(i));
      }
      int32_t base = static_cast<int32_t>(out.positions.size());
      for (size_t i = 0; i + 2 < p.size(); i += 3) out.positions.push_back(fromGltf(Vec3(p[i], p[i + 1], p[i + 2])));
      PartId part = static_cast<PartId>(out.partNames.size());
      out.partNames.push_back(mesh.name);
      size_t nv = p.size() / 3;
      for (size_t i = 0; i + 2 < idx.size(); i += 3) {
        if (idx[i] >= nv || idx[i + 1] >= nv || idx[i + 2] >= nv) {
          error = "mesh '" + mesh.name + "' has an index out of range";
          return false;
        }
        out.faceSizes.push_back(3);
        for (int k = 0; k < 3; ++k) out.faceVerts.push_back(base + static_cast<int32_t>(idx[i + k]));
        out.facePart.push_back(part);
      }
    }
  }
  if (out.faceSizes.empty()) {
    error = "the file holds no triangles";
    return false;
  }
  if (landmarks && !gm.scenes.empty() && gm.scenes[0].extras.IsObject() && gm.scenes[0].extras.Has("pinna_landmarks")) {
    const tinygltf::Value& points = gm.scenes[0].extras.Get("pinna_landmarks");
    if (points.IsObject())
      for (const std::string& name : points.Keys()) {
        const tinygltf::Value& v = points.Get(name);
        if (!v.IsArray() || v.ArrayLen() != 3 || !v.Get(0).IsNumber() || !v.Get(1).IsNumber() || !v.Get(2).IsNumber())
          continue;
        (*landmarks)[name] = fromGltf(Vec3(v.Get(0).GetNumberAsDouble(), v.Get(1).GetNumberAsDouble(),
                                           v.Get(2).GetNumberAsDouble()));
      }
  }
  return true;
}

}  // namespace pinna
