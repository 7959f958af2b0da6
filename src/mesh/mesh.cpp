#include "pinna/mesh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <functional>
#include <numeric>
#include <set>
#include <unordered_map>
#include <cstring>

namespace pinna {

void Mesh::append(const Mesh& o) {
  int32_t vbase = static_cast<int32_t>(positions.size());
  PartId pbase = static_cast<PartId>(partNames.size());
  positions.insert(positions.end(), o.positions.begin(), o.positions.end());
  faceSizes.insert(faceSizes.end(), o.faceSizes.begin(), o.faceSizes.end());
  for (int32_t v : o.faceVerts) faceVerts.push_back(v + vbase);
  for (PartId p : o.facePart) facePart.push_back(p + pbase);
  partNames.insert(partNames.end(), o.partNames.begin(), o.partNames.end());
  creases.insert(creases.end(), o.creases.begin(), o.creases.end());
  bool bothNormals = normals.size() + o.normals.size() == positions.size();
  if (bothNormals) normals.insert(normals.end(), o.normals.begin(), o.normals.end());
  else normals.clear();
}

Mesh triangulated(const Mesh& m) {
  Mesh t;
  t.positions = m.positions;
  t.partNames = m.partNames;
  t.normals = m.normals;
  t.creases = m.creases;
  size_t at = 0;
  for (size_t f = 0; f < m.faceSizes.size(); ++f) {
    int n = m.faceSizes[f];
    const int32_t* v = &m.faceVerts[at];
    auto tri = [&](int32_t a, int32_t b, int32_t c) {
      t.faceSizes.push_back(3);
      t.faceVerts.insert(t.faceVerts.end(), {a, b, c});
      t.facePart.push_back(m.facePart.empty() ? 0 : m.facePart[f]);
    };
    if (n == 4) {
      double d02 = glm::length(m.positions[v[0]] - m.positions[v[2]]);
      double d13 = glm::length(m.positions[v[1]] - m.positions[v[3]]);
      if (d02 <= d13) {
        tri(v[0], v[1], v[2]);
        tri(v[0], v[2], v[3]);
      } else {
        tri(v[0], v[1], v[3]);
        tri(v[1], v[2], v[3]);
      }
    } else {
      for (int i = 1; i + 1 < n; ++i) tri(v[0], v[i], v[i + 1]);
    }
    at += static_cast<size_t>(n);
  }
  return t;
}

void canonicalOrder(Mesh& m) {
  const size_t nv = m.positions.size();
  std::vector<int32_t> order(nv);
  std::iota(order.begin(), order.end(), 0);
  auto lexLess = [&](int32_t a, int32_t b) {
    const Vec3 &p = m.positions[a], &q = m.positions[b];
    if (p.x != q.x) return p.x < q.x;
    if (p.y != q.y) return p.y < q.y;
    return p.z < q.z;
  };
  std::stable_sort(order.begin(), order.end(), lexLess);
  std::vector<int32_t> newIndex(nv);
  for (size_t i = 0; i < nv; ++i) newIndex[order[i]] = static_cast<int32_t>(i);
  std::vector<Vec3> pos(nv), nrm;
  for (size_t i = 0; i < nv; ++i) pos[i] = m.positions[order[i]];
  if (m.normals.size() == nv) {
    nrm.resize(nv);
    for (size_t i = 0; i < nv; ++i) nrm[i] = m.normals[order[i]];
  }
  struct Face {
    std::vector<int32_t> v;
    PartId part;
  };
  std::vector<Face> faces;
  faces.reserve(m.faceSizes.size());
  size_t at = 0;
  for (size_t f = 0; f < m.faceSizes.size(); ++f) {
    Face face{{}, m.facePart.empty() ? 0 : m.facePart[f]};
    for (int i = 0; i < m.faceSizes[f]; ++i) face.v.push_back(newIndex[m.faceVerts[at + i]]);
    std::rotate(face.v.begin(), std::min_element(face.v.begin(), face.v.end()), face.v.end());
    faces.push_back(std::move(face));
    at += static_cast<size_t>(m.faceSizes[f]);
  }
  std::stable_sort(faces.begin(), faces.end(), [](const Face& a, const Face& b) {
    return a.v != b.v ? a.v < b.v : a.part < b.part;
  });
  m.positions = std::move(pos);
  m.normals = std::move(nrm);
  m.faceSizes.clear();
  m.faceVerts.clear();
  m.facePart.clear();
  for (const Face& f : faces) {
    m.faceSizes.push_back(static_cast<int32_t>(f.v.size()));
    m.faceVerts.insert(m.faceVerts.end(), f.v.begin(), f.v.end());
    m.facePart.push_back(f.part);
  }
}

Mesh weldedAsFloat(const Mesh& m) {
  // Hashing the floats' bits keeps this linear: it runs on every file written.
  struct Key {
    std::array<float, 3> p;
    bool operator==(const Key& o) const { return p == o.p; }
  };
  struct Hash {
    size_t operator()(const Key& k) const {
      uint32_t b[3];
      std::memcpy(b, k.p.data(), sizeof b);
      return (size_t(b[0]) * 73856093u) ^ (size_t(b[1]) * 19349663u) ^ (size_t(b[2]) * 83492791u);
    }
  };
  Mesh r;
  r.partNames = m.partNames;
  std::unordered_map<Key, int32_t, Hash> ids;
  ids.reserve(m.positions.size());
  std::vector<int32_t> remap(m.positions.size());
  const bool normals = m.normals.size() == m.positions.size();
  r.positions.reserve(m.positions.size());
  for (size_t i = 0; i < m.positions.size(); ++i) {
    Key k{{float(m.positions[i].x), float(m.positions[i].y), float(m.positions[i].z)}};
    auto [it, fresh] = ids.emplace(k, static_cast<int32_t>(r.positions.size()));
    if (fresh) {
      r.positions.emplace_back(k.p[0], k.p[1], k.p[2]);
      if (normals) r.normals.push_back(m.normals[i]);
    }
    remap[i] = it->second;
  }
  if (r.positions.size() == m.positions.size()) {  // nothing merged: only round
    Mesh same = m;
    same.positions = std::move(r.positions);
    same.creases.clear();
    return same;
  }
  r.faceSizes.reserve(m.faceSizes.size());
  r.faceVerts.reserve(m.faceVerts.size());
  size_t at = 0;
  for (size_t f = 0; f < m.faceSizes.size(); ++f) {
    const auto n = static_cast<size_t>(m.faceSizes[f]);
    size_t start = r.faceVerts.size();
    bool collapsed = false;
    for (size_t k = 0; k < n && !collapsed; ++k) {
      int32_t id = remap[static_cast<size_t>(m.faceVerts[at + k])];
      collapsed = std::find(r.faceVerts.begin() + static_cast<long>(start), r.faceVerts.end(), id) != r.faceVerts.end();
      r.faceVerts.push_back(id);
    }
    at += n;
    if (collapsed) {
      r.faceVerts.resize(start);
      continue;
    }
    r.faceSizes.push_back(static_cast<int32_t>(n));
    r.facePart.push_back(m.facePart.empty() ? 0 : m.facePart[f]);
  }
  return r;
}

Mesh transformed(const Mesh& m, const Mat4& t) {
  Mesh r = m;
  for (Vec3& p : r.positions) p = Vec3(t * glm::dvec4(p, 1.0));
  for (Crease& c : r.creases) {
    c.a = Vec3(t * glm::dvec4(c.a, 1.0));
    c.b = Vec3(t * glm::dvec4(c.b, 1.0));
  }
  glm::dmat3 nm = glm::transpose(glm::inverse(glm::dmat3(t)));
  for (Vec3& n : r.normals) n = glm::normalize(nm * n);
  if (glm::determinant(glm::dmat3(t)) < 0) {
    size_t at = 0;
    for (int32_t n : r.faceSizes) {
      std::reverse(r.faceVerts.begin() + static_cast<long>(at), r.faceVerts.begin() + static_cast<long>(at + n));
      at += static_cast<size_t>(n);
    }
  }
  return r;
}

namespace {

// Newell's method: twice the area vector of a planar or near-planar polygon.
Vec3 faceAreaVector(const Mesh& m, size_t at, int n) {
  Vec3 s(0);
  for (int i = 0; i < n; ++i) {
    const Vec3& a = m.positions[m.faceVerts[at + i]];
    const Vec3& b = m.positions[m.faceVerts[at + (i + 1) % n]];
    s += glm::cross(a, b);
  }
  return 0.5 * s;
}

}  // namespace

std::vector<Vec3> cornerNormals(const Mesh& m, double creaseAngle) {
  if (m.normals.size() == m.positions.size()) {  // the limit surface's own normals
    std::vector<Vec3> out(m.faceVerts.size());
    for (size_t c = 0; c < m.faceVerts.size(); ++c) out[c] = m.normals[static_cast<size_t>(m.faceVerts[c])];
    return out;
  }
  size_t nf = m.faceSizes.size();
  std::vector<Vec3> faceN(nf);
  std::vector<size_t> start(nf);
  std::vector<std::vector<size_t>> vertFaces(m.positions.size());
  size_t at = 0;
  for (size_t f = 0; f < nf; ++f) {
    start[f] = at;
    faceN[f] = faceAreaVector(m, at, m.faceSizes[f]);
    for (int i = 0; i < m.faceSizes[f]; ++i) vertFaces[m.faceVerts[at + i]].push_back(f);
    at += static_cast<size_t>(m.faceSizes[f]);
  }
  double cosLimit = std::cos(creaseAngle);
  std::vector<Vec3> out(m.faceVerts.size());
  for (size_t f = 0; f < nf; ++f) {
    Vec3 own = faceN[f];
    double ol = glm::length(own);
    for (int i = 0; i < m.faceSizes[f]; ++i) {
      int32_t v = m.faceVerts[start[f] + i];
      Vec3 sum(0);
      for (size_t g : vertFaces[v]) {
        double gl = glm::length(faceN[g]);
        if (g == f || (ol > 0 && gl > 0 && glm::dot(own, faceN[g]) >= cosLimit * ol * gl)) sum += faceN[g];
      }
      double l = glm::length(sum);
      out[start[f] + i] = l > 0 ? sum / l : (ol > 0 ? own / ol : Vec3(0, 0, 1));
    }
  }
  return out;
}

MeshStats meshStats(const Mesh& m) {
  MeshStats s;
  s.vertices = m.positions.size();
  s.faces = m.faceSizes.size();
  if (!m.positions.empty()) {
    s.min = s.max = m.positions[0];
    for (const Vec3& p : m.positions) s.min = glm::min(s.min, p), s.max = glm::max(s.max, p);
  }
  // Directed edges: (a, b) -> count. An edge of a closed, oriented manifold
  // appears once each way.
  std::map<std::pair<int32_t, int32_t>, int> directed;
  std::vector<int32_t> parent(m.positions.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  size_t at = 0;
  double vol6 = 0;
  for (size_t f = 0; f < s.faces; ++f) {
    int n = m.faceSizes[f];
    s.triangles += static_cast<size_t>(n - 2);
    Vec3 av = faceAreaVector(m, at, n);
    double area = glm::length(av);
    s.area += area;
    double extent = 0;
    for (int i = 0; i < n; ++i) {
      int32_t a = m.faceVerts[at + i], b = m.faceVerts[at + (i + 1) % n];
      directed[{a, b}]++;
      parent[find(a)] = find(b);
      extent = std::max(extent, glm::length(m.positions[a] - m.positions[b]));
    }
    if (area <= 1e-12 * std::max(1.0, extent * extent)) ++s.degenerateFaces;
    const Vec3& p0 = m.positions[m.faceVerts[at]];
    for (int i = 1; i + 1 < n; ++i)
      vol6 += glm::dot(p0, glm::cross(m.positions[m.faceVerts[at + i]], m.positions[m.faceVerts[at + i + 1]]));
    at += static_cast<size_t>(n);
  }
  s.volume = vol6 / 6.0;
  for (const auto& [e, c] : directed) {
    if (e.first > e.second && directed.count({e.second, e.first})) continue;  // counted from the other side
    auto rev = directed.find({e.second, e.first});
    int back = rev == directed.end() ? 0 : rev->second;
    int total = c + back;
    if (total == 1) ++s.boundaryEdges;
    else if (total > 2) ++s.nonManifoldEdges;
    else if (c == 2 || back == 2) ++s.misorientedEdges;
  }
  // Vertex manifoldness: the faces around a vertex must form one fan.
  std::vector<std::vector<std::pair<int32_t, int32_t>>> around(m.positions.size());
  at = 0;
  for (size_t f = 0; f < s.faces; ++f) {
    int n = m.faceSizes[f];
    for (int i = 0; i < n; ++i) {
      int32_t prev = m.faceVerts[at + (i + n - 1) % n], v = m.faceVerts[at + i], next = m.faceVerts[at + (i + 1) % n];
      around[v].push_back({next, prev});
    }
    at += static_cast<size_t>(n);
  }
  std::vector<bool> used(m.positions.size(), false);
  for (size_t v = 0; v < around.size(); ++v) {
    if (around[v].empty()) continue;
    used[v] = true;
    // Union the corner wedges that share a neighbour; one group = one fan.
    std::map<int32_t, int32_t> grp;
    std::function<int32_t(int32_t)> root = [&](int32_t x) {
      auto it = grp.find(x);
      if (it == grp.end() || it->second == x) return grp[x] = x;
      return it->second = root(it->second);
    };
    for (const auto& [a, b] : around[v]) grp[root(a)] = root(b);
    std::set<int32_t> roots;
    for (const auto& [a, b] : around[v]) roots.insert(root(a));
    if (roots.size() > 1) ++s.nonManifoldVertices;
  }
  std::set<int32_t> comps;
  for (size_t v = 0; v < used.size(); ++v)
    if (used[v]) comps.insert(find(static_cast<int32_t>(v)));
  s.components = comps.size();
  return s;
}

std::set<std::pair<int32_t, int32_t>> creaseEdges(const Mesh& m, std::vector<float>* sharpness) {
  std::set<std::pair<int32_t, int32_t>> out;
  if (m.creases.empty()) return out;
  // Vertices by exact position, and the mesh's edges.
  std::map<std::array<double, 3>, int32_t> at;
  for (size_t i = 0; i < m.positions.size(); ++i)
    at.emplace(std::array<double, 3>{m.positions[i].x, m.positions[i].y, m.positions[i].z}, static_cast<int32_t>(i));
  std::set<std::pair<int32_t, int32_t>> edges;
  size_t k = 0;
  for (int32_t n : m.faceSizes) {
    for (int32_t i = 0; i < n; ++i) {
      int32_t a = m.faceVerts[k + static_cast<size_t>(i)], b = m.faceVerts[k + static_cast<size_t>((i + 1) % n)];
      edges.insert({std::min(a, b), std::max(a, b)});
    }
    k += static_cast<size_t>(n);
  }
  std::map<std::pair<int32_t, int32_t>, float> found;
  for (const Crease& c : m.creases) {
    auto ia = at.find({c.a.x, c.a.y, c.a.z}), ib = at.find({c.b.x, c.b.y, c.b.z});
    if (ia == at.end() || ib == at.end()) continue;
    std::pair<int32_t, int32_t> e{std::min(ia->second, ib->second), std::max(ia->second, ib->second)};
    if (e.first == e.second || !edges.count(e)) continue;
    float& s = found[e];
    s = std::max(s, c.sharpness);
  }
  for (const auto& [e, s] : found) {
    out.insert(e);
    if (sharpness) sharpness->push_back(s);
  }
  return out;
}

DihedralStats dihedralStats(const Mesh& in) {
  Mesh m = triangulated(in);
  size_t nf = m.faceSizes.size();
  std::vector<Vec3> fn(nf);
  std::map<std::pair<int32_t, int32_t>, std::vector<size_t>> edgeFaces;
  for (size_t f = 0; f < nf; ++f) {
    const int32_t* v = &m.faceVerts[3 * f];
    Vec3 n = glm::cross(m.positions[v[1]] - m.positions[v[0]], m.positions[v[2]] - m.positions[v[0]]);
    double l = glm::length(n);
    fn[f] = l > 0 ? n / l : Vec3(0);
    for (int i = 0; i < 3; ++i) {
      int32_t a = v[i], b = v[(i + 1) % 3];
      edgeFaces[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  }
  std::set<std::pair<int32_t, int32_t>> creased = creaseEdges(m);
  std::vector<double> angles;
  DihedralStats st;
  for (const auto& [e, fs] : edgeFaces) {
    if (fs.size() != 2) continue;
    double c = std::clamp(glm::dot(fn[fs[0]], fn[fs[1]]), -1.0, 1.0);
    double a = std::acos(c) * 180.0 / kPi;
    if (creased.count(e)) {
      ++st.creaseEdges;
      st.creaseMax = std::max(st.creaseMax, a);
      continue;
    }
    angles.push_back(a);
  }
  st.edges = angles.size();
  if (angles.empty()) return st;
  std::sort(angles.begin(), angles.end());
  for (double a : angles) st.mean += a / static_cast<double>(angles.size());
  auto pct = [&](double q) { return angles[std::min(angles.size() - 1, static_cast<size_t>(q * static_cast<double>(angles.size())))]; };
  st.p99 = pct(0.99);
  st.p999 = pct(0.999);
  st.max = angles.back();
  return st;
}

}  // namespace pinna
