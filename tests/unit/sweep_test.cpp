#include <cmath>

#include "pinna/kernel.hpp"
#include "pinna/sweep.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

BezierChain<Vec3> oneSegment() {
  BezierChain<Vec3> c;
  c.points = {Vec3(0, 0, 0), Vec3(1, 2, 0), Vec3(3, 3, 1), Vec3(4, 0, 2)};
  return c;
}

TEST(Bezier, ValuesAndDerivativesMatchClosedForms) {
  BezierChain<Vec3> c = oneSegment();
  const auto& P = c.points;
  for (double u : {0.0, 0.2, 0.5, 0.9, 1.0}) {
    double v = 1 - u;
    Vec3 b = v * v * v * P[0] + 3 * v * v * u * P[1] + 3 * v * u * u * P[2] + u * u * u * P[3];
    EXPECT_NEAR(glm::length(c.eval(0, u) - b), 0, 1e-12);
    // d/du of the Bernstein form, and its second derivative, by hand.
    Vec3 d1 = -3 * v * v * P[0] + (3 * v * v - 6 * u * v) * P[1] + (6 * u * v - 3 * u * u) * P[2] + 3 * u * u * P[3];
    Vec3 d2 = 6 * v * P[0] + (-12 * v + 6 * u) * P[1] + (6 * v - 12 * u) * P[2] + 6 * u * P[3];
    EXPECT_NEAR(glm::length(c.d1(0, u) - d1), 0, 1e-12);
    EXPECT_NEAR(glm::length(c.d2(0, u) - d2), 0, 1e-12);
  }
}

TEST(Bezier, ArcLengthAndItsInverse) {
  BezierChain<Vec3> c = oneSegment();
  ArcLength<Vec3> len(c);
  double poly = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) poly += glm::length(c.eval(0, double(i + 1) / n) - c.eval(0, double(i) / n));
  EXPECT_NEAR(len.total(), poly, 1e-7 * poly);
  for (double s : {0.0, 0.3, 1.7, 4.2, len.total()}) {
    int seg;
    double u;
    len.invert(s, seg, u);
    EXPECT_NEAR(len.at(seg, u), s, 1e-9);
  }
  // A straight segment with controls at thirds has its chord as length.
  BezierChain<Vec3> line;
  line.points = {Vec3(0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(3, 0, 0)};
  EXPECT_NEAR(ArcLength<Vec3>(line).total(), 3, 1e-12);
}

TEST(Bezier, CurvatureMatchesClosedForm) {
  // The parabola y = x^2 for x in [-1, 1], a quadratic raised to a cubic, with
  // x = 2u - 1: its curvature is 2 / (1 + 4 x^2)^(3/2).
  BezierChain<Vec3> c;
  Vec3 p0(-1, 1, 0), q(0, -1, 0), p2(1, 1, 0);
  c.points = {p0, p0 + (2.0 / 3) * (q - p0), p2 + (2.0 / 3) * (q - p2), p2};
  for (double u : {0.0, 0.1, 0.3, 0.5, 0.8, 1.0}) {
    double x = 2 * u - 1;
    EXPECT_NEAR(c.eval(0, u).y, x * x, 1e-12);
    EXPECT_NEAR(curvature(c, 0, u), 2 / std::pow(1 + 4 * x * x, 1.5), 1e-12);
  }
  BezierChain<Vec3> line;
  line.points = {Vec3(0), Vec3(1, 1, 1), Vec3(2, 2, 2), Vec3(3, 3, 3)};
  EXPECT_NEAR(curvature(line, 0, 0.3), 0, 1e-12);
}

Scene sceneOf(const std::string& src) {
  Diagnostics d;
  Scene s = test::evalString(src, d);
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  return s;
}

const char* kOvals = R"(
section wide {
  start (6, 0)
  anchor right
  curve (6, 1), (1, 2), (0, 2)
  anchor top
  curve (-3, 2), (-6, 1), (-6, 0)
  curve (-6, -1), (-3, -2), (0, -2)
  curve (1, -2), (6, -1), (6, 0)
}
section backwards {
  start (2, 0)
  curve (2, -1), (1, -3), (0, -3)
  curve (-1, -3), (-2, -1), (-2, 0)
  curve (-2, 1), (-1, 3), (0, 3)
  anchor top
  curve (1, 3), (2, 1), (2, 0)
  anchor right
}
path p {
  start (0, 0, 0)
  line (0, 0, 10)
}
part k = sweep p {
  samples 64
  key 0 wide
  key 1 backwards
}
)";

TEST(Sampling, EvenInArcLengthWithinOnePercent) {
  Scene s = sceneOf(std::string(kOvals) + "part plain = sweep p {\n samples 200\n key 0 wide\n key 1 wide\n}\n");
  // `wide` has anchors; sample a copy without them: the whole outline is one span.
  Scene noAnchors = s;
  noAnchors.sections[0].anchors.clear();
  std::vector<std::vector<Vec2>> out;
  Diagnostics d;
  ASSERT_TRUE(sampleSections(noAnchors, noAnchors.solids[1], out, d));
  ASSERT_EQ(out[0].size(), 200u);
  std::vector<double> gaps;
  double mean = 0;
  for (size_t i = 0; i < 200; ++i) {
    gaps.push_back(glm::length(out[0][(i + 1) % 200] - out[0][i]));
    mean += gaps.back() / 200;
  }
  for (double g : gaps) EXPECT_NEAR(g, mean, 0.01 * mean);
}

TEST(Sampling, AnchorsLineUpAndOrientationIsShared) {
  Scene s = sceneOf(kOvals);
  std::vector<std::vector<Vec2>> out;
  Diagnostics d;
  ASSERT_TRUE(sampleSections(s, s.solids[0], out, d)) << d.formatBrief();
  ASSERT_EQ(out.size(), 2u);
  // Both start at anchor 'right' and share the index of anchor 'top'.
  EXPECT_NEAR(glm::length(out[0][0] - Vec2(6, 0)), 0, 1e-9);
  EXPECT_NEAR(glm::length(out[1][0] - Vec2(2, 0)), 0, 1e-9);
  size_t topA = 0, topB = 0;
  for (size_t i = 0; i < 64; ++i) {
    if (glm::length(out[0][i] - Vec2(0, 2)) < 1e-9) topA = i;
    if (glm::length(out[1][i] - Vec2(0, 3)) < 1e-9) topB = i;
  }
  EXPECT_GT(topA, 0u);
  EXPECT_EQ(topA, topB);
  // Both run counterclockwise, though 'backwards' is written clockwise.
  for (const auto& ring : out) {
    double area = 0;
    for (size_t i = 0; i < ring.size(); ++i) {
      const Vec2& a = ring[i];
      const Vec2& b = ring[(i + 1) % ring.size()];
      area += a.x * b.y - b.x * a.y;
    }
    EXPECT_GT(area, 0);
  }
}

TEST(Interpolation, MarriottIsG1AndPassesThroughKeys) {
  std::vector<Vec3> s = {Vec3(0, 0, 0), Vec3(2, 1, 1), Vec3(3, -1, 2), Vec3(5, 0, 3)};
  std::vector<Vec3> c1, c2;
  marriottControls(s, c1, c2);
  ASSERT_EQ(c1.size(), 3u);
  EXPECT_NEAR(glm::length(c1[0] - (s[0] + 0.25 * (s[1] - s[0]))), 0, 1e-12);
  EXPECT_NEAR(glm::length(c2[2] - (s[3] + 0.25 * (s[2] - s[3]))), 0, 1e-12);
  for (int i = 1; i < 3; ++i) {
    Vec3 in = s[i] - c2[i - 1], out = c1[i] - s[i];
    EXPECT_NEAR(glm::length(glm::cross(glm::normalize(in), glm::normalize(out))), 0, 1e-12) << i;
    EXPECT_GT(glm::dot(in, out), 0);
    // Parallel to E1 - E2, as the thesis constructs it.
    Vec3 e1 = s[i - 1] + 1.25 * (s[i] - s[i - 1]), e2 = s[i + 1] + 1.25 * (s[i] - s[i + 1]);
    EXPECT_NEAR(glm::length(glm::cross(glm::normalize(out), glm::normalize(e1 - e2))), 0, 1e-12);
  }
}

TEST(Interpolation, RingsAtKeysAreTheKeyedSections) {
  for (const char* how : {"linear", "marriott"}) {
    Scene s = sceneOf(std::string(kOvals) + "part q = sweep p {\n samples 32\n between 5\n interpolate " + how +
                      "\n cap none\n key 0 wide\n key 0.4 wide scale 2 twist 30 deg\n key 1 wide scale (1, 0.5) "
                      "offset (1, 0)\n}\n");
    const Solid& q = s.solids[1];
    PartMesh pm;
    Diagnostics d;
    ASSERT_TRUE(sweepSolid(s, 1, SweepOptions{}, d, pm)) << d.formatBrief();
    std::vector<std::vector<Vec2>> keyed;
    ASSERT_TRUE(sampleSections(s, q, keyed, d));
    // Rings 0, 6 and 12 are at the keys; the path is the z axis, so the frame is
    // constant and points map to x N + y B.
    std::vector<Frame> f = sweepFrames(s.paths[0].curve, {0.0}, FrameMethod::Rmf, nullptr);
    for (int k = 0; k < 3; ++k) {
      const Key& key = q.keys[static_cast<size_t>(k)];
      for (int j = 0; j < 32; ++j) {
        Vec2 a = keyed[static_cast<size_t>(k)][static_cast<size_t>(j)] * key.scale;
        double c = std::cos(key.twist), sn = std::sin(key.twist);
        Vec2 want = Vec2(c * a.x - sn * a.y, sn * a.x + c * a.y) + key.offset;
        Vec3 p = pm.mesh.positions[static_cast<size_t>(k * 6 * 32 + j)];
        Vec2 got(glm::dot(p, f[0].n), glm::dot(p, f[0].b));
        EXPECT_NEAR(glm::length(got - want), 0, 1e-9) << how << " key " << k << " point " << j;
      }
    }
  }
}

// A circular helix of radius a and pitch 2 pi b, as Hermite cubics with exact tangents.
BezierChain<Vec3> helixChain(double a, double b, int segments, double turns) {
  BezierChain<Vec3> c;
  auto p = [&](double t) { return Vec3(a * std::cos(t), a * std::sin(t), b * t); };
  auto d = [&](double t) { return Vec3(-a * std::sin(t), a * std::cos(t), b); };
  double h = 2 * kPi * turns / segments;
  c.points.push_back(p(0));
  for (int i = 0; i < segments; ++i) {
    double t0 = i * h, t1 = (i + 1) * h;
    c.points.push_back(p(t0) + d(t0) * (h / 3));
    c.points.push_back(p(t1) - d(t1) * (h / 3));
    c.points.push_back(p(t1));
  }
  return c;
}

TEST(Frames, RmfOnAHelixMatchesTheAnalyticFrame) {
  const double a = 10, b = 4;
  BezierChain<Vec3> c = helixChain(a, b, 64, 2);
  ArcLength<Vec3> len(c);
  std::vector<double> arcs;
  for (int i = 0; i <= 64; ++i) arcs.push_back(len.total() * i / 64);
  std::vector<Frame> f = sweepFrames(c, arcs, FrameMethod::Rmf, nullptr);
  // The RMF turns against the Frenet frame at the rate of the torsion:
  // angle(s) = -tau s, tau = b / (a^2 + b^2).
  const double tau = b / (a * a + b * b), speed = std::sqrt(a * a + b * b);
  for (size_t i = 0; i < arcs.size(); ++i) {
    double t = arcs[i] / speed;
    Vec3 T = glm::normalize(Vec3(-a * std::sin(t), a * std::cos(t), b));
    Vec3 N(-std::cos(t), -std::sin(t), 0);  // the Frenet normal
    Vec3 B = glm::cross(T, N);
    double want = -tau * arcs[i];
    double got = std::atan2(glm::dot(f[i].n, B), glm::dot(f[i].n, N));
    double diff = std::remainder(got - want, 2 * kPi);
    EXPECT_NEAR(diff, 0, 1e-4) << "station " << i;
    EXPECT_NEAR(glm::length(f[i].t - T), 0, 1e-4);
  }
}

TEST(Frames, RmfNeverFlipsButFrenetDoesThroughAnInflection) {
  // A bend, a straight run, and an S-bend with an inflection in its middle.
  BezierChain<Vec3> c;
  c.points = {Vec3(0, 0, 0),  Vec3(5, 0, 0),   Vec3(10, 5, 0),  Vec3(10, 10, 0), Vec3(10, 15, 0), Vec3(10, 20, 0),
              Vec3(10, 25, 0), Vec3(10, 30, 0), Vec3(20, 30, 1), Vec3(20, 40, 2), Vec3(20, 50, 3), Vec3(10, 50, 4),
              Vec3(10, 60, 5)};
  ArcLength<Vec3> len(c);
  std::vector<double> arcs;
  for (int i = 0; i <= 400; ++i) arcs.push_back(len.total() * i / 400);
  auto worstTurn = [&](FrameMethod m) {
    std::vector<Frame> f = sweepFrames(c, arcs, m, nullptr);
    double worst = 1;
    for (size_t i = 1; i < f.size(); ++i) worst = std::min(worst, glm::dot(f[i].n, f[i - 1].n));
    return worst;
  };
  EXPECT_GT(worstTurn(FrameMethod::Rmf), std::cos(5 * kPi / 180));
  EXPECT_LT(worstTurn(FrameMethod::Frenet), std::cos(90 * kPi / 180));
}

TEST(Sweep, TorusVolumeWithinHalfAPercent) {
  const double R = 20, r = 4, k = 0.5522847498;
  std::ostringstream src;
  src << "path ring {\n start (" << R << ", 0, 0)\n";
  // Four quarter circles in the xy plane.
  double pts[4][2] = {{0, R}, {-R, 0}, {0, -R}, {R, 0}};
  double prev[2] = {R, 0};
  for (auto& q : pts) {
    src << " curve (" << prev[0] - k * prev[1] << ", " << prev[1] + k * prev[0] << ", 0), (" << q[0] + k * q[1]
        << ", " << q[1] - k * q[0] << ", 0), (" << q[0] << ", " << q[1] << ", 0)\n";
    prev[0] = q[0], prev[1] = q[1];
  }
  src << "}\nsection disc {\n start (" << r << ", 0)\n";
  src << " curve (" << r << ", " << k * r << "), (" << k * r << ", " << r << "), (0, " << r << ")\n";
  src << " smooth (" << -r << ", " << k * r << "), (" << -r << ", 0)\n";
  src << " smooth (" << -k * r << ", " << -r << "), (0, " << -r << ")\n";
  src << " smooth (" << r << ", " << -k * r << "), (" << r << ", 0)\n}\n";
  src << "part torus = sweep ring {\n samples 256\n between 49\n up (0, 0, 1)\n cap flat\n"
         " key 0 disc\n key 1 disc\n key 2 disc\n key 3 disc\n key 4 disc\n}\n";
  Scene s = sceneOf(src.str());
  PartMesh pm;
  Diagnostics d;
  ASSERT_TRUE(sweepSolid(s, 0, SweepOptions{}, d, pm)) << d.formatBrief();
  EXPECT_EQ(d.warningCount(), 0u) << d.formatBrief();
  MeshStats st = meshStats(pm.mesh);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
  double want = 2 * kPi * kPi * R * r * r;
  EXPECT_NEAR(st.volume, want, 0.005 * want);
}

TEST(Sweep, TightSweepIsReportedAsCrimped) {
  std::string src = test::kTightBend;
  Scene s = sceneOf(src);
  PartMesh pm;
  Diagnostics d;
  ASSERT_TRUE(sweepSolid(s, 0, SweepOptions{}, d, pm));
  EXPECT_TRUE(pm.crimped);
  EXPECT_TRUE(selfIntersects(pm.mesh));  // what the warning is about
  ASSERT_EQ(d.warningCount(), 1u) << d.formatBrief();
  EXPECT_NE(d.all()[0].message.find("part 'tight' crimps near this key"), std::string::npos) << d.formatBrief();
  EXPECT_EQ(d.all()[0].range.begin.line, 12u);
  EXPECT_EQ(d.all()[0].hint, "make the section smaller there, or bend the path more gently");
  SweepOptions strict;
  strict.strict = true;
  Diagnostics d2;
  EXPECT_FALSE(sweepSolid(s, 0, strict, d2, pm));
  EXPECT_TRUE(d2.hasErrors());
}

// A hook-shaped (concave) outline, scaled, swept 5 mm up and capped flat.
std::string hookSweep(const std::string& settings, double scale = 1) {
  return "section hook {\n  start (0, 0)\n  line (6, 0)\n  line (6, 6)\n  line (4, 6)\n  line (4, 2)\n"
         "  line (2, 2)\n  curve (2, 5), (3, 7), (0, 8)\n  line (0, 0)\n  scale " + std::to_string(scale) +
         "\n}\npath p {\n  start (0, 0, 0)\n  line (0, 0, 5)\n}\npart k = sweep p {\n  " + settings +
         "\n  cap flat\n  key 0 hook\n  key 1 hook\n}\n";
}

TEST(Sweep, ConcaveFlatCapsAreRealTriangulations) {
  Scene s = sceneOf(hookSweep("samples 80"));
  PartMesh pm;
  Diagnostics d;
  ASSERT_TRUE(sweepSolid(s, 0, SweepOptions{}, d, pm)) << d.formatBrief();
  MeshStats st = meshStats(pm.mesh);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
  EXPECT_EQ(st.degenerateFaces, 0u);
  EXPECT_FALSE(selfIntersects(pm.mesh));
  // The hook's area times the height: caps that crossed themselves would change it.
  double area = 0;
  std::vector<std::vector<Vec2>> ring;
  ASSERT_TRUE(sampleSections(s, s.solids[0], ring, d));
  for (size_t i = 0; i < ring[0].size(); ++i) {
    const Vec2& a = ring[0][i];
    const Vec2& b = ring[0][(i + 1) % ring[0].size()];
    area += 0.5 * (a.x * b.y - b.x * a.y);
  }
  EXPECT_NEAR(st.volume, area * 5, 1e-6 * area * 5);
  // The caps are well shaped: points inside the outline, spaced like the
  // ring's, keep every angle of their faces above 20 degrees. The outline's
  // points alone made faces as thin as 8 degrees here; thin faces on the
  // floor of a cut fold once the cut is faired and smoothed.
  double smallest = 180;
  int capFaces = 0;
  size_t at = 0;
  for (int32_t k : pm.mesh.faceSizes) {
    std::vector<Vec3> f;
    for (int32_t i = 0; i < k; ++i) f.push_back(pm.mesh.positions[static_cast<size_t>(pm.mesh.faceVerts[at + static_cast<size_t>(i)])]);
    at += static_cast<size_t>(k);
    bool cap = true;
    for (const Vec3& q : f) cap = cap && std::abs(q.z - f[0].z) < 1e-9;
    if (!cap) continue;
    ++capFaces;
    for (size_t i = 0; i < f.size(); ++i) {
      Vec3 u = f[(i + 1) % f.size()] - f[i], v = f[(i + f.size() - 1) % f.size()] - f[i];
      smallest = std::min(smallest, std::acos(glm::dot(u, v) / (glm::length(u) * glm::length(v))) * 180 / kPi);
    }
  }
  EXPECT_GT(capFaces, 2 * (80 - 2));
  EXPECT_GT(smallest, 20.0);
}

// A flat cap's points stay bounded by its ring: a wide concave outline
// sampled finely (4096 points round a hook 120 mm across) gets a coarser
// lattice inside it, at most about 8 points for each of the ring's. At the
// ring's own spacing the lattice would pass the sweep's limit of points, and
// the cap went back to the outline's slivers (no point inside).
TEST(Sweep, AFineWideFlatCapStaysBoundedByItsRing) {
  Scene s = sceneOf(hookSweep("samples 4096\n  between 0", 20));
  PartMesh pm;
  Diagnostics d;
  ASSERT_TRUE(sweepSolid(s, 0, SweepOptions{}, d, pm)) << d.formatBrief();
  const size_t ring = 4096, inside = pm.mesh.positions.size() - 2 * ring;
  EXPECT_GT(inside, 2 * ring);           // the caps have points inside
  EXPECT_LE(inside, 2 * 9 * ring);       // but about 8 per ring point at most
  MeshStats st = meshStats(pm.mesh);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
}

TEST(Sweep, EveryPartOfEveryModelIsClosedAndManifold) {
  int checked = 0;
  test::forEachModel([&](const std::string& path, const Scene& s, Diagnostics& d) {
    std::vector<PartMesh> parts = sweepAll(s, SweepOptions{}, d);
    ASSERT_FALSE(d.hasErrors()) << path << "\n" << d.formatBrief();
    EXPECT_EQ(d.warningCount(), 0u) << path << "\n" << d.formatBrief();
    for (const PartMesh& pm : parts) {
      MeshStats st = meshStats(pm.mesh);
      EXPECT_TRUE(st.closed()) << path << " " << pm.name;
      EXPECT_TRUE(st.manifold()) << path << " " << pm.name;
      EXPECT_EQ(st.components, 1u) << pm.name;
      EXPECT_GT(st.volume, 0) << pm.name << " is inside out";
      EXPECT_FALSE(pm.crimped) << pm.name;
      EXPECT_FALSE(selfIntersects(pm.mesh)) << path << " " << pm.name;
      ++checked;
    }
  });
  EXPECT_GE(checked, 9);
}

}  // namespace
}  // namespace pinna
