// An independent check that a written file holds a proper solid.
//
// It shares no code with the pipeline that built the mesh: it parses the
// .glb or binary .stl bytes itself (nlohmann-json for the glTF JSON chunk),
// welds vertices by exact position, and checks with its own predicates that
// the surface is closed, edge- and vertex-manifold, consistently oriented,
// outward (positive volume), of one piece, and free of self-intersections
// (every pair of triangles that share no vertex, and the far edges of pairs
// that share one, by exact-sign orientation tests in double precision on a
// uniform grid).
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numeric>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace pinna::test {

struct Soup {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<uint32_t, 3>> triangles;
};

struct SolidReport {
  bool parsed = false, closed = false, manifold = false, oriented = false, selfIntersecting = true;
  size_t components = 0, triangles = 0, vertices = 0;
  double volume = 0;  // in the file's units
  std::string problem;  // the first thing found wrong
  bool ok() const { return parsed && closed && manifold && oriented && !selfIntersecting && components == 1 && volume > 0; }
};

namespace detail {

inline uint32_t u32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

// Welds points that are bit-for-bit equal.
inline void addWelded(Soup& s, std::map<std::array<float, 3>, uint32_t>& ids, const std::array<float, 3> p[3]) {
  std::array<uint32_t, 3> t{};
  for (int k = 0; k < 3; ++k) {
    auto [it, fresh] = ids.emplace(p[k], static_cast<uint32_t>(s.points.size()));
    if (fresh) s.points.push_back({p[k][0], p[k][1], p[k][2]});
    t[static_cast<size_t>(k)] = it->second;
  }
  s.triangles.push_back(t);
}

inline double orient(const std::array<double, 3>& a, const std::array<double, 3>& b, const std::array<double, 3>& c,
                     const std::array<double, 3>& d) {
  double bx = b[0] - a[0], by = b[1] - a[1], bz = b[2] - a[2];
  double cx = c[0] - a[0], cy = c[1] - a[1], cz = c[2] - a[2];
  double dx = d[0] - a[0], dy = d[1] - a[1], dz = d[2] - a[2];
  return bx * (cy * dz - cz * dy) - by * (cx * dz - cz * dx) + bz * (cx * dy - cy * dx);
}

inline int sign(double v, double eps) { return v > eps ? 1 : v < -eps ? -1 : 0; }

// Whether segment pq passes strictly through the inside of triangle abc.
inline bool segmentCrosses(const std::array<double, 3>& p, const std::array<double, 3>& q, const std::array<double, 3>& a,
                           const std::array<double, 3>& b, const std::array<double, 3>& c, double eps) {
  int sp = sign(orient(a, b, c, p), eps), sq = sign(orient(a, b, c, q), eps);
  if (sp == 0 || sq == 0 || sp == sq) return false;
  int s1 = sign(orient(p, q, a, b), eps), s2 = sign(orient(p, q, b, c), eps), s3 = sign(orient(p, q, c, a), eps);
  return s1 != 0 && s1 == s2 && s2 == s3;
}

}  // namespace detail

/// Reads the triangles of every mesh primitive of a .glb file.
inline bool readGlbSoup(const std::string& bytes, Soup& out, std::string& why) {
  using detail::u32;
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0 || u32(bytes, 4) != 2 || u32(bytes, 8) != bytes.size()) {
    why = "not a glTF 2.0 binary file";
    return false;
  }
  uint32_t jsonLen = u32(bytes, 12);
  if (u32(bytes, 16) != 0x4E4F534Au || 20 + size_t(jsonLen) + 8 > bytes.size()) {
    why = "no JSON chunk";
    return false;
  }
  nlohmann::json j = nlohmann::json::parse(bytes.substr(20, jsonLen), nullptr, false);
  if (j.is_discarded()) {
    why = "bad JSON";
    return false;
  }
  size_t binAt = 20 + jsonLen;
  uint32_t binLen = u32(bytes, binAt);
  if (u32(bytes, binAt + 4) != 0x004E4942u || binAt + 8 + binLen > bytes.size()) {
    why = "no BIN chunk";
    return false;
  }
  std::string bin = bytes.substr(binAt + 8, binLen);
  auto view = [&](int accessor, size_t& offset, size_t& stride, size_t& count, int& type) {
    const auto& a = j["accessors"][static_cast<size_t>(accessor)];
    const auto& v = j["bufferViews"][a["bufferView"].get<size_t>()];
    offset = v.value("byteOffset", size_t(0)) + a.value("byteOffset", size_t(0));
    stride = v.value("byteStride", size_t(0));
    count = a["count"].get<size_t>();
    type = a["componentType"].get<int>();
  };
  std::map<std::array<float, 3>, uint32_t> ids;
  for (const auto& mesh : j["meshes"]) {
    for (const auto& prim : mesh["primitives"]) {
      if (prim.value("mode", 4) != 4) {
        why = "a primitive is not triangles";
        return false;
      }
      size_t po, ps, pc, io, is, ic;
      int pt, it;
      view(prim["attributes"]["POSITION"].get<int>(), po, ps, pc, pt);
      view(prim["indices"].get<int>(), io, is, ic, it);
      if (pt != 5126 || (it != 5125 && it != 5123) || ic % 3) {
        why = "unexpected accessor types";
        return false;
      }
      ps = ps ? ps : 12;
      size_t isz = it == 5125 ? 4 : 2;
      if (po + ps * (pc ? pc - 1 : 0) + 12 > bin.size() || io + isz * ic > bin.size()) {
        why = "an accessor runs past the buffer";
        return false;
      }
      for (size_t t = 0; t < ic; t += 3) {
        std::array<float, 3> p[3];
        for (size_t k = 0; k < 3; ++k) {
          uint32_t idx = 0;
          std::memcpy(&idx, bin.data() + io + isz * (t + k), isz);
          if (idx >= pc) {
            why = "an index is out of range";
            return false;
          }
          std::memcpy(p[k].data(), bin.data() + po + ps * idx, 12);
        }
        detail::addWelded(out, ids, p);
      }
    }
  }
  return true;
}

/// Reads a binary STL file.
inline bool readStlSoup(const std::string& bytes, Soup& out, std::string& why) {
  if (bytes.size() < 84 || bytes.size() != 84 + 50 * size_t(detail::u32(bytes, 80))) {
    why = "not a binary STL file of the size its header gives";
    return false;
  }
  std::map<std::array<float, 3>, uint32_t> ids;
  for (size_t t = 0, n = detail::u32(bytes, 80); t < n; ++t) {
    std::array<float, 3> p[3];
    for (size_t k = 0; k < 3; ++k) std::memcpy(p[k].data(), bytes.data() + 84 + 50 * t + 12 + 12 * k, 12);
    detail::addWelded(out, ids, p);
  }
  return true;
}

inline SolidReport checkSoup(const Soup& s) {
  SolidReport r;
  r.parsed = true;
  r.triangles = s.triangles.size();
  r.vertices = s.points.size();
  if (s.triangles.empty()) {
    r.problem = "no triangles";
    return r;
  }
  // Half-edges: each directed edge once, its reverse once.
  std::map<std::pair<uint32_t, uint32_t>, std::vector<size_t>> half;
  for (size_t f = 0; f < s.triangles.size(); ++f) {
    const auto& t = s.triangles[f];
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) {
      r.problem = "a triangle repeats a vertex";
      return r;
    }
    for (int k = 0; k < 3; ++k) half[{t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]}].push_back(f);
  }
  r.closed = r.manifold = r.oriented = true;
  for (const auto& [e, faces] : half) {
    auto rev = half.find({e.second, e.first});
    if (faces.size() > 1) r.oriented = false;  // the same direction twice: flipped or non-manifold
    if (rev == half.end()) r.closed = false;
    else if (rev->second.size() + faces.size() != 2) r.manifold = false;
  }
  if (!r.closed) r.problem = "an edge has only one face";
  else if (!r.oriented) r.problem = "two faces run the same way along an edge";
  else if (!r.manifold) r.problem = "an edge has more than two faces";
  // Vertex manifoldness: the faces around each vertex form one fan.
  if (r.closed && r.oriented && r.manifold) {
    std::vector<std::vector<size_t>> around(s.points.size());
    for (size_t f = 0; f < s.triangles.size(); ++f)
      for (uint32_t v : s.triangles[f]) around[v].push_back(f);
    for (uint32_t v = 0; v < s.points.size() && r.manifold; ++v) {
      if (around[v].empty()) continue;
      // Walk from one face to the next across the edge leaving v.
      size_t f = around[v][0], steps = 0;
      do {
        const auto& t = s.triangles[f];
        size_t k = t[0] == v ? 0 : t[1] == v ? 1 : 2;
        uint32_t prev = t[(k + 2) % 3];  // edge prev -> v; the next face has v -> prev
        f = half[{v, prev}][0];
        ++steps;
      } while (f != around[v][0] && steps <= around[v].size());
      if (steps != around[v].size()) {
        r.manifold = false;
        r.problem = "the faces around a vertex do not form one fan";
      }
    }
  }
  // Components over shared edges.
  std::vector<size_t> parent(s.triangles.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& [e, faces] : half) {
    auto rev = half.find({e.second, e.first});
    if (rev != half.end()) parent[find(faces[0])] = find(rev->second[0]);
  }
  for (size_t f = 0; f < parent.size(); ++f) r.components += find(f) == f;
  // Volume by the divergence theorem.
  for (const auto& t : s.triangles) {
    const auto &a = s.points[t[0]], &b = s.points[t[1]], &c = s.points[t[2]];
    r.volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                 a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0;
  }
  // Self-intersection on a uniform grid of about one triangle per cell.
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const auto& p : s.points)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
  double diag = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                          (hi[2] - lo[2]) * (hi[2] - lo[2]));
  double meanEdge = 0;
  for (const auto& t : s.triangles) {
    const auto &a = s.points[t[0]], &b = s.points[t[1]];
    meanEdge += std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
  }
  meanEdge /= static_cast<double>(s.triangles.size());
  const double cell = std::max(2 * meanEdge, diag * 1e-4);
  const double eps = 1e-12 * diag * diag * diag;  // on volumes of diag^3
  std::unordered_map<uint64_t, std::vector<uint32_t>> grid;
  auto cellOf = [&](double v, int k) { return static_cast<int64_t>(std::floor((v - lo[k]) / cell)); };
  auto key = [](int64_t x, int64_t y, int64_t z) {
    return (static_cast<uint64_t>(x) << 42) ^ (static_cast<uint64_t>(y) << 21) ^ static_cast<uint64_t>(z);
  };
  for (uint32_t f = 0; f < s.triangles.size(); ++f) {
    std::array<int64_t, 3> a{}, b{};
    for (int k = 0; k < 3; ++k) {
      double mn = 1e300, mx = -1e300;
      for (uint32_t v : s.triangles[f]) mn = std::min(mn, s.points[v][k]), mx = std::max(mx, s.points[v][k]);
      a[k] = cellOf(mn, k);
      b[k] = cellOf(mx, k);
    }
    for (int64_t x = a[0]; x <= b[0]; ++x)
      for (int64_t y = a[1]; y <= b[1]; ++y)
        for (int64_t z = a[2]; z <= b[2]; ++z) grid[key(x, y, z)].push_back(f);
  }
  r.selfIntersecting = false;
  std::unordered_set<uint64_t> tested;  // pairs seen in an earlier cell
  for (const auto& [k, faces] : grid) {
    for (size_t i = 0; i < faces.size() && !r.selfIntersecting; ++i) {
      for (size_t j = i + 1; j < faces.size(); ++j) {
        uint32_t f = faces[i], g = faces[j];
        const auto &A = s.triangles[f], &B = s.triangles[g];
        int shared = 0;
        for (uint32_t u : A)
          for (uint32_t w : B) shared += u == w;
        if (shared >= 2) continue;  // neighbours across an edge
        if (!tested.insert((static_cast<uint64_t>(std::min(f, g)) << 32) | std::max(f, g)).second) continue;
        const auto& P = s.points;
        bool hit = false;
        for (int e = 0; e < 3 && !hit; ++e) {
          uint32_t p = A[static_cast<size_t>(e)], q = A[static_cast<size_t>((e + 1) % 3)];
          if (shared == 1 && (std::count(B.begin(), B.end(), p) || std::count(B.begin(), B.end(), q))) continue;
          hit = detail::segmentCrosses(P[p], P[q], P[B[0]], P[B[1]], P[B[2]], eps);
        }
        for (int e = 0; e < 3 && !hit; ++e) {
          uint32_t p = B[static_cast<size_t>(e)], q = B[static_cast<size_t>((e + 1) % 3)];
          if (shared == 1 && (std::count(A.begin(), A.end(), p) || std::count(A.begin(), A.end(), q))) continue;
          hit = detail::segmentCrosses(P[p], P[q], P[A[0]], P[A[1]], P[A[2]], eps);
        }
        if (hit) {
          r.selfIntersecting = true;
          if (r.problem.empty()) r.problem = "two triangles cross";
          break;
        }
      }
    }
  }
  if (r.problem.empty() && r.components != 1) r.problem = std::to_string(r.components) + " pieces";
  if (r.problem.empty() && r.volume <= 0) r.problem = "the faces point inward";
  return r;
}

}  // namespace pinna::test
