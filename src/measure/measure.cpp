#include "pinna/measure.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "pinna/kernel.hpp"

namespace pinna {

namespace {

using P2 = std::array<double, 2>;

double cross(const P2& o, const P2& a, const P2& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

// Convex hull, counterclockwise from the smallest point.
std::vector<P2> hull(const std::vector<P2>& p) {
  std::vector<Vec2> in;
  in.reserve(p.size());
  for (const P2& q : p) in.emplace_back(q[0], q[1]);
  std::vector<P2> out;
  for (const Vec2& q : convexHull(in)) out.push_back({q.x, q.y});
  return out;
}

// The outermost surface seen from the side: a grid over the lateral plane
// (x, z) holding, per cell, the largest height out of the head plane, less a
// plane fitted to all of it (so the pinna's flare does not tilt every
// profile); NaN where nothing stands out (the canal's inside, beyond the ear).
struct Relief {
  // Fine enough that a steep wall moved a little moves the profiles across
  // it a little: on a coarser grid a cell flips from the wall's top to its
  // foot, and a width jumps by a fraction of the cell.
  double x0 = 0, z0 = 0, cell = 0.05;
  int nx = 0, nz = 0;
  std::vector<double> h;
  double at(double x, double z) const {  // bilinear; a hole reads as floorLevel
    double fx = (x - x0) / cell - 0.5, fz = (z - z0) / cell - 0.5;
    int ix = static_cast<int>(std::floor(fx)), iz = static_cast<int>(std::floor(fz));
    double tx = fx - ix, tz = fz - iz, sum = 0;
    for (int k = 0; k < 4; ++k) {
      int cx = std::clamp(ix + (k & 1), 0, nx - 1), cz = std::clamp(iz + (k >> 1), 0, nz - 1);
      double v = h[static_cast<size_t>(cz) * nx + cx];
      if (std::isnan(v)) v = floorLevel;
      sum += v * ((k & 1) ? tx : 1 - tx) * ((k >> 1) ? tz : 1 - tz);
    }
    return sum;
  }
  // `floorBelow` under the head plane at the grid's centre: one level for every
  // hole, so a profile can tell a hole from the surface round it.
  double floorLevel = 0;
  // The head plane's height on the relief (the fitted plane is taken off).
  double head(double x, double z) const { return -(plane[0] + plane[1] * x + plane[2] * z); }
  std::array<double, 3> plane{0, 0, 0};
};

Relief relief(const Mesh& mesh, double side, double floorBelow) {
  Relief r;
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (const Vec3& p : mesh.positions)
    if (side * p.y > 1.0) {
      lo[0] = std::min(lo[0], p.x), hi[0] = std::max(hi[0], p.x);
      lo[1] = std::min(lo[1], p.z), hi[1] = std::max(hi[1], p.z);
    }
  if (lo[0] > hi[0]) return r;
  r.x0 = lo[0] - 1, r.z0 = lo[1] - 1;
  r.nx = static_cast<int>((hi[0] - lo[0] + 2) / r.cell) + 1;
  r.nz = static_cast<int>((hi[1] - lo[1] + 2) / r.cell) + 1;
  r.h.assign(static_cast<size_t>(r.nx) * r.nz, std::nan(""));
  size_t at = 0;
  for (int32_t n : mesh.faceSizes) {
    for (int32_t i = 1; i + 1 < n; ++i) {  // a fan over each face
      const Vec3* v[3] = {&mesh.positions[static_cast<size_t>(mesh.faceVerts[at])],
                          &mesh.positions[static_cast<size_t>(mesh.faceVerts[at + static_cast<size_t>(i)])],
                          &mesh.positions[static_cast<size_t>(mesh.faceVerts[at + static_cast<size_t>(i) + 1])]};
      double hy[3] = {side * v[0]->y, side * v[1]->y, side * v[2]->y};
      if (std::max({hy[0], hy[1], hy[2]}) < -floorBelow) continue;
      double ax = v[0]->x, az = v[0]->z, bx = v[1]->x, bz = v[1]->z, cx = v[2]->x, cz = v[2]->z;
      double det = (bx - ax) * (cz - az) - (cx - ax) * (bz - az);
      if (std::abs(det) < 1e-12) continue;
      int i0 = std::max(0, static_cast<int>((std::min({ax, bx, cx}) - r.x0) / r.cell));
      int i1 = std::min(r.nx - 1, static_cast<int>((std::max({ax, bx, cx}) - r.x0) / r.cell));
      int k0 = std::max(0, static_cast<int>((std::min({az, bz, cz}) - r.z0) / r.cell));
      int k1 = std::min(r.nz - 1, static_cast<int>((std::max({az, bz, cz}) - r.z0) / r.cell));
      for (int k = k0; k <= k1; ++k)
        for (int j = i0; j <= i1; ++j) {
          double px = r.x0 + (j + 0.5) * r.cell, pz = r.z0 + (k + 0.5) * r.cell;
          double w1 = ((px - ax) * (cz - az) - (cx - ax) * (pz - az)) / det;
          double w2 = ((bx - ax) * (pz - az) - (px - ax) * (bz - az)) / det;
          if (w1 < 0 || w2 < 0 || w1 + w2 > 1) continue;
          double hv = hy[0] + w1 * (hy[1] - hy[0]) + w2 * (hy[2] - hy[0]);
          double& cell = r.h[static_cast<size_t>(k) * r.nx + j];
          if (std::isnan(cell) || hv > cell) cell = hv;
        }
    }
    at += static_cast<size_t>(n);
  }
  // Fit h = a + b x + c z over the pinna by least squares (its normal equations).
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (int k = 0; k < r.nz; ++k)
    for (int j = 0; j < r.nx; ++j) {
      double v = r.h[static_cast<size_t>(k) * r.nx + j];
      if (std::isnan(v) || v < 1.0) continue;
      Eigen::Vector3d row(1, r.x0 + (j + 0.5) * r.cell, r.z0 + (k + 0.5) * r.cell);
      normal += row * row.transpose();
      rhs += row * v;
    }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(normal);
  if (!lu.isInvertible()) return r;  // degenerate: keep the raw heights
  const Eigen::Vector3d plane = lu.solve(rhs);
  r.plane = {plane[0], plane[1], plane[2]};
  for (int k = 0; k < r.nz; ++k)
    for (int j = 0; j < r.nx; ++j) {
      double& v = r.h[static_cast<size_t>(k) * r.nx + j];
      if (!std::isnan(v)) v += r.head(r.x0 + (j + 0.5) * r.cell, r.z0 + (k + 0.5) * r.cell);
    }
  r.floorLevel = r.head(r.x0 + r.nx * r.cell / 2, r.z0 + r.nz * r.cell / 2) - floorBelow;
  return r;
}

// The relief along a line from `o` in direction `d` (unit, lateral plane),
// sampled every 0.1 mm from 0 to `len` and smoothed over 1 mm.
struct Profile {
  static constexpr double kStep = 0.1;
  std::vector<double> v;
  double pos(size_t i) const { return static_cast<double>(i) * kStep; }
  // Where the relief crosses `level` between samples i and i + 1, linearly.
  double crossing(size_t i, double level) const {
    const double dv = v[i + 1] - v[i];
    const double t = dv == 0 ? 0.5 : std::clamp((level - v[i]) / dv, 0.0, 1.0);
    return pos(i) + t * kStep;
  }
  // A ridge's crest: the middle of its cap within 0.1 mm of its top at
  // sample i, so a broad crest does not wander with every small wiggle.
  double crest(size_t i) const {
    const double level = v[i] - 0.1;
    size_t a = i, b = i;
    while (a > 0 && v[a - 1] >= level) --a;
    while (b + 1 < v.size() && v[b + 1] >= level) ++b;
    const double from = a > 0 ? crossing(a - 1, level) : pos(a);
    const double to = b + 1 < v.size() ? crossing(b, level) : pos(b);
    return 0.5 * (from + to);
  }
  // A floor (or where a plateau begins) at sample i: the vertex of the
  // parabola through it and its two neighbours, so it moves smoothly.
  double extremum(size_t i) const {
    if (i == 0 || i + 1 >= v.size()) return pos(i);
    const double curv = v[i - 1] - 2 * v[i] + v[i + 1];
    if (curv == 0) return pos(i);
    return pos(i) + std::clamp(0.5 * (v[i - 1] - v[i + 1]) / curv, -0.5, 0.5) * kStep;
  }
};

// With `aboveHead`, nothing reads lower than the head plane: a hole or pit
// the line crosses (the canal's mouth, a pit round it) reads as the head's
// surface there, as if the line stepped over it.
Profile profile(const Relief& r, P2 o, P2 d, double len, bool aboveHead = false) {
  Profile p;
  size_t n = static_cast<size_t>(len / Profile::kStep) + 1;
  std::vector<double> raw(n);
  for (size_t i = 0; i < n; ++i) {
    const double x = o[0] + d[0] * p.pos(i), z = o[1] + d[1] * p.pos(i);
    raw[i] = aboveHead ? std::max(r.at(x, z), r.head(x, z)) : r.at(x, z);
  }
  p.v.resize(n);
  const int half = 5;
  for (size_t i = 0; i < n; ++i) {
    double sum = 0;
    int cnt = 0;
    for (int k = -half; k <= half; ++k) {
      long j = static_cast<long>(i) + k;
      if (j < 0 || j >= static_cast<long>(n)) continue;
      sum += raw[static_cast<size_t>(j)], ++cnt;
    }
    p.v[i] = sum / cnt;
  }
  return p;
}

// A rise met walking out along a profile from a valley: a ridge (it rises
// and falls again by `prominence` mm) or the step up to a plateau (it rises
// by `prominence`, then gains under 0.3 mm over 3 mm). `wall` is where it is
// half-way from the valley's floor to its top; `top` is the ridge's crest or
// where the plateau begins.
struct Rise {
  double wall = 0, top = 0;
};

std::optional<Rise> riseFrom(const Profile& p, double from, double prominence = 1.0) {
  const size_t flat = static_cast<size_t>(3.0 / Profile::kStep);
  size_t i0 = static_cast<size_t>(std::max(0.0, from) / Profile::kStep);
  if (i0 >= p.v.size()) return std::nullopt;
  size_t lowAt = i0, highAt = i0;
  bool rising = false;
  for (size_t i = i0; i < p.v.size(); ++i) {
    if (!rising) {
      if (p.v[i] < p.v[lowAt]) lowAt = i;
      if (p.v[i] - p.v[lowAt] >= prominence) rising = true, highAt = i;
      continue;
    }
    if (p.v[i] > p.v[highAt]) highAt = i;
    bool fell = p.v[highAt] - p.v[i] >= prominence;
    bool levelled = i >= highAt + flat || (i >= lowAt + flat && p.v[i] - p.v[i - flat] < 0.3);
    if (fell || levelled || i + 1 == p.v.size()) {
      double mid = 0.5 * (p.v[lowAt] + p.v[highAt]);
      size_t w = lowAt + 1;  // the floor is below mid, the top at or above it
      while (w < highAt && p.v[w] < mid) ++w;
      return Rise{p.crossing(w - 1, mid), fell ? p.crest(highAt) : p.extremum(highAt)};
    }
  }
  return std::nullopt;
}

// The wall of a bowl met walking out from inside it: of the rises met before
// the profile falls below the bowl's floor (off the rim's far side), the one
// with the highest crest. A lower ridge inside the bowl (the rim of the pit
// around the canal) is passed over. A further rise is looked for only within
// `reach` mm of the last crest, so the walk stays in the bowl's rim.
std::optional<Rise> bowlWall(const Profile& p, double from, double prominence, double reach) {
  std::optional<Rise> best = riseFrom(p, from, prominence);
  if (!best) return best;
  auto index = [&](double s) {
    return std::min(p.v.size() - 1, static_cast<size_t>(std::max(0.0, s) / Profile::kStep));
  };
  auto height = [&](double s) { return p.v[index(s)]; };
  auto lowest = [&](double a, double b) {
    double m = 1e300;
    for (size_t i = index(a); i <= index(b); ++i) m = std::min(m, p.v[i]);
    return m;
  };
  const double floor = lowest(from, best->wall);
  for (Rise cur = *best;;) {
    std::optional<Rise> next = riseFrom(p, cur.top, prominence);
    if (!next || next->top <= cur.top || next->wall > cur.top + reach) break;
    if (lowest(cur.top, next->wall) < floor) break;
    if (height(next->top) > height(best->top)) best = next;
    cur = *next;
  }
  return best;
}

// Where a profile that starts in the canal leaves it: past the samples at
// the hole's level, the steep side of its rim, and the rest of the rim's
// rise within kCanalRim of the hole: a floor raised around the canal (a
// shallow cavum's) is the canal's rim, not a rise of its own.
constexpr double kCanalRim = 2.5;  // mm
double outOfCanal(const Profile& p, double holeLevel) {
  size_t i = 0;
  while (i < p.v.size() && p.v[i] < holeLevel + 0.5) ++i;
  const size_t edge = i, k = static_cast<size_t>(0.5 / Profile::kStep);
  while (i + k < p.v.size() && p.v[i + k] - p.v[i] > 0.5) ++i;
  const size_t rim = edge + static_cast<size_t>(kCanalRim / Profile::kStep);
  while (i + 1 < p.v.size() && i < rim && p.v[i + 1] > p.v[i]) ++i;
  return p.pos(std::min(i, p.v.size() - 1));
}

constexpr double kOutside = 1.0;  // mm outside the head plane that count as pinna
constexpr double kFloor = 0.5;    // mm into the head a section still counts (not the canal's inside)
constexpr double kDeg = 180.0 / 3.14159265358979323846;
constexpr double kBowlReach = 8.0;  // mm from one crest to the next rise's wall in a bowl's rim

// d1-d4, d3 and d7 on the relief, along the pinna axis through the canal
// entrance and across it. See measure.hpp for the definitions.
void measureConcha(const Mesh& mesh, double side, P2 c, double axisAngle,
                   const std::optional<std::array<P2, 2>>& incisure, Measurement& out) {
  Relief r = relief(mesh, side, kFloor);
  if (r.h.empty()) return;
  const P2 up{-std::sin(axisAngle), std::cos(axisAngle)}, fwd{std::cos(axisAngle), std::sin(axisAngle)};
  const P2 back{-fwd[0], -fwd[1]};
  auto along = [](P2 o, P2 d, double s) { return P2{o[0] + d[0] * s, o[1] + d[1] * s}; };
  const double reach = 60;  // mm: beyond any pinna
  Profile pu = profile(r, c, up, reach);
  std::optional<P2> notchFloor;  // the floor of the intertragic incisure
  // d7: along the line from the antitragus to the tragus that the landmarks
  // give, the notch's width half-way down from the lower of its two rims (the
  // crests of the antitragus and the tragus) to its floor.
  if (!incisure) {
    out.why[6] = "needs the landmarks 'incisure_back' (on the antitragus) and 'incisure_front' (on the tragus)";
  } else {
    P2 a = (*incisure)[0], b = (*incisure)[1];
    double len = std::hypot(b[0] - a[0], b[1] - a[1]);
    if (len < 0.5) {
      out.why[6] = "the landmarks 'incisure_back' and 'incisure_front' are at the same place";
    } else {
      P2 d{(b[0] - a[0]) / len, (b[1] - a[1]) / len};
      const double pad = 3;
      Profile pn = profile(r, along(a, d, -pad), d, len + 2 * pad, true);
      // The notch's floor: the lowest point between the two landmarks, no
      // lower than the head (a notch that runs down beside the canal's
      // mouth or over a pit round it is as wide as the tragus and the
      // antitragus leave it at the head's surface, not as narrow as the
      // hole: the hole's edge is not the notch's wall); its rims: the
      // highest point on either side of it. (The first point where
      // the surface stops rising moved by millimetres as a shoulder on the
      // antitragus's front came and went.) The floor is also the lower end of d1.
      size_t lo = static_cast<size_t>(pad / Profile::kStep), hi = pn.v.size() - 1 - lo, floor = lo;
      for (size_t i = lo; i <= hi; ++i)
        if (pn.v[i] < pn.v[floor]) floor = i;
      size_t rimB = floor, rimF = floor;
      for (size_t i = 0; i < floor; ++i)
        if (pn.v[i] > pn.v[rimB]) rimB = i;
      for (size_t i = floor + 1; i < pn.v.size(); ++i)
        if (pn.v[i] > pn.v[rimF]) rimF = i;
      if (pn.v[rimB] - pn.v[floor] < 0.25 || pn.v[rimF] - pn.v[floor] < 0.25)
        out.why[6] = "no notch found between the tragus and the antitragus";
      else {
        double level = 0.5 * (pn.v[floor] + std::min(pn.v[rimB], pn.v[rimF]));
        // The floor is below the level and both rims at or above it.
        size_t wb = floor - 1, wf = floor + 1;
        while (wb > rimB && pn.v[wb] < level) --wb;
        while (wf < rimF && pn.v[wf] < level) ++wf;
        out.value[6] = pn.crossing(wf - 1, level) - pn.crossing(wb, level);
        notchFloor = along(along(a, d, -pad), d, pn.extremum(floor));
      }
    }
  }
  std::optional<Rise> crus = riseFrom(pu, outOfCanal(pu, r.floorLevel));  // the crus of the helix
  // The incisure's floor, as a distance down the axis from the canal.
  std::optional<double> lip;
  if (notchFloor) lip = (c[0] - (*notchFloor)[0]) * up[0] + (c[1] - (*notchFloor)[1]) * up[1];
  std::optional<Rise> inferior, top;
  if (crus) inferior = riseFrom(pu, crus->top);        // the inferior crus of the antihelix
  if (inferior) top = bowlWall(pu, inferior->top, 1.0, kBowlReach);  // the helix rim above the fossa
  if (crus && lip) out.value[0] = crus->top + *lip;
  else out.why[0] = !crus ? "no crus of the helix found above the canal on the pinna axis"
                          : out.why[6].empty() ? "no incisure floor found" : out.why[6];
  if (crus && inferior) out.value[1] = inferior->top - crus->top;
  else out.why[1] = "no inferior crus found above the crus of the helix on the pinna axis";
  if (inferior && top) out.value[3] = top->wall - inferior->top;
  else out.why[3] = "no rim found above the triangular fossa on the pinna axis";
  // d3: the cavum's width across the axis over the middle half of its
  // height (between the crus of the helix and the incisure's floor), from
  // the crest of the concha's posterior wall (past the canal's mouth and any
  // lower ridge inside the bowl: where the bowl's edge is seen from the side,
  // as in CIPIC's photographs) forward to the ear-canal entrance's front rim
  // (at half its height, on the line across the axis through the entrance):
  // the back wall's median over lines across the axis every 0.5 mm. Read
  // half-way up, a back wall rising in two steps was read on the last step
  // or on the whole wall, 4 mm apart, as its shelf levelled off or not; and
  // the front read as the first rise on each line, lines above the canal met
  // the tragus or the crus of the helix 4 to 8 mm before the canal, so that
  // the median moved by 2 mm as a line or two passed the canal's top.
  std::optional<Rise> entranceFront = riseFrom(profile(r, c, fwd, reach), 0, 0.7);
  if (crus && lip && entranceFront) {
    std::vector<double> widths;
    double lo = -*lip, hi = crus->top, span = hi - lo;
    for (double sa = lo + 0.25 * span; sa <= lo + 0.75 * span + 1e-9; sa += 0.5) {
      Profile pb = profile(r, along(c, up, sa), back, reach);
      std::optional<Rise> wb = bowlWall(pb, outOfCanal(pb, r.floorLevel), 0.7, kBowlReach);
      if (wb) widths.push_back(wb->top + entranceFront->wall);
    }
    if (!widths.empty()) {
      std::sort(widths.begin(), widths.end());
      size_t m = widths.size() / 2;
      out.value[2] = widths.size() % 2 ? widths[m] : 0.5 * (widths[m - 1] + widths[m]);
    } else {
      out.why[2] = "no concha walls found across the cavum";
    }
  } else {
    out.why[2] = !entranceFront ? "no front rim of the ear-canal entrance found across the axis" : out.why[0];
  }
}

// The mesh's section by the plane where coordinate `axis` (0: x, 2: z) is
// `at`: one segment per face it crosses, its ends as (the other lateral
// coordinate, side * y), outward positive. A vertex on the plane counts as
// above it, so a face the plane crosses has exactly two crossing edges.
std::vector<std::array<P2, 2>> sectionAt(const Mesh& mesh, int axis, double at, double side) {
  std::vector<std::array<P2, 2>> out;
  const int other = 2 - axis;
  size_t first = 0;
  for (int32_t n : mesh.faceSizes) {
    std::vector<P2> crossing;
    for (int32_t i = 0; i < n; ++i) {
      const Vec3& a = mesh.positions[static_cast<size_t>(mesh.faceVerts[first + static_cast<size_t>(i)])];
      const Vec3& b = mesh.positions[static_cast<size_t>(mesh.faceVerts[first + static_cast<size_t>((i + 1) % n)])];
      if ((a[axis] >= at) == (b[axis] >= at)) continue;
      double t = (at - a[axis]) / (b[axis] - a[axis]);
      Vec3 p = a + t * (b - a);
      crossing.push_back({p[other], side * p.y});
    }
    first += static_cast<size_t>(n);
    if (crossing.size() == 2) out.push_back({crossing[0], crossing[1]});
  }
  return out;
}

// Whether the surface closes around the canal entrance `c` just below its
// level (kFloor / 2 in): in the section square to the head plane through it
// (the plane x = c.x), the surface crosses that level within kMouth above it
// and within kMouth below it, as the wall of a pit or of the canal would.
constexpr double kMouth = 8.0;  // mm
bool surroundsCanal(const Mesh& mesh, double side, const Vec3& c) {
  const double level = side * c.y - kFloor / 2;
  double above = 1e300, below = 1e300;
  for (const std::array<P2, 2>& s : sectionAt(mesh, 0, c.x, side)) {  // (z, outward)
    if ((s[0][1] >= level) == (s[1][1] >= level)) continue;
    double t = (level - s[0][1]) / (s[1][1] - s[0][1]);
    double dz = s[0][0] + t * (s[1][0] - s[0][0]) - c.z;
    if (dz >= 0) above = std::min(above, dz);
    else below = std::min(below, -dz);
  }
  return above <= kMouth && below <= kMouth;
}

}  // namespace

EarSide earSide(const Mesh& mesh) {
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
  EarSide s;
  if (neg.size() < 3 && pos.size() < 3) return s;
  s.kind = neg.size() >= 3 && pos.size() >= 3 ? EarSide::BothSides : EarSide::OneSide;
  s.right = pos.size() < 3 || (neg.size() >= 3 && area(neg) <= area(pos));
  return s;
}

bool measurePinna(const Mesh& mesh, const std::map<std::string, Vec3>& landmarks, Measurement& out,
                  std::string& error) {
  out = Measurement{};
  EarSide es = earSide(mesh);
  if (es.kind == EarSide::None) {
    error = "the surface has no pinna standing out of the head plane y = 0";
    return false;
  }
  out.right = es.right;
  const double side = out.right ? -1 : 1;  // the pinna is where side * y > kOutside
  std::vector<P2> lateral;  // the pinna's silhouette
  for (const Vec3& p : mesh.positions)
    if (side * p.y > kOutside) lateral.push_back({p.x, p.z});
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
    // The section counts down to kFloor past the canal entrance: deeper is
    // the canal itself, and a view into the canal ends at the entrance's
    // level. An entrance outside the head plane (a shallow cavum's raised
    // floor) counts only where the surface closes around it there; one that
    // floats over an open bowl is taken down to the head plane.
    const double entranceOut =
        side * c.y <= 0 || surroundsCanal(mesh, side, c) ? side * c.y : 0.0, floorOut = entranceOut - kFloor;
    // The section in (x, side * y), outward positive: its segments, one per
    // face it crosses, and the points of the pinna only (more than kOutside
    // out: the head's own surface would otherwise carry the rim line past
    // the tragus).
    std::vector<std::array<P2, 2>> pieces;
    std::vector<P2> rims;
    for (const std::array<P2, 2>& s : sectionAt(mesh, 2, c.z, side)) {
      for (const P2& p : s)
        if (p[1] > kOutside) rims.push_back(p);
      if (std::max(s[0][1], s[1][1]) > floorOut) pieces.push_back(s);
    }
    // The rim line: the edge of the pinna's hull on the outer side whose
    // span in x holds the canal.
    std::vector<P2> sh = hull(rims);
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
      // d8: how deep the concha lies under the rim line. Straight in from
      // each point of the line, the first surface met is the floor there (the
      // pinna's own back and the head behind it are hidden by it); where
      // nothing is met before it, the canal, the floor is the canal
      // entrance's level. d8 is the deepest floor.
      double len = std::sqrt(dx * dx + dy * dy), deepest = 0;
      const P2 in{dy / len, -dx / len};  // toward the head, square to the line
      const int samples = 400;
      for (int k = 1; k < samples; ++k) {
        double u = static_cast<double>(k) / samples;
        P2 o{r0[0] + u * dx, r0[1] + u * dy};
        double hit = in[1] < 0 ? std::max(0.0, (o[1] - entranceOut) / -in[1]) : 0;
        for (const auto& sg : pieces) {
          // o + t in = a + w (b - a), 0 <= w <= 1, t > 0
          P2 e{sg[1][0] - sg[0][0], sg[1][1] - sg[0][1]};
          double den = in[0] * -e[1] - in[1] * -e[0];
          if (std::abs(den) < 1e-12) continue;
          P2 f{sg[0][0] - o[0], sg[0][1] - o[1]};
          double t = (f[0] * -e[1] - f[1] * -e[0]) / den;
          double w = (in[0] * f[1] - in[1] * f[0]) / den;
          if (w >= 0 && w <= 1 && t > -1e-6 && t < hit) hit = std::max(t, 0.0);
        }
        deepest = std::max(deepest, hit);
      }
      out.value[7] = deepest;
    }
  }
  if (canal == landmarks.end()) {
    for (int i : {0, 1, 2, 3, 6}) out.why[static_cast<size_t>(i)] = noCanal;
    return true;
  }
  std::optional<std::array<P2, 2>> incisure;
  auto ib = landmarks.find("incisure_back"), ifr = landmarks.find("incisure_front");
  if (ib != landmarks.end() && ifr != landmarks.end())
    incisure = std::array<P2, 2>{P2{ib->second.x, ib->second.z}, P2{ifr->second.x, ifr->second.z}};
  measureConcha(mesh, side, {canal->second.x, canal->second.z}, bestA, incisure, out);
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
