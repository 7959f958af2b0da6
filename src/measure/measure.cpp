#include "pinna/measure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace pinna {

namespace {

using P2 = std::array<double, 2>;

double cross(const P2& o, const P2& a, const P2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

// Convex hull, counterclockwise (Andrew's monotone chain).
std::vector<P2> hull(std::vector<P2> p) {
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<P2> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

constexpr double kOutside = 1.0;  // mm outside the head plane that count as pinna
constexpr double kFloor = 0.5;    // mm into the head a section still counts (not the canal's inside)
constexpr double kDeg = 180.0 / 3.14159265358979323846;

}  // namespace

bool measurePinna(const Mesh& mesh, const std::map<std::string, Vec3>& landmarks, Measurement& out,
                  std::string& error) {
  out = Measurement{};
  // Which side stands out: the pinna's silhouette beyond the head plane is
  // smaller than the head's (a block of the head is wider than the ear); a
  // surface with nothing on one side is all pinna.
  std::vector<P2> neg, pos;
  for (const Vec3& p : mesh.positions) {
    if (p.y < -kOutside) neg.push_back({p.x, p.z});
    if (p.y > kOutside) pos.push_back({p.x, p.z});
  }
  auto area = [](const std::vector<P2>& pts) {
    std::vector<P2> h = hull(pts);
    double a = 0;
    for (size_t i = 0; i < h.size(); ++i) a += cross({0, 0}, h[i], h[(i + 1) % h.size()]) / 2;
    return a;
  };
  if (neg.size() < 3 && pos.size() < 3) {
    error = "the surface has no pinna standing out of the head plane y = 0";
    return false;
  }
  out.right = pos.size() < 3 || (neg.size() >= 3 && area(neg) <= area(pos));
  const double side = out.right ? -1 : 1;  // the pinna is where side * y > kOutside
  const std::vector<P2>& lateral = out.right ? neg : pos;
  // The axis: the direction of largest extent of the silhouette's hull.
  std::vector<P2> h = hull(lateral);
  auto extent = [&](double ux, double uz) {
    double mn = 1e300, mx = -1e300;
    for (const P2& q : h) {
      double t = q[0] * ux + q[1] * uz;
      mn = std::min(mn, t), mx = std::max(mx, t);
    }
    return mx - mn;
  };
  double best = -1, bestA = 0;
  auto top = landmarks.find("axis_top"), bottom = landmarks.find("axis_bottom");
  if (top != landmarks.end() && bottom != landmarks.end() && top->second != bottom->second) {
    // The script says where the pinna axis runs (CIPIC draws it through the concha).
    Vec3 d = top->second - bottom->second;
    bestA = std::atan2(-d.x, d.z);
    best = extent(-std::sin(bestA), std::cos(bestA));
  } else {
    for (int i = -9000; i <= 9000; ++i) {  // -90 .. 90 degrees in 0.01 degree steps
      double a = i * 0.01 / kDeg;
      double e = extent(-std::sin(a), std::cos(a));
      if (e > best) best = e, bestA = a;
    }
  }
  // A right ear's back is -x; a left ear's too (mirrored in y only).
  out.value[4] = best;
  out.value[8] = bestA * kDeg;
  out.value[5] = extent(std::cos(bestA), std::sin(bestA));

  // The horizontal section through the canal entrance.
  auto canal = landmarks.find("canal_entrance");
  const char* noCanal = "needs the landmark 'canal_entrance' to find the section through the canal";
  if (canal == landmarks.end()) {
    out.why[7] = out.why[9] = noCanal;
  } else {
    const Vec3 c = canal->second;
    std::vector<P2> section;  // (x, side * y): outward positive
    size_t at = 0;
    for (int32_t n : mesh.faceSizes) {
      for (int32_t i = 0; i < n; ++i) {
        const Vec3& a = mesh.positions[static_cast<size_t>(mesh.faceVerts[at + static_cast<size_t>(i)])];
        const Vec3& b = mesh.positions[static_cast<size_t>(mesh.faceVerts[at + static_cast<size_t>((i + 1) % n)])];
        if ((a.z - c.z) * (b.z - c.z) > 0 || a.z == b.z) continue;
        double t = (c.z - a.z) / (b.z - a.z);
        Vec3 p = a + t * (b - a);
        if (side * p.y > -kFloor) section.push_back({p.x, side * p.y});
      }
      at += static_cast<size_t>(n);
    }
    // The rim line: the hull edge on the outer side whose span in x holds the canal.
    std::vector<P2> sh = hull(section);
    bool found = false;
    P2 r0{}, r1{};
    for (size_t i = 0; i < sh.size() && !found; ++i) {
      const P2 &p = sh[i], &q = sh[(i + 1) % sh.size()];
      // Counterclockwise in (x, out): the outer side runs from larger x to smaller x on top.
      if (q[0] < p[0] && q[0] <= c.x && c.x <= p[0]) {
        r0 = q, r1 = p, found = true;
      }
    }
    if (!found) {
      out.why[7] = out.why[9] = "no outer rim spans the canal in the section through it";
    } else {
      double dx = r1[0] - r0[0], dy = r1[1] - r0[1];
      // theta2: the rim line against the head plane; flare opens toward the back (-x).
      out.value[9] = std::atan2(r0[1] - r1[1], dx) * kDeg;
      // d8: from the rim line to the deepest point of the section under it.
      double len = std::sqrt(dx * dx + dy * dy), deepest = 0;
      for (const P2& q : section)
        if (q[0] >= r0[0] && q[0] <= r1[0]) deepest = std::max(deepest, -cross(r0, r1, q) / len);
      out.value[7] = deepest;
    }
  }
  const char* features = "needs the concha's features found on the surface: not measured yet";
  for (int i : {0, 1, 2, 3, 6}) out.why[static_cast<size_t>(i)] = features;
  return true;
}

std::string measurementJson(const Measurement& m) {
  std::string s = "{";
  for (int i = 0; i < kMeasureCount; ++i) {
    s += std::string(i ? ", " : "") + "\"" + kMeasureNames[static_cast<size_t>(i)] + "\": ";
    if (m.value[static_cast<size_t>(i)]) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.2f", *m.value[static_cast<size_t>(i)]);
      s += buf;
    } else {
      s += "null";
    }
  }
  return s + "}";
}

}  // namespace pinna
