// Subdivision through OpenSubdiv Far: the only file that sees OpenSubdiv.
#include "pinna/smooth.hpp"

#include <opensubdiv/far/error.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <memory>
#include <mutex>
#include <set>
#include <vector>

#include "pinna/fault.hpp"

namespace pinna {

namespace {

namespace Far = OpenSubdiv::Far;
namespace Sdc = OpenSubdiv::Sdc;

// PrimvarRefiner's view of an array of Vec3: element i clears, and adds
// weighted elements of another such array into, the i-th Vec3. Every level,
// the limit and its tangents are Vec3 arrays, so the limit goes straight
// into the output mesh.
struct Vec3Array {
  struct Ref {
    Vec3& v;
    void Clear(void* = nullptr) { v = Vec3(0.0); }
    void AddWithWeight(const Ref& p, double w) {
      v.x += w * p.v.x;
      v.y += w * p.v.y;
      v.z += w * p.v.z;
    }
  };
  Vec3* data;
  Ref operator[](int i) const { return Ref{data[i]}; }
};

thread_local std::string* osdError = nullptr;
void onError(Far::ErrorType, const char* message) {
  if (osdError && osdError->empty()) *osdError = message;
}

}  // namespace

bool smoothMesh(const Mesh& in, const SmoothOptions& opts, Mesh& out, std::string& error) {
  if (in.faceSizes.empty()) {
    error = "nothing to smooth";
    return false;
  }
  bool allTriangles = true;
  for (int32_t n : in.faceSizes) allTriangles = allTriangles && n == 3;
  Far::TopologyDescriptor desc;
  desc.numVertices = static_cast<int>(in.positions.size());
  desc.numFaces = static_cast<int>(in.faceSizes.size());
  desc.numVertsPerFace = in.faceSizes.data();
  desc.vertIndicesPerFace = in.faceVerts.data();
  // The creases the script asked for, as OpenSubdiv edge sharpness.
  std::vector<float> sharpness;
  std::set<std::pair<int32_t, int32_t>> creased = creaseEdges(in, &sharpness);
  std::vector<int> creasePairs;
  for (const auto& [a, b] : creased) creasePairs.insert(creasePairs.end(), {a, b});
  desc.numCreases = static_cast<int>(creased.size());
  desc.creaseVertexIndexPairs = creasePairs.empty() ? nullptr : creasePairs.data();
  desc.creaseWeights = sharpness.empty() ? nullptr : sharpness.data();
  Sdc::Options sdc;
  sdc.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
  Sdc::SchemeType scheme = allTriangles ? Sdc::SCHEME_LOOP : Sdc::SCHEME_CATMARK;
  error.clear();
  osdError = &error;
  static std::once_flag once;  // the callback is global; several threads may smooth at once
  std::call_once(once, [] { Far::SetErrorCallback(onError); });
  std::unique_ptr<Far::TopologyRefiner> refiner(Far::TopologyRefinerFactory<Far::TopologyDescriptor>::Create(
      desc, Far::TopologyRefinerFactory<Far::TopologyDescriptor>::Options(scheme, sdc)));
  if (faultRequested("smooth", "osd")) Far::Error(Far::FAR_RUNTIME_ERROR, "a fault injected by PINNA_FAULT");
  if (!refiner || !error.empty()) {
    osdError = nullptr;
    if (error.empty()) error = "OpenSubdiv could not build the mesh's topology";
    return false;
  }
  Far::TopologyRefiner::UniformOptions uniform(opts.level);
  uniform.fullTopologyInLastLevel = true;
  refiner->RefineUniform(uniform);
  osdError = nullptr;
  if (!error.empty()) return false;  // OpenSubdiv reported an error while refining

  // Interpolate level by level, then move the last level to the limit: the
  // positions and first tangents straight into the output (the tangents
  // crossed with the second below), so no copy of the last level is alive
  // beside the refiner but the ones the output keeps.
  std::vector<Vec3> cur = in.positions;
  Far::PrimvarRefinerReal<double> primvar(*refiner);
  for (int l = 1; l <= opts.level; ++l) {
    std::vector<Vec3> next(static_cast<size_t>(refiner->GetLevel(l).GetNumVertices()));
    Vec3Array dst{next.data()};
    primvar.Interpolate(l, Vec3Array{cur.data()}, dst);
    cur.swap(next);
  }
  out = Mesh{};
  out.partNames = in.partNames;
  out.positions.resize(cur.size());
  out.normals.resize(cur.size());
  {
    std::vector<Vec3> dv(cur.size());
    Vec3Array pos{out.positions.data()}, du{out.normals.data()}, tan2{dv.data()};
    primvar.Limit(Vec3Array{cur.data()}, pos, du, tan2);
    std::vector<Vec3>().swap(cur);
    for (size_t i = 0; i < dv.size(); ++i) {
      Vec3 n = glm::cross(out.normals[i], dv[i]);
      double len = glm::length(n);
      out.normals[i] = len > 0 ? n / len : Vec3(0, 0, 1);
    }
  }

  const Far::TopologyLevel& last = refiner->GetLevel(opts.level);
  // The refined creases, still sharp where their sharpness outlasted the levels.
  for (int e = 0; e < last.GetNumEdges(); ++e) {
    float sh = last.GetEdgeSharpness(e);
    if (sh <= 0) continue;
    Far::ConstIndexArray ev = last.GetEdgeVertices(e);
    out.creases.push_back({out.positions[static_cast<size_t>(ev[0])], out.positions[static_cast<size_t>(ev[1])], sh});
  }
  out.faceSizes.reserve(static_cast<size_t>(last.GetNumFaces()));
  out.facePart.reserve(static_cast<size_t>(last.GetNumFaces()));
  out.faceVerts.reserve(static_cast<size_t>(last.GetNumFaceVertices()));
  for (int f = 0; f < last.GetNumFaces(); ++f) {
    Far::ConstIndexArray fv = last.GetFaceVertices(f);
    out.faceSizes.push_back(fv.size());
    for (int k = 0; k < fv.size(); ++k) out.faceVerts.push_back(fv[k]);
    // Walk the parents back to the input face to find the part.
    int parent = f;
    for (int l = opts.level; l > 0; --l) parent = refiner->GetLevel(l).GetFaceParentFace(parent);
    out.facePart.push_back(in.facePart.empty() ? 0 : in.facePart[static_cast<size_t>(parent)]);
  }
  return true;
}

}  // namespace pinna
