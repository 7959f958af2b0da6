// The sweep stage: see include/pinna/sweep.hpp.
#include "pinna/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <sstream>

#include "pinna/kernel.hpp"

namespace pinna {

// ---- Bezier chains -------------------------------------------------------------

namespace {

// 8-point Gauss-Legendre nodes and weights on [-1, 1].
constexpr double kGLx[8] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                            -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                            0.7966664774136267,  0.9602898564975363};
constexpr double kGLw[8] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                            0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                            0.2223810344533745, 0.1012285362903763};

}  // namespace

double curvature(const BezierChain<Vec3>& c, int seg, double u) {
  Vec3 d1 = c.d1(seg, u), d2 = c.d2(seg, u);
  double l = glm::length(d1);
  if (l < 1e-12) return 0;
  return glm::length(glm::cross(d1, d2)) / (l * l * l);
}

template <typename V>
ArcLength<V>::ArcLength(const BezierChain<V>& chain) : chain_(&chain) {
  cum_.push_back(0);
  for (int s = 0; s < chain.segments(); ++s)
    for (int p = 0; p < kPieces; ++p)
      cum_.push_back(cum_.back() + piece(s, double(p) / kPieces, double(p + 1) / kPieces));
}

template <typename V>
double ArcLength<V>::piece(int seg, double u0, double u1) const {
  double half = 0.5 * (u1 - u0), mid = 0.5 * (u0 + u1), sum = 0;
  for (int i = 0; i < 8; ++i) sum += kGLw[i] * glm::length(chain_->d1(seg, mid + half * kGLx[i]));
  return sum * half;
}

template <typename V>
double ArcLength<V>::at(int seg, double u) const {
  u = std::clamp(u, 0.0, 1.0);
  int p = std::min(static_cast<int>(u * kPieces), kPieces - 1);
  size_t k = static_cast<size_t>(seg) * kPieces + static_cast<size_t>(p);
  return cum_[k] + piece(seg, double(p) / kPieces, u);
}

template <typename V>
void ArcLength<V>::invert(double s, int& seg, double& u) const {
  int segs = chain_->segments();
  s = std::clamp(s, 0.0, total());
  size_t k = static_cast<size_t>(std::upper_bound(cum_.begin(), cum_.end(), s) - cum_.begin());
  k = std::clamp<size_t>(k, 1, cum_.size() - 1) - 1;  // piece k spans cum_[k]..cum_[k+1]
  seg = std::min(static_cast<int>(k / kPieces), segs - 1);
  int p = static_cast<int>(k % kPieces);
  double lo = double(p) / kPieces, hi = double(p + 1) / kPieces;
  double span = cum_[k + 1] - cum_[k];
  u = span > 0 ? lo + (hi - lo) * (s - cum_[k]) / span : lo;
  for (int it = 0; it < 12; ++it) {
    double f = at(seg, u) - s;
    if (std::fabs(f) < 1e-12 * std::max(1.0, total())) break;
    double d = glm::length(chain_->d1(seg, u));
    double next = d > 1e-12 ? u - f / d : 0.5 * (lo + hi);
    if (f > 0) hi = u; else lo = u;
    u = (next > lo && next < hi) ? next : 0.5 * (lo + hi);  // Newton, kept in the bracket
  }
}

template class ArcLength<Vec2>;
template class ArcLength<Vec3>;

// ---- section sampling ------------------------------------------------------------

namespace {

double signedArea(const BezierChain<Vec2>& c) {
  double a = 0;
  const int per = 32;
  Vec2 prev = c.eval(0, 0);
  for (int s = 0; s < c.segments(); ++s)
    for (int i = 1; i <= per; ++i) {
      Vec2 q = c.eval(s, double(i) / per);
      a += prev.x * q.y - q.x * prev.y;
      prev = q;
    }
  return 0.5 * a;
}

std::string fmt(double x) {
  std::ostringstream os;
  os.precision(3);
  os << x;
  return os.str();
}

}  // namespace

bool sampleSections(const Scene& scene, const Solid& sw, std::vector<std::vector<Vec2>>& out,
                    Diagnostics& diags) {
  const int n = sw.settings.samples;
  struct Info {
    const Section* sec;
    ArcLength<Vec2> len;
    bool ccw;
    double total;
  };
  std::vector<Info> infos;
  for (const Key& k : sw.keys) {
    const Section& sec = scene.sections[k.section];
    ArcLength<Vec2> len(sec.curve);
    infos.push_back({&sec, len, signedArea(sec.curve) >= 0, len.total()});
  }
  // Traversal position (counterclockwise arc length) of the start of segment `seg`.
  auto travPos = [](const Info& in, int seg) {
    double s = in.len.at(seg, 0);
    if (in.ccw) return s;
    double t = in.total - s;
    return t >= in.total ? t - in.total : t;
  };
  // The anchors every keyed section has, in the first section's ccw order.
  std::vector<std::string> shared;
  {
    const Info& first = infos[0];
    std::vector<std::pair<double, std::string>> order;
    for (const Anchor& a : first.sec->anchors) {
      bool everywhere = true;
      for (const Info& in : infos) {
        bool has = false;
        for (const Anchor& b : in.sec->anchors) has = has || b.name == a.name;
        everywhere = everywhere && has;
      }
      if (everywhere) order.push_back({travPos(first, a.segment), a.name});
    }
    std::sort(order.begin(), order.end());
    for (const auto& [p, name] : order) shared.push_back(name);
  }
  if (static_cast<int>(shared.size()) > n) {
    diags.error(sw.range, "the sections share " + std::to_string(shared.size()) +
                              " anchors, more than the " + std::to_string(n) + " samples");
    return false;
  }
  // Span boundaries of each section, in traversal order starting at shared[0].
  std::vector<std::vector<double>> bounds(infos.size());
  for (size_t i = 0; i < infos.size(); ++i) {
    const Info& in = infos[i];
    std::vector<double>& b = bounds[i];
    if (shared.empty()) {
      b.push_back(travPos(in, 0));
    } else {
      for (const std::string& name : shared)
        for (const Anchor& a : in.sec->anchors)
          if (a.name == name) b.push_back(travPos(in, a.segment));
    }
    // Unwrap so the boundaries increase from the first; they must keep the
    // first section's cyclic order.
    for (size_t j = 1; j < b.size(); ++j) {
      while (b[j] < b[j - 1]) b[j] += in.total;
    }
    if (b.size() > 1 && b.back() - b.front() >= in.total - 1e-12) {
      Diagnostic& d = diags.error(sw.keys[i].range, "section '" + in.sec->name +
                                                        "' has its anchors in a different order from section '" +
                                                        infos[0].sec->name + "'");
      d.hint = "anchors that correspond must come in the same order round every section";
      return false;
    }
    b.push_back(b.front() + in.total);
  }
  // Points per span: in proportion to the spans' mean share of the length.
  size_t spans = bounds[0].size() - 1;
  std::vector<double> share(spans, 0);
  for (size_t i = 0; i < infos.size(); ++i)
    for (size_t k = 0; k < spans; ++k)
      share[k] += (bounds[i][k + 1] - bounds[i][k]) / infos[i].total / static_cast<double>(infos.size());
  std::vector<int> count(spans, 1);
  int left = n - static_cast<int>(spans);
  std::vector<double> want(spans);
  for (size_t k = 0; k < spans; ++k) want[k] = share[k] * n - 1;
  for (size_t k = 0; k < spans; ++k) {
    int extra = std::max(0, static_cast<int>(std::floor(want[k])));
    extra = std::min(extra, left);
    count[k] += extra;
    left -= extra;
  }
  while (left > 0) {  // largest remainder, ties to the earlier span
    size_t best = 0;
    double br = -1e9;
    for (size_t k = 0; k < spans; ++k) {
      double r = want[k] - (count[k] - 1);
      if (r > br) br = r, best = k;
    }
    ++count[best];
    --left;
  }
  out.assign(infos.size(), {});
  for (size_t i = 0; i < infos.size(); ++i) {
    const Info& in = infos[i];
    for (size_t k = 0; k < spans; ++k) {
      double a = bounds[i][k], len = bounds[i][k + 1] - a;
      for (int j = 0; j < count[k]; ++j) {
        double t = a + len * j / count[k];
        t = std::fmod(t, in.total);
        double s = in.ccw ? t : in.total - t;
        if (s >= in.total) s -= in.total;
        int seg;
        double u;
        in.len.invert(s, seg, u);
        out[i].push_back(in.sec->curve.eval(seg, u));
      }
    }
  }
  return true;
}

// ---- interpolation ---------------------------------------------------------------

template <typename V>
void marriottControls(const std::vector<V>& s, std::vector<V>& c1, std::vector<V>& c2) {
  const double k = 0.25, e = 1.25;
  size_t n = s.size() - 1;  // segments
  c1.assign(n, V(0));
  c2.assign(n, V(0));
  c1[0] = s[0] + k * (s[1] - s[0]);
  c2[n - 1] = s[n] + k * (s[n - 1] - s[n]);
  for (size_t i = 1; i < n; ++i) {
    V e1 = s[i - 1] + e * (s[i] - s[i - 1]);
    V e2 = s[i + 1] + e * (s[i] - s[i + 1]);
    double a = glm::length(s[i] - s[i - 1]), b = glm::length(s[i] - s[i + 1]);
    double w = a + b > 0 ? a / (a + b) : 0.5;
    V m = e2 + w * (e1 - e2);
    c2[i - 1] = e2 + (s[i] - m);  // F2 closes the segment ending at s[i]
    c1[i] = e1 + (s[i] - m);      // F1 opens the next one
  }
}

template void marriottControls<Vec2>(const std::vector<Vec2>&, std::vector<Vec2>&, std::vector<Vec2>&);
template void marriottControls<Vec3>(const std::vector<Vec3>&, std::vector<Vec3>&, std::vector<Vec3>&);

namespace {

template <typename V>
V cubic(const V& p0, const V& p1, const V& p2, const V& p3, double u) {
  double v = 1 - u;
  return v * v * v * p0 + 3 * v * v * u * p1 + 3 * v * u * u * p2 + u * u * u * p3;
}

// Interpolates one channel of values (one per key) at interval `i`, parameter t.
// Values become skeleton points (value, key index) one unit apart, as in the thesis.
struct Channel {
  std::vector<Vec3> skel, c1, c2;  // (x, y, key index); scalars use y = 0
  void build(const std::vector<Vec2>& values) {
    skel.clear();
    for (size_t i = 0; i < values.size(); ++i) skel.emplace_back(values[i], double(i));
    marriottControls(skel, c1, c2);
  }
  Vec2 at(size_t i, double t, Interpolation how) const {
    if (how == Interpolation::Linear) return Vec2(skel[i] + t * (skel[i + 1] - skel[i]));
    return Vec2(cubic(skel[i], c1[i], c2[i], skel[i + 1], t));
  }
};

}  // namespace

// ---- frames ----------------------------------------------------------------------

std::vector<Frame> sweepFrames(const BezierChain<Vec3>& path, const std::vector<double>& arcs,
                               FrameMethod method, const Vec3* up) {
  ArcLength<Vec3> len(path);
  auto sampleAt = [&](double s, Vec3& p, Vec3& t, Vec3& d2) {
    int seg;
    double u;
    len.invert(s, seg, u);
    p = path.eval(seg, u);
    Vec3 d = path.d1(seg, u);
    if (glm::length(d) < 1e-12) d = path.eval(seg, std::min(1.0, u + 1e-4)) - path.eval(seg, std::max(0.0, u - 1e-4));
    t = glm::normalize(d);
    d2 = path.d2(seg, u);
  };
  auto frenetNormal = [](const Vec3& t, const Vec3& d2, Vec3& n) {
    Vec3 perp = d2 - glm::dot(d2, t) * t;
    if (glm::length(perp) < 1e-9 * std::max(1.0, glm::length(d2))) return false;
    n = glm::normalize(perp);
    return true;
  };
  std::vector<Frame> out;
  Vec3 p0, t0, d20;
  sampleAt(arcs.front(), p0, t0, d20);
  Vec3 n0;
  bool haveN = false;
  if (up) {
    Vec3 b = *up - glm::dot(*up, t0) * t0;
    if (glm::length(b) > 1e-9) {
      b = glm::normalize(b);
      n0 = glm::cross(b, t0);
      haveN = true;
    }
  }
  if (!haveN) haveN = frenetNormal(t0, d20, n0);
  if (!haveN) {  // straight start and no usable up: the axis least aligned with t
    Vec3 axis = std::fabs(t0.x) <= std::fabs(t0.y) && std::fabs(t0.x) <= std::fabs(t0.z) ? Vec3(1, 0, 0)
                : std::fabs(t0.y) <= std::fabs(t0.z)                                  ? Vec3(0, 1, 0)
                                                                                       : Vec3(0, 0, 1);
    n0 = glm::normalize(axis - glm::dot(axis, t0) * t0);
  }
  if (method == FrameMethod::Frenet) {
    Vec3 n = n0;
    for (double s : arcs) {
      Vec3 p, t, d2, fn;
      sampleAt(s, p, t, d2);
      if (frenetNormal(t, d2, fn)) n = fn;  // hold the last normal on straight runs
      n = glm::normalize(n - glm::dot(n, t) * t);
      out.push_back({p, t, n, glm::cross(t, n)});
    }
    return out;
  }
  // Double reflection on a fine grid: 16 steps between consecutive stations.
  const int sub = 16;
  Vec3 x = p0, t = t0, r = n0;
  out.push_back({p0, t0, n0, glm::cross(t0, n0)});
  for (size_t i = 1; i < arcs.size(); ++i) {
    for (int k = 1; k <= sub; ++k) {
      double s = arcs[i - 1] + (arcs[i] - arcs[i - 1]) * k / sub;
      Vec3 x1, t1, d2;
      sampleAt(s, x1, t1, d2);
      Vec3 v1 = x1 - x;
      double c1 = glm::dot(v1, v1);
      if (c1 > 1e-20) {
        Vec3 rL = r - (2.0 / c1) * glm::dot(v1, r) * v1;
        Vec3 tL = t - (2.0 / c1) * glm::dot(v1, t) * v1;
        Vec3 v2 = t1 - tL;
        double c2 = glm::dot(v2, v2);
        r = c2 > 1e-20 ? rL - (2.0 / c2) * glm::dot(v2, rL) * v2 : rL;
      }
      r = glm::normalize(r - glm::dot(r, t1) * t1);
      x = x1;
      t = t1;
    }
    out.push_back({x, t, r, glm::cross(t, r)});
  }
  return out;
}

// ---- meshes ----------------------------------------------------------------------

namespace {

// Whether every point of a closed polygon sees its centroid: the polar angle
// about the centroid keeps increasing all the way round (counterclockwise).
bool starShaped(const std::vector<Vec2>& ring) {
  Vec2 c(0);
  for (const Vec2& q : ring) c += q;
  c /= double(ring.size());
  double total = 0;
  for (size_t j = 0; j < ring.size(); ++j) {
    Vec2 a = ring[j] - c, b = ring[(j + 1) % ring.size()] - c;
    double cross = a.x * b.y - a.y * b.x;
    if (cross <= 1e-12 * glm::length(a) * glm::length(b)) return false;
    total += std::atan2(cross, glm::dot(a, b));
  }
  return std::fabs(total - 2 * kPi) < 1e-6;
}

// Points on a triangular lattice spaced like the ring's points (its mean
// spacing h), strictly inside the ring and at least 0.6 h from it: with the
// ring, a constrained Delaunay triangulation of them has well-shaped faces.
// At most about 8 points for each of the ring's: a wide outline sampled
// finely gets a coarser lattice, so a cap stays bounded by its ring (the
// ear's cavum floor, 128 points round, has about 600 inside). Rows are
// scanned against the ring's crossings, and each point is checked only
// against the ring's segments in the cells of a grid around it, so the cost
// is linear in the points made.
std::vector<Vec2> capLattice(const std::vector<Vec2>& ring) {
  const size_t n = ring.size();
  double perim = 0, area = 0;
  Vec2 lo(1e300), hi(-1e300);
  for (size_t j = 0; j < n; ++j) {
    const Vec2 a = ring[j], b = ring[(j + 1) % n];
    perim += glm::length(b - a);
    area += 0.5 * (a.x * b.y - b.x * a.y);
    lo = glm::min(lo, a);
    hi = glm::max(hi, a);
  }
  std::vector<Vec2> out;
  if (n < 3 || !(perim > 0)) return out;
  double h = perim / static_cast<double>(n);
  const double expected = std::abs(area) / (h * h * std::sqrt(3.0) / 2), most = 8.0 * static_cast<double>(n);
  if (expected > most) h *= std::sqrt(expected / most);
  const double rowStep = h * std::sqrt(3.0) / 2, clear = 0.6 * h;
  const double cols = std::floor((hi.x - lo.x) / h) + 1, rows = std::floor((hi.y - lo.y) / h) + 2;
  // The grid of cells stays bounded too: an outline far thinner than its
  // bounding box gets no points.
  if (!(cols * rows <= static_cast<double>(kMaxSweepPoints))) return out;
  const int nc = static_cast<int>(cols) + 1, nr = static_cast<int>(rows);
  std::vector<std::vector<size_t>> cells(static_cast<size_t>(nc) * static_cast<size_t>(nr));
  auto cellOf = [&](double v, double origin, int count) {
    return std::clamp(static_cast<int>(std::floor((v - origin) / h)), 0, count - 1);
  };
  for (size_t j = 0; j < n; ++j) {
    const Vec2 a = ring[j], b = ring[(j + 1) % n];
    for (int cy = cellOf(std::min(a.y, b.y) - clear, lo.y, nr); cy <= cellOf(std::max(a.y, b.y) + clear, lo.y, nr); ++cy)
      for (int cx = cellOf(std::min(a.x, b.x) - clear, lo.x, nc); cx <= cellOf(std::max(a.x, b.x) + clear, lo.x, nc); ++cx)
        cells[static_cast<size_t>(cy) * static_cast<size_t>(nc) + static_cast<size_t>(cx)].push_back(j);
  }
  std::vector<double> xs;
  for (int r = 1; lo.y + r * rowStep < hi.y; ++r) {
    const double y = lo.y + r * rowStep;
    xs.clear();
    for (size_t j = 0; j < n; ++j) {
      const Vec2 a = ring[j], b = ring[(j + 1) % n];
      if ((a.y > y) != (b.y > y)) xs.push_back(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
    }
    std::sort(xs.begin(), xs.end());
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      const double shift = r % 2 ? 0.5 * h : 0.0;
      for (double x = lo.x + shift + h * std::ceil((xs[k] - lo.x - shift) / h); x < xs[k + 1]; x += h) {
        const Vec2 q(x, y);
        bool near = false;
        for (size_t j : cells[static_cast<size_t>(cellOf(y, lo.y, nr)) * static_cast<size_t>(nc) +
                              static_cast<size_t>(cellOf(x, lo.x, nc))]) {
          const Vec2 a = ring[j], e = ring[(j + 1) % n] - a;
          const double t = std::clamp(glm::dot(q - a, e) / std::max(glm::dot(e, e), 1e-300), 0.0, 1.0);
          if (glm::length(q - (a + t * e)) < clear) {
            near = true;
            break;
          }
        }
        if (!near) out.push_back(q);
      }
    }
  }
  return out;
}

Vec2 rotate2(const Vec2& p, double a) {
  double c = std::cos(a), s = std::sin(a);
  return Vec2(c * p.x - s * p.y, s * p.x + c * p.y);
}

}  // namespace

size_t sweepPointCount(const Solid& sw) {
  size_t keys = sw.keys.size();
  size_t rings = keys > 1 ? (keys - 1) * static_cast<size_t>(sw.settings.between + 1) + 1 : keys;
  return rings * static_cast<size_t>(sw.settings.samples);
}

bool sweepSolid(const Scene& scene, int index, const SweepOptions& opts, Diagnostics& diags, PartMesh& out) {
  const Solid& sw = scene.solids[index];
  const Path& path = scene.paths[sw.path];
  const int n = sw.settings.samples;
  const int between = sw.settings.between;
  out.name = sw.name;
  out.solid = index;
  for (const Diagnostic& note : sw.trace) diags.pushContext(note);
  struct PopContext {
    Diagnostics& d;
    size_t k;
    ~PopContext() {
      for (size_t i = 0; i < k; ++i) d.popContext();
    }
  } pop{diags, sw.trace.size()};
  if (size_t count = sweepPointCount(sw); count > kMaxSweepPoints) {
    diags.error(sw.range,
                "part '" + sw.name + "' would have " + std::to_string(count) + " points; a sweep may have at most " +
                    std::to_string(kMaxSweepPoints),
                "lower its 'samples' or 'between', or use fewer keys");
    return false;
  }

  std::vector<std::vector<Vec2>> keyed;
  if (!sampleSections(scene, sw, keyed, diags)) return false;

  // Per-point channels and modifier channels, fitted through the keys.
  const size_t nk = sw.keys.size();
  std::vector<Channel> points(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    std::vector<Vec2> v(nk);
    for (size_t k = 0; k < nk; ++k) v[k] = keyed[k][static_cast<size_t>(j)];
    points[static_cast<size_t>(j)].build(v);
  }
  Channel scale, offset, twist;
  {
    std::vector<Vec2> sc(nk), of(nk), tw(nk);
    for (size_t k = 0; k < nk; ++k) {
      sc[k] = sw.keys[k].scale;
      of[k] = sw.keys[k].offset;
      tw[k] = Vec2(sw.keys[k].twist, 0);
    }
    scale.build(sc);
    offset.build(of);
    twist.build(tw);
  }

  // Stations: `between` sections between keys, evenly in arc length.
  ArcLength<Vec3> len(path.curve);
  std::vector<double> arcs;
  std::vector<size_t> stationKey;  // the key interval of each station
  std::vector<double> stationT;
  for (size_t k = 0; k + 1 < nk; ++k) {
    double s0 = len.at(sw.keys[k].segment, sw.keys[k].u);
    double s1 = len.at(sw.keys[k + 1].segment, sw.keys[k + 1].u);
    for (int j = 0; j <= between; ++j) {
      double t = double(j) / (between + 1);
      arcs.push_back(s0 + (s1 - s0) * t);
      stationKey.push_back(k);
      stationT.push_back(t);
    }
    if (k + 2 == nk) {
      arcs.push_back(s1);
      stationKey.push_back(k);
      stationT.push_back(1.0);
    }
  }
  for (size_t i = 1; i < arcs.size(); ++i) {
    if (arcs[i] - arcs[i - 1] <= 1e-9) {
      diags.error(sw.keys[stationKey[i]].range,
                  "part '" + sw.name + "' has no length between these keys: the path does not move there");
      return false;
    }
  }
  std::vector<Frame> frames =
      sweepFrames(path.curve, arcs, sw.settings.frame, sw.settings.hasUp ? &sw.settings.up : nullptr);

  // Rings: section point (x, y) -> P + x N + y B, after scale, twist, offset.
  const size_t rings = arcs.size();
  std::vector<std::vector<Vec2>> local(rings, std::vector<Vec2>(static_cast<size_t>(n)));
  Mesh& m = out.mesh;
  m.partNames = {sw.name};
  m.positions.reserve(rings * static_cast<size_t>(n) + 2);
  for (size_t r = 0; r < rings; ++r) {
    size_t k = stationKey[r];
    double t = stationT[r];
    Interpolation how = sw.settings.interpolation;
    Vec2 sc = scale.at(k, t, how), of = offset.at(k, t, how);
    double tw = twist.at(k, t, how).x;
    const Frame& f = frames[r];
    for (int j = 0; j < n; ++j) {
      Vec2 q = points[static_cast<size_t>(j)].at(k, t, how);
      q = rotate2(q * sc, tw) + of;
      local[r][static_cast<size_t>(j)] = q;
      m.positions.push_back(f.p + q.x * f.n + q.y * f.b);
    }
  }

  // Crimping: a point reaching past the centre of curvature, or rings crossing.
  double worstReach = 0, worstRadius = 0, worstRatio = 1.0;
  size_t worstRing = SIZE_MAX;
  bool crossing = false;
  for (size_t r = 0; r < rings; ++r) {
    int seg;
    double u;
    len.invert(arcs[r], seg, u);
    double kappa = curvature(path.curve, seg, u);
    const Frame& f = frames[r];
    Vec3 d2 = path.curve.d2(seg, u);
    Vec3 towards = d2 - glm::dot(d2, f.t) * f.t;
    bool curved = kappa > 1e-9 && glm::length(towards) > 1e-12;
    if (curved) towards = glm::normalize(towards);
    for (int j = 0; j < n; ++j) {
      const Vec3& p = m.positions[r * static_cast<size_t>(n) + static_cast<size_t>(j)];
      if (curved) {
        double reach = glm::dot(p - f.p, towards);
        if (reach * kappa >= worstRatio) {
          worstRatio = reach * kappa;
          worstReach = reach;
          worstRadius = 1 / kappa;
          worstRing = r;
        }
      }
      if (r + 1 < rings) {
        const Vec3& q = m.positions[(r + 1) * static_cast<size_t>(n) + static_cast<size_t>(j)];
        if (glm::dot(q - f.p, f.t) < 0 || glm::dot(p - frames[r + 1].p, frames[r + 1].t) > 0) {
          if (worstRing == SIZE_MAX) worstRing = r;
          crossing = true;
        }
      }
    }
  }
  if (worstRing != SIZE_MAX) {
    out.crimped = true;
    const Key& key = sw.keys[stationKey[worstRing] + (stationT[worstRing] > 0.5 ? 1 : 0)];
    std::string msg = "part '" + sw.name + "' crimps near this key: ";
    if (worstReach > 0)
      msg += "its section reaches " + fmt(worstReach) + " mm toward the centre of curvature, but the path's radius of curvature there is " +
             fmt(worstRadius) + " mm";
    else if (crossing)
      msg += "neighbouring rings of the sweep cross";
    Diagnostic d{opts.strict ? Diagnostic::Severity::Error : Diagnostic::Severity::Warning, key.range, msg,
                 "make the section smaller there, or bend the path more gently", {}};
    diags.add(d);
    if (opts.strict) return false;
  }

  // Quads between consecutive rings, CCW seen from outside: the rings run
  // counterclockwise in the (N, B) plane, so ring direction x T points out.
  auto quad = [&](int32_t a, int32_t b, int32_t c, int32_t d) {
    m.faceSizes.push_back(4);
    m.faceVerts.insert(m.faceVerts.end(), {a, b, c, d});
    m.facePart.push_back(0);
  };
  auto tri = [&](int32_t a, int32_t b, int32_t c) {
    m.faceSizes.push_back(3);
    m.faceVerts.insert(m.faceVerts.end(), {a, b, c});
    m.facePart.push_back(0);
  };
  auto vid = [n](size_t ring, int j) { return static_cast<int32_t>(ring * static_cast<size_t>(n) + static_cast<size_t>((j + n) % n)); };
  for (size_t r = 0; r + 1 < rings; ++r)
    for (int j = 0; j < n; ++j) quad(vid(r, j), vid(r, j + 1), vid(r + 1, j + 1), vid(r + 1, j));

  // Adds a ring of cap points (point(j) for j in 0..n-1) and stitches it to the
  // ring starting at `prevBase`, outward at either end; returns its base.
  auto capRing = [&](int32_t prevBase, bool atStart, const std::function<Vec3(int)>& point) {
    int32_t base = static_cast<int32_t>(m.positions.size());
    for (int j = 0; j < n; ++j) m.positions.push_back(point(j));
    for (int j = 0; j < n; ++j) {
      int32_t a = prevBase + j, b = prevBase + (j + 1) % n, cc = base + (j + 1) % n, d = base + j;
      if (atStart) quad(d, cc, b, a);
      else quad(a, b, cc, d);
    }
    return base;
  };
  // Closes the ring at `base` with a fan to one more point.
  auto capFan = [&](int32_t base, bool atStart, const Vec3& centre) {
    int32_t c = static_cast<int32_t>(m.positions.size());
    m.positions.push_back(centre);
    for (int j = 0; j < n; ++j) {
      if (atStart) tri(c, base + (j + 1) % n, base + j);
      else tri(base + j, base + (j + 1) % n, c);
    }
  };

  // Caps.
  auto capEnd = [&](bool atStart) {
    CapStyle style = atStart ? sw.settings.capStart : sw.settings.capEnd;
    size_t ring = atStart ? 0 : rings - 1;
    const Frame& f = frames[ring];
    if (style == CapStyle::None) return true;
    const double rim = atStart ? sw.settings.capStartRadius : sw.settings.capEndRadius;
    std::vector<Vec2> top = local[ring];  // the outline the flat part closes
    int32_t topBase = static_cast<int32_t>(ring * static_cast<size_t>(n));
    Vec3 lift(0);
    if (style == CapStyle::Round && rim > 0) {
      // A rounded rim: the outline moves inward along its normal and up along the
      // tangent on a quarter circle of radius `rim`, then closes flat.
      std::vector<Vec2> inward(static_cast<size_t>(n));
      for (int j = 0; j < n; ++j) {
        Vec2 t = local[ring][static_cast<size_t>((j + 1) % n)] - local[ring][static_cast<size_t>((j + n - 1) % n)];
        double l = glm::length(t);
        inward[static_cast<size_t>(j)] = l > 0 ? Vec2(-t.y, t.x) / l : Vec2(0);
      }
      Vec3 dir = atStart ? -f.t : f.t;
      const int kr = opts.roundCapRings;
      int32_t prevBase = topBase;
      for (int i = 1; i <= kr; ++i) {
        double phi = (kPi / 2) * i / kr;
        prevBase = capRing(prevBase, atStart, [&](int j) {
          Vec2 q = local[ring][static_cast<size_t>(j)] + inward[static_cast<size_t>(j)] * (rim * (1 - std::cos(phi)));
          if (i == kr) top[static_cast<size_t>(j)] = q;
          return f.p + q.x * f.n + q.y * f.b + dir * (rim * std::sin(phi));
        });
      }
      topBase = prevBase;
      lift = dir * rim;
      style = CapStyle::Flat;
    }
    if (style == CapStyle::Flat && starShaped(top)) {
      // Concentric rings toward the centroid, spaced like the ring's points, then
      // a fan: well-shaped faces that subdivide cleanly.
      Vec2 c(0);
      for (const Vec2& q : top) c += q;
      c /= double(n);
      double radius = 0, perim = 0;
      for (int j = 0; j < n; ++j) {
        radius += glm::length(top[static_cast<size_t>(j)] - c) / n;
        perim += glm::length(top[static_cast<size_t>((j + 1) % n)] - top[static_cast<size_t>(j)]);
      }
      int kr = std::clamp(static_cast<int>(std::lround(radius / (perim / n))), 1, 64);
      int32_t prevBase = topBase;
      for (int i = 1; i < kr; ++i) {
        double scaleDown = 1.0 - double(i) / kr;
        prevBase = capRing(prevBase, atStart, [&](int j) {
          Vec2 q = c + (top[static_cast<size_t>(j)] - c) * scaleDown;
          return f.p + q.x * f.n + q.y * f.b + lift;
        });
      }
      capFan(prevBase, atStart, f.p + c.x * f.n + c.y * f.b + lift);
      return true;
    }
    if (style == CapStyle::Flat) {
      // Points inside the outline, so that the faces are well shaped: a
      // triangulation of the outline alone is long slivers, which fold when
      // the surface is faired and smoothed.
      const std::vector<Vec2> inner = capLattice(top);
      std::vector<std::array<int, 3>> tris;
      if (!triangulatePolygon(top, tris, inner)) {
        diags.error(sw.keys[atStart ? 0 : nk - 1].range,
                    "part '" + sw.name + "' cannot be capped flat here: its section crosses itself or repeats a point",
                    "fix the section, or use 'cap round'");
        return false;
      }
      const int32_t innerBase = static_cast<int32_t>(m.positions.size());
      for (const Vec2& q : inner) m.positions.push_back(f.p + q.x * f.n + q.y * f.b + lift);
      auto at = [&](int i) { return i < n ? topBase + i : innerBase + (i - n); };
      for (const auto& t : tris) {
        if (atStart) tri(at(t[0]), at(t[2]), at(t[1]));
        else tri(at(t[0]), at(t[1]), at(t[2]));
      }
      return true;
    }
    // Round: rings shrinking toward the centroid on a quarter circle, then an apex.
    Vec2 c(0);
    for (const Vec2& q : local[ring]) c += q;
    c /= double(n);
    double radius = 0;
    for (const Vec2& q : local[ring]) radius += glm::length(q - c);
    radius /= n;
    Vec3 dir = atStart ? -f.t : f.t;
    const int kr = opts.roundCapRings;
    int32_t prevBase = static_cast<int32_t>(ring * static_cast<size_t>(n));
    for (int i = 1; i <= kr; ++i) {
      double phi = (kPi / 2) * i / (kr + 1);
      prevBase = capRing(prevBase, atStart, [&](int j) {
        Vec2 q = c + (local[ring][static_cast<size_t>(j)] - c) * std::cos(phi);
        return f.p + q.x * f.n + q.y * f.b + dir * (radius * std::sin(phi));
      });
    }
    capFan(prevBase, atStart, f.p + c.x * f.n + c.y * f.b + dir * radius);
    return true;
  };
  return capEnd(true) && capEnd(false);
}

std::vector<PartMesh> sweepAll(const Scene& scene, const SweepOptions& opts, Diagnostics& diags) {
  std::vector<PartMesh> out;
  for (size_t i = 0; i < scene.solids.size(); ++i) {
    if (scene.solids[i].kind != Solid::Kind::Sweep) continue;
    PartMesh pm;
    if (!sweepSolid(scene, static_cast<int>(i), opts, diags, pm)) return {};
    out.push_back(std::move(pm));
  }
  return out;
}

}  // namespace pinna
