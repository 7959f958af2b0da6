// The join stage: union, blend, difference, smooth, and the build of every model.
#include <algorithm>
#include <array>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <set>

#include "pinna/build.hpp"
#include "pinna/kernel.hpp"
#include "pinna/smooth.hpp"
#include "pinna/sweep.hpp"
#include "../support/process.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

// Two cylinders of radius r and length 2h crossing at right angles through
// each other's axes, with the given caps and join.
std::string crossing(double r, double h, const std::string& cap, const std::string& exportExpr) {
  std::ostringstream s;
  s << test::kDisc << "path xa {\n start (" << -h << ", 0, 0)\n line (" << h << ", 0, 0)\n}\n"
    << "path za {\n start (0, 0, " << -h << ")\n line (0, 0, " << h << ")\n}\n"
    << "part a = sweep xa {\n samples 128\n between 40\n up (0, 0, 1)\n cap " << cap << "\n key 0 disc(" << r
    << ")\n key 1 disc(" << r << ")\n}\n"
    << "part b = sweep za {\n samples 128\n between 40\n up (0, 1, 0)\n cap " << cap << "\n key 0 disc(" << r
    << ")\n key 1 disc(" << r << ")\n}\n"
    << "export " << exportExpr << "\n";
  return s.str();
}

std::vector<ExportNode> build(const std::string& src, Diagnostics& d, Quality q = Quality::Final) {
  Scene s = test::evalString(src, d);
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  BuildOptions o;
  o.quality = q;
  return buildScene(s, o, d);
}

TEST(Join, UnionOfCrossingCylindersHasTheSteinmetzVolume) {
  const double r = 4, h = 12;
  Diagnostics d;
  std::vector<ExportNode> out = build(crossing(r, h, "flat", "union(a, b)"), d);
  ASSERT_EQ(out.size(), 1u) << d.formatBrief();
  MeshStats st = meshStats(out[0].mesh);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
  EXPECT_EQ(st.components, 1u);
  // (Equal cylinders with crossing axes touch tangentially at two points of
  // the intersection curve, so this union has needle faces there: it is not
  // checked for self-intersection. The blend tests below are.)
  // V1 + V2 - V∩, with V∩ the Steinmetz solid 16 r^3 / 3.
  double cyl = kPi * r * r * 2 * h, steinmetz = 16.0 / 3.0 * r * r * r;
  double want = 2 * cyl - steinmetz;
  EXPECT_NEAR(st.volume, want, 0.01 * want);
  // Each face kept its part.
  std::set<PartId> parts(out[0].mesh.facePart.begin(), out[0].mesh.facePart.end());
  EXPECT_EQ(parts, (std::set<PartId>{0, 1}));
  EXPECT_EQ(out[0].mesh.partNames, (std::vector<std::string>{"a", "b"}));
}

// An axis-aligned box from `lo` to `hi`, its quads facing out.
Mesh box(Vec3 lo, Vec3 hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.positions.emplace_back(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
  const int32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faceSizes.push_back(4);
    m.faceVerts.insert(m.faceVerts.end(), q, q + 4);
  }
  m.facePart.assign(6, 0);
  m.partNames = {"box"};
  return m;
}

TEST(Join, AnInputThatCrossesItselfWhereTheSolidsMeetIsRefused) {
  // Two overlapping boxes in one mesh cross each other (the first's top the
  // second's side along x = 1, z = 2); a rod along that line meets both
  // faces there. Whether or not the input is marked checked, the join
  // refuses it — with CGAL's self-intersection error where it looks (an
  // unchecked input), else with an exception from its retriangulation,
  // which the build turns into a diagnostic — and never joins it. (Which of
  // the two reports it is CGAL's business; the build checks every sweep
  // before joining, so a checked input is a clean one.)
  Mesh twoBoxes = box(Vec3(0), Vec3(2));
  twoBoxes.append(box(Vec3(1), Vec3(3)));
  ASSERT_EQ(checkSolid(twoBoxes), SolidProblem::SelfIntersecting);
  Mesh rod = box(Vec3(0.9, -1, 1.9), Vec3(1.1, 4, 2.1));
  for (const std::vector<bool>& checked : {std::vector<bool>{true, false}, std::vector<bool>{}, std::vector<bool>{true, true}}) {
    Mesh out;
    std::vector<SeamSegment> seam;
    JoinResult jr;
    bool joined = true;
    try {
      joined = joinSolids(false, {&rod, &twoBoxes}, out, seam, jr, checked);
      EXPECT_EQ(jr.error, "a solid intersects itself where the two meet");
    } catch (const std::exception&) {
      joined = false;
    }
    EXPECT_FALSE(joined);
  }
  // The rod alone, checked or not, unites with a clean box.
  Mesh one = box(Vec3(0), Vec3(2)), out;
  std::vector<SeamSegment> seam;
  JoinResult jr;
  EXPECT_TRUE(joinSolids(false, {&rod, &one}, out, seam, jr, {true, true})) << jr.error;
  EXPECT_TRUE(meshStats(out).closed());
  EXPECT_NEAR(meshStats(out).volume, 8 + 0.2 * 5 * 0.2 - 0.2 * 2 * 0.1, 1e-6);
}

TEST(Join, AChainOfJoinsGivenTheExactResultIsRoundedOnlyAtItsEnd) {
  // Three boxes, two of them turned so their crossings are not doubles. The
  // union of all three in one join folds exactly and rounds once; the same
  // union as a chain, the second join given the first's exact result, must
  // be the same mesh to the bit.
  Mat4 turn = glm::rotate(Mat4(1.0), 0.7, Vec3(0.3, 1, 0.2));
  Mat4 tilt = glm::rotate(Mat4(1.0), -1.1, Vec3(1, 0.4, -0.5));
  Mesh a = box(Vec3(0), Vec3(2)), b = transformed(box(Vec3(0.5), Vec3(2.5)), turn),
       c = transformed(box(Vec3(-0.5, 1, 0.2), Vec3(1.5, 3, 2.4)), tilt);
  Mesh once, first, chained;
  std::vector<SeamSegment> seam;
  JoinResult all, r1, r2;
  ASSERT_TRUE(joinSolids(false, {&a, &b, &c}, once, seam, all, {true, true, true})) << all.error;
  ASSERT_TRUE(joinSolids(false, {&a, &b}, first, seam, r1, {true, true})) << r1.error;
  ASSERT_TRUE(r1.exact);
  ASSERT_TRUE(joinSolids(false, {&first, &c}, chained, seam, r2, {false, true}, {r1.exact.get(), nullptr})) << r2.error;
  ASSERT_EQ(chained.positions.size(), once.positions.size());
  for (size_t i = 0; i < once.positions.size(); ++i) ASSERT_EQ(chained.positions[i], once.positions[i]) << i;
  EXPECT_EQ(chained.faceVerts, once.faceVerts);
  EXPECT_EQ(chained.facePart, once.facePart);
  EXPECT_TRUE(meshStats(chained).closed());
}

TEST(Join, AJoinThatOnlyAnotherJoinTakesSkipsItsRoundingAndSeamAndChangesNothing) {
  // The same chain as above, its first join asked for neither the rounded
  // mesh nor the seam's points: it hands on the part names, the exact result
  // and whether each input met the rest, and the chain's end is the same.
  Mat4 turn = glm::rotate(Mat4(1.0), 0.7, Vec3(0.3, 1, 0.2));
  Mesh a = box(Vec3(0), Vec3(2)), b = transformed(box(Vec3(0.5), Vec3(2.5)), turn),
       c = transformed(box(Vec3(-0.5, 1, 0.2), Vec3(1.5, 3, 2.4)), turn);
  a.partNames = {"a"}, b.partNames = {"b"}, c.partNames = {"c"};
  Mesh fullFirst, bareFirst, fullEnd, bareEnd;
  std::vector<SeamSegment> fullSeam, bareSeam;
  JoinResult full1, bare1, full2, bare2;
  ASSERT_TRUE(joinSolids(false, {&a, &b}, fullFirst, fullSeam, full1, {true, true})) << full1.error;
  ASSERT_TRUE(joinSolids(false, {&a, &b}, bareFirst, bareSeam, bare1, {true, true}, {}, JoinWants{false, false}))
      << bare1.error;
  EXPECT_FALSE(fullFirst.positions.empty());
  EXPECT_FALSE(fullSeam.empty());
  EXPECT_TRUE(bareFirst.positions.empty());
  EXPECT_TRUE(bareFirst.faceVerts.empty());
  EXPECT_TRUE(bareSeam.empty());
  EXPECT_EQ(bareFirst.partNames, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(bare1.touched, full1.touched);
  EXPECT_EQ(bare1.separate, full1.separate);
  ASSERT_TRUE(bare1.exact);
  ASSERT_TRUE(joinSolids(false, {&fullFirst, &c}, fullEnd, fullSeam, full2, {false, true}, {full1.exact.get(), nullptr}))
      << full2.error;
  ASSERT_TRUE(joinSolids(false, {&bareFirst, &c}, bareEnd, bareSeam, bare2, {false, true}, {bare1.exact.get(), nullptr}))
      << bare2.error;
  ASSERT_EQ(bareEnd.positions.size(), fullEnd.positions.size());
  for (size_t i = 0; i < fullEnd.positions.size(); ++i) ASSERT_EQ(bareEnd.positions[i], fullEnd.positions[i]) << i;
  EXPECT_EQ(bareEnd.faceVerts, fullEnd.faceVerts);
  EXPECT_EQ(bareEnd.facePart, fullEnd.facePart);
  EXPECT_EQ(bareEnd.partNames, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_FALSE(bareSeam.empty());  // the second join was asked for its seam
  EXPECT_TRUE(meshStats(bareEnd).closed());
}

TEST(Join, TheRoundedResultDoesNotDependOnTheOrderItsInputsComeIn) {
  // A needle of a tetrahedron from inside a unit box out through its face
  // x = 1: its three long edges cross that face less than half a double's
  // step apart, at three distinct exact points that round to the same
  // doubles. CGAL numbers crossings in the order it finds them, which
  // follows the order of the inputs' vertices and faces (and can follow
  // where its boxes were allocated); the rounded union must be the same
  // mesh to the bit whatever that order was. Rounded, the three crossings
  // are one point and the faces between them have no area: they are
  // collapsed, so the point is left once and no face is degenerate.
  const double e = std::nextafter(0.5, 1.0) - 0.5;
  Mesh cube = box(Vec3(0), Vec3(1));
  Mesh needle;
  needle.positions = {Vec3(0.5, 0.5, 0.5), Vec3(1.5, 0.5, 0.5), Vec3(1.5, 0.5 + e, 0.5), Vec3(1.5, 0.5, 0.5 + e)};
  const int32_t tris[4][3] = {{1, 2, 3}, {0, 2, 1}, {0, 1, 3}, {0, 3, 2}};  // facing out
  for (const auto& t : tris) {
    needle.faceSizes.push_back(3);
    needle.faceVerts.insert(needle.faceVerts.end(), t, t + 3);
  }
  needle.facePart.assign(4, 0);
  needle.partNames = {"needle"};
  // The same needle with its vertices renumbered by `perm` and its faces
  // listed from the `shift`-th.
  auto reordered = [&](const std::array<int32_t, 4>& perm, int shift) {
    Mesh m = needle;
    for (size_t i = 0; i < 4; ++i) m.positions[static_cast<size_t>(perm[i])] = needle.positions[i];
    m.faceVerts.clear();
    for (int f = 0; f < 4; ++f)
      for (int k = 0; k < 3; ++k) m.faceVerts.push_back(perm[static_cast<size_t>(tris[(f + shift) % 4][k])]);
    return m;
  };
  Mesh first;
  int runs = 0;
  std::array<int32_t, 4> perm = {0, 1, 2, 3};
  do {
    for (int shift = 0; shift < 4; shift += 3) {
      Mesh in = reordered(perm, shift), out;
      std::vector<SeamSegment> seam;
      JoinResult jr;
      ASSERT_TRUE(joinSolids(false, {&cube, &in}, out, seam, jr, {true, true})) << jr.error;
      if (runs++ == 0) {
        first = out;
        // The case this is about: the crossings tied after rounding, and
        // collapsed into one vertex.
        ASSERT_EQ(std::count(out.positions.begin(), out.positions.end(), Vec3(1, 0.5, 0.5)), 1)
            << "the crossings no longer round to one point";
        MeshStats st = meshStats(out);
        EXPECT_EQ(st.degenerateFaces, 0u);
        EXPECT_TRUE(st.closed());
        EXPECT_TRUE(st.manifold());
        continue;
      }
      ASSERT_EQ(out.positions, first.positions) << "order " << runs;
      EXPECT_EQ(out.faceVerts, first.faceVerts) << "order " << runs;
      EXPECT_EQ(out.facePart, first.facePart) << "order " << runs;
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  EXPECT_EQ(runs, 48);
}

TEST(Build, AnEarWhoseRoundedJoinWouldCrossItselfBuilds) {
  // CIPIC subject 20's right ear, its measures set as plain params. With
  // each join's output rounded before the next join, the pinna's rounded
  // union crossed itself where the concha is cut from it, and the build
  // failed ("a solid intersects itself where the two meet").
  Mesh m = test::buildModel("ear.ear", Quality::Preview,
                            {{"d1", "22.677mm"}, {"d2", "6.224mm"}, {"d3", "13.358mm"}, {"d4", "21.989mm"},
                             {"d5", "73.586mm"}, {"d6", "29.751mm"}, {"d7", "4.181mm"}, {"d8", "11.46mm"},
                             {"theta1", "8.892878deg"}, {"theta2", "35.245499deg"}});
  MeshStats st = meshStats(m);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
  EXPECT_EQ(st.components, 1u);
  EXPECT_FALSE(selfIntersects(m));
}

TEST(Join, AUnionIsFilledWhereItsPartsEncloseAHollow) {
  // Six walls round the cube [2, 8]^3, overlapping each other and never
  // sharing a plane: their union encloses that cube, which no input fills.
  std::vector<Mesh> walls = {box(Vec3(0, 0, 0), Vec3(10, 10, 2)),     box(Vec3(0, 0, 8), Vec3(10, 10, 10)),
                             box(Vec3(-1, -1, 1), Vec3(2, 11, 9)),    box(Vec3(8, -1, 1), Vec3(11, 11, 9)),
                             box(Vec3(1, -0.5, 1.5), Vec3(9, 2, 8.5)), box(Vec3(1, 8, 1.5), Vec3(9, 10.5, 8.5))};
  std::vector<const Mesh*> in;
  for (const Mesh& w : walls) in.push_back(&w);
  Mesh out;
  std::vector<SeamSegment> seam;
  JoinResult r;
  ASSERT_TRUE(joinSolids(false, in, out, seam, r)) << r.error;
  ASSERT_EQ(r.hollows.size(), 1u);
  EXPECT_NEAR(r.hollows[0], 216, 1e-9);
  MeshStats st = meshStats(out);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
  EXPECT_EQ(st.components, 1u);
  EXPECT_GT(st.volume, 0);
  // Every vertex left is on the outside: none of the cube's remains.
  for (const Vec3& p : out.positions)
    EXPECT_FALSE(p.x > 1.99 && p.x < 8.01 && p.y > 1.99 && p.y < 8.01 && p.z > 1.99 && p.z < 8.01)
        << p.x << " " << p.y << " " << p.z;
  // The same walls but one, and the union is open to the cube: nothing filled.
  in.pop_back();
  ASSERT_TRUE(joinSolids(false, in, out, seam, r)) << r.error;
  EXPECT_TRUE(r.hollows.empty());
  // A difference keeps the hollow it is asked for.
  Mesh outer = box(Vec3(0, 0, 0), Vec3(10, 10, 10)), inner = box(Vec3(2, 2, 2), Vec3(8, 8, 8));
  ASSERT_TRUE(joinSolids(true, {&outer, &inner}, out, seam, r)) << r.error;
  EXPECT_TRUE(r.hollows.empty());
  st = meshStats(out);
  EXPECT_EQ(st.components, 2u);
  EXPECT_NEAR(st.volume, 1000 - 216, 1e-9);
}

TEST(Join, AUnionKeepsTheHollowsItsInputsHave) {
  // A box with a hollow cut in it (a difference keeps it), then joined: a
  // union keeps that hollow, beside another solid and where a solid reaches
  // through the wall into it.
  Mesh outer = box(Vec3(0, 0, 0), Vec3(10, 10, 10)), inner = box(Vec3(2, 2, 2), Vec3(8, 8, 8));
  Mesh cut;
  std::vector<SeamSegment> seam;
  JoinResult r;
  ASSERT_TRUE(joinSolids(true, {&outer, &inner}, cut, seam, r)) << r.error;
  ASSERT_EQ(meshStats(cut).components, 2u);
  Mesh out;
  MeshStats st;
  Mesh apart = box(Vec3(20, 0, 0), Vec3(21, 1, 1)), through = box(Vec3(1, 4, 4), Vec3(3, 6, 6));
  ASSERT_TRUE(joinSolids(false, {&cut, &apart}, out, seam, r)) << r.error;
  EXPECT_TRUE(r.hollows.empty());
  st = meshStats(out);
  EXPECT_EQ(st.components, 3u);
  EXPECT_NEAR(st.volume, 1000 - 216 + 1, 1e-9);
  ASSERT_TRUE(joinSolids(false, {&through, &cut}, out, seam, r)) << r.error;
  EXPECT_TRUE(r.hollows.empty());
  st = meshStats(out);
  EXPECT_EQ(st.components, 2u);
  EXPECT_NEAR(st.volume, 1000 - 216 + 4, 1e-9);
}

TEST(Build, AnEarWhoseBackEnclosesAHollowAtTheHeadIsOneSolid) {
  // CIPIC subject 65's right ear as fitted, its measures set as plain
  // params: where the back of its helix meets the block of head the union
  // enclosed a closed hollow (40 mm^3), a second, inward-facing shell
  // inside the ear. It is filled, and the build says so.
  Diagnostics d;
  Mesh m = test::buildModel("ear.ear", Quality::Preview,
                            {{"d1", "20.684907mm"}, {"d2", "6.241421mm"}, {"d3", "9.107708mm"}, {"d4", "16.637688mm"},
                             {"d5", "63.740596mm"}, {"d6", "27.613426mm"}, {"d7", "2.150757mm"}, {"d8", "9.665629mm"},
                             {"theta1", "23.032990deg"}, {"theta2", "14.774106deg"}},
                            &d);
  MeshStats st = meshStats(m);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
  EXPECT_EQ(st.components, 1u);
  EXPECT_NE(d.formatBrief().find("note: the parts joined here enclose a hollow"), std::string::npos) << d.formatBrief();
}

TEST(Join, DifferenceCutsAwayTheSecondSolid) {
  // A rod of radius 4 cut by a thicker cross bar of radius 5: the rod falls in
  // two. The part removed is the rod within the bar, integrated numerically.
  const double r = 4, h = 12, R = 5;
  std::string src = crossing(r, h, "flat", "difference(a, b)");
  size_t bpart = src.find("part b = sweep za");
  src.replace(src.find("key 0 disc(4)", bpart), 13, "key 0 disc(5)");
  src.replace(src.find("key 1 disc(4)", bpart), 13, "key 1 disc(5)");
  Diagnostics d;
  std::vector<ExportNode> out = build(src, d);
  ASSERT_EQ(out.size(), 1u) << d.formatBrief();
  MeshStats st = meshStats(out[0].mesh);
  EXPECT_TRUE(st.closed());
  EXPECT_TRUE(st.manifold());
  EXPECT_FALSE(selfIntersects(out[0].mesh));
  EXPECT_EQ(st.components, 2u);
  double inside = 0;  // ∫ 2 sqrt(r^2 - y^2) * 2 sqrt(R^2 - y^2) dy over |y| < r
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    double y = -r + 2 * r * (i + 0.5) / n;
    inside += 4 * std::sqrt(r * r - y * y) * std::sqrt(R * R - y * y) * (2 * r / n);
  }
  double want = kPi * r * r * 2 * h - inside;
  EXPECT_NEAR(st.volume, want, 0.01 * want);
}

TEST(Join, BlendRemovesTheCreaseAndKeepsTheSolidSound) {
  Diagnostics d;
  std::vector<ExportNode> out =
      build(crossing(4, 12, "round", "union(a, b)\nexport blend(a, b, radius: 1 mm)\nexport blend(a, b, radius: 3 mm)"), d);
  ASSERT_EQ(out.size(), 3u) << d.formatBrief();
  DihedralStats plain = dihedralStats(out[0].mesh), soft = dihedralStats(out[1].mesh);
  EXPECT_GT(plain.max, 80);  // the seam of two cylinders at right angles
  EXPECT_LE(soft.max, 25);
  for (size_t i = 1; i < 3; ++i) {
    MeshStats st = meshStats(out[i].mesh);
    EXPECT_TRUE(st.closed());
    EXPECT_TRUE(st.manifold());
    EXPECT_FALSE(selfIntersects(out[i].mesh));
  }
  // A larger radius fills more of the corner: a wider, softer fillet.
  double v0 = meshStats(out[0].mesh).volume, v1 = meshStats(out[1].mesh).volume, v3 = meshStats(out[2].mesh).volume;
  EXPECT_GT(v1, v0);
  EXPECT_GT(v3, v1 + 5);
}

TEST(Join, BlendLeavesTheSurfaceOutsideItsBandUntouched) {
  Diagnostics d;
  Scene s = test::evalString(crossing(4, 12, "round", "union(a, b)"), d);
  std::vector<PartMesh> parts = sweepAll(s, SweepOptions{}, d);
  ASSERT_EQ(parts.size(), 2u);
  Mesh joined;
  std::vector<SeamSegment> seam;
  std::string err;
  ASSERT_TRUE(unionSolids(parts[0].mesh, parts[1].mesh, joined, seam, err)) << err;
  ASSERT_FALSE(seam.empty());
  Mesh blended = joined;
  BlendOptions bo;
  bo.radius = 2;
  ASSERT_EQ(blendSeam(blended, seam, bo, err), BlendStatus::Ok) << err;
  auto seamDistance = [&](const Vec3& p) {
    double best = 1e300;
    for (const SeamSegment& sg : seam) {
      Vec3 ab = sg[1] - sg[0];
      double t = std::clamp(glm::dot(p - sg[0], ab) / std::max(glm::dot(ab, ab), 1e-300), 0.0, 1.0);
      best = std::min(best, glm::length(p - (sg[0] + t * ab)));
    }
    return best;
  };
  std::set<std::array<double, 3>> before;
  for (const Vec3& p : joined.positions) before.insert({p.x, p.y, p.z});
  size_t outside = 0;
  for (const Vec3& p : blended.positions) {
    if (seamDistance(p) < bo.radius + 1.0) continue;  // the band and the faces that touch it
    ++outside;
    EXPECT_TRUE(before.count({p.x, p.y, p.z})) << "moved: " << p.x << " " << p.y << " " << p.z;
  }
  EXPECT_GT(outside, 1000u);
}

TEST(Join, InputsBuiltSideBySideGiveWhatABuildInInputOrderGives) {
  // A join of two joins builds them on two threads. Each case is built on
  // one thread and on two: the same meshes, or the same diagnostics (only
  // the first failing input's, as a build in input order stops there).
  auto run = [](const std::string& joins, int threads, Diagnostics& d) {
    std::string src = std::string(test::kDisc) +
                      "path xa {\n start (-12, 0, 0)\n line (12, 0, 0)\n}\n"
                      "path za {\n start (0, 0, -12)\n line (0, 0, 12)\n}\n"
                      "part a = sweep xa {\n samples 24\n between 4\n up (0, 0, 1)\n key 0 disc(4)\n key 1 disc(4)\n}\n"
                      "part b = sweep za {\n samples 24\n between 4\n up (0, 1, 0)\n key 0 disc(4)\n key 1 disc(4)\n}\n"
                      "part a2 = translate(a, (0, 6, 0))\npart b2 = translate(b, (0, 6, 0))\n"
                      "part far = translate(b, (40, 0, 0))\npart far2 = translate(b, (0, 0, 80))\n"
                      "export " + joins + "\n";
    Scene s = test::evalString(src, d);
    EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
    BuildOptions o;
    o.quality = Quality::Preview;
    o.threads = threads;
    return buildScene(s, o, d);
  };
  for (const char* joins : {"difference(union(a, b), union(a2, b2))", "union(union(a, b), union(a2, b2, a))"}) {
    Diagnostics d1, d2;
    std::vector<ExportNode> one = run(joins, 1, d1), two = run(joins, 2, d2);
    ASSERT_EQ(one.size(), 1u) << joins << d1.formatBrief();
    ASSERT_EQ(two.size(), 1u) << joins << d2.formatBrief();
    EXPECT_EQ(one[0].mesh.positions, two[0].mesh.positions) << joins;
    EXPECT_EQ(one[0].mesh.faceVerts, two[0].mesh.faceVerts) << joins;
  }
  // A join's result that only other joins take is not rounded; one that a
  // transform or an export takes is: the transformed join stands where it
  // was moved, as big as the same join of moved parts.
  {
    Diagnostics d1, d2;
    std::vector<ExportNode> moved = run("union(translate(union(a, b), (0, 6, 0)), a)", 1, d1);
    std::vector<ExportNode> same = run("union(union(a2, b2), a)", 1, d2);
    ASSERT_EQ(moved.size(), 1u) << d1.formatBrief();
    ASSERT_EQ(same.size(), 1u) << d2.formatBrief();
    MeshStats m = meshStats(moved[0].mesh), e = meshStats(same[0].mesh);
    EXPECT_TRUE(m.closed());
    EXPECT_GT(e.volume, 0);
    EXPECT_NEAR(m.volume, e.volume, 1e-6 * e.volume);
  }
  for (const char* joins : {"union(union(a, far), union(a2, far2))", "union(union(a, b), union(a2, far2))"}) {
    Diagnostics d1, d2;
    EXPECT_TRUE(run(joins, 1, d1).empty()) << joins;
    EXPECT_TRUE(run(joins, 2, d2).empty()) << joins;
    ASSERT_EQ(d1.all().size(), 1u) << joins << d1.formatBrief();
    EXPECT_EQ(d1.formatBrief(), d2.formatBrief()) << joins;
  }
}

TEST(Join, PartsThatDoNotTouchAreAnError) {
  std::string src = crossing(4, 12, "round", "x") +
                    "part far = translate(b, (40, 0, 0))\nexport union(a, far)\n";
  src.replace(src.find("export x\n"), 9, "");
  Diagnostics d;
  Scene s = test::evalString(src, d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  buildScene(s, BuildOptions{}, d);
  ASSERT_TRUE(d.hasErrors());
  EXPECT_EQ(d.all()[0].message, "part 'far' does not touch the parts joined before it");
  size_t line = 1 + static_cast<size_t>(std::count(src.begin(), src.begin() + static_cast<long>(src.find("part far")), '\n'));
  EXPECT_EQ(d.all()[0].range.begin.line, line);  // the statement that made 'far'
}

// A part wholly inside another meets it nowhere on the surface: a blend of
// the two has no seam and nothing to round, and is their union (as the
// default ear's raised concha floor is, inside the head).
TEST(Join, ABlendWithAPartWhollyInsideIsTheirUnion) {
  std::string src = crossing(4, 12, "round", "x") +
                    "part small = scale(b, (0.2, 0.2, 0.2))\nexport a\nexport union(a, small)\n"
                    "export blend(a, small, radius: 1 mm)\n";
  src.replace(src.find("export x\n"), 9, "");
  Diagnostics d;
  std::vector<ExportNode> out = build(src, d);
  ASSERT_EQ(out.size(), 3u) << d.formatBrief();
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  const Mesh &united = out[1].mesh, &blended = out[2].mesh;
  EXPECT_TRUE(blended.positions == united.positions);
  EXPECT_TRUE(blended.faceVerts == united.faceVerts);
  MeshStats outer = meshStats(out[0].mesh), st = meshStats(blended);
  EXPECT_TRUE(st.closed());
  EXPECT_EQ(st.components, 1u);
  EXPECT_NEAR(st.volume, outer.volume, 1e-4 * outer.volume);
}

TEST(Join, ABadInputIsReportedAtItsStatementWithTheCrimpAsCause) {
  std::string src = std::string(test::kTightBend) + R"(path straight {
  start (0, 0, -5)
  line (0, 0, 5)
}
part post = sweep straight {
  key 0 big
  key 1 big
}
export union(post, tight)
)";
  Diagnostics d;
  Scene s = test::evalString(src, d);
  ASSERT_FALSE(d.hasErrors());
  buildScene(s, BuildOptions{}, d);
  ASSERT_TRUE(d.hasErrors());
  std::string brief = d.formatBrief();
  EXPECT_NE(brief.find("12:3: warning: part 'tight' crimps near this key"), std::string::npos) << brief;
  EXPECT_NE(brief.find("10:1: error: part 'tight' cannot be joined: it is self-intersecting"), std::string::npos)
      << brief;
  EXPECT_NE(brief.find("hint: it crimps (see the warning above)"), std::string::npos) << brief;
  EXPECT_NE(brief.find("23:8: note: joined here"), std::string::npos) << brief;
}

TEST(Join, TooLargeARadiusIsADiagnosticAtTheBlend) {
  Diagnostics d;
  Scene s = test::evalString(crossing(4, 12, "round", "blend(a, b, radius: 40 mm)"), d);
  ASSERT_FALSE(d.hasErrors());
  std::vector<ExportNode> out = buildScene(s, BuildOptions{}, d);
  EXPECT_TRUE(out.empty());
  ASSERT_TRUE(d.hasErrors());
  EXPECT_NE(d.all()[0].message.find("cannot blend with radius 40 mm"), std::string::npos) << d.formatBrief();
  EXPECT_EQ(d.all()[0].hint, "use a smaller radius");
}

TEST(Join, ABlendThatFoldsOverTheEdgeOfAThinPlateIsADiagnostic) {
  // A rod of radius 4 through a plate 0.8 mm thick and 9 mm in radius: a
  // band 5 mm wide reaches round the plate's rim, and faired from both faces
  // the rim crosses itself. A band 3 mm wide stays clear of the rim.
  auto src = [](double radius) {
    std::ostringstream s;
    s << test::kDisc << "path xa {\n start (-12, 0, 0)\n line (12, 0, 0)\n}\n"
      << "path ya {\n start (0, -0.4, 0)\n line (0, 0.4, 0)\n}\n"
      << "part a = sweep xa {\n samples 64\n between 20\n up (0, 0, 1)\n cap flat\n key 0 disc(4)\n key 1 disc(4)\n}\n"
      << "part b = sweep ya {\n samples 128\n between 1\n up (0, 0, 1)\n cap flat\n key 0 disc(9)\n key 1 disc(9)\n}\n"
      << "export blend(a, b, radius: " << radius << " mm)\n";
    return s.str();
  };
  Diagnostics ok;
  std::vector<ExportNode> narrow = build(src(3), ok);
  ASSERT_EQ(narrow.size(), 1u) << ok.formatBrief();
  EXPECT_FALSE(selfIntersects(narrow[0].mesh));
  Diagnostics d;
  std::vector<ExportNode> wide = build(src(5), d);
  EXPECT_TRUE(wide.empty());
  ASSERT_TRUE(d.hasErrors());
  EXPECT_NE(d.all()[0].message.find("cannot blend with radius 5 mm: the rounded band folds over itself near"),
            std::string::npos)
      << d.formatBrief();
  EXPECT_EQ(d.all()[0].hint, "use a smaller radius");
}

TEST(Join, PreviewSkipsFairingAndSubdivision) {
  Diagnostics d;
  std::vector<ExportNode> fin = build(crossing(4, 12, "round", "smooth(blend(a, b, radius: 2 mm), level: 1)"), d);
  std::vector<ExportNode> pre =
      build(crossing(4, 12, "round", "smooth(blend(a, b, radius: 2 mm), level: 1)"), d, Quality::Preview);
  ASSERT_EQ(fin.size(), 1u);
  ASSERT_EQ(pre.size(), 1u);
  EXPECT_GT(dihedralStats(pre[0].mesh).max, 80);  // a plain union
  EXPECT_LT(dihedralStats(fin[0].mesh).max, 25);
  EXPECT_GT(fin[0].mesh.faceCount(), 2 * pre[0].mesh.faceCount());
}

Mesh cube() {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.positions.emplace_back(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
  int f[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (auto& q : f) {
    m.faceSizes.push_back(4);
    m.faceVerts.insert(m.faceVerts.end(), q, q + 4);
    m.facePart.push_back(0);
  }
  m.partNames = {"cube"};
  return m;
}

TEST(Smooth, KeepsClosednessAndConvergesToTheLimitSurface) {
  Mesh c = cube();
  ASSERT_TRUE(meshStats(c).closed());
  ASSERT_GT(meshStats(c).volume, 0);
  std::vector<double> vols;
  for (int level = 1; level <= 4; ++level) {
    Mesh out;
    std::string err;
    SmoothOptions o;
    o.level = level;
    ASSERT_TRUE(smoothMesh(c, o, out, err)) << err;
    MeshStats st = meshStats(out);
    EXPECT_TRUE(st.closed()) << level;
    EXPECT_TRUE(st.manifold()) << level;
    EXPECT_EQ(out.faceCount(), 6u << (2 * level));
    ASSERT_EQ(out.normals.size(), out.positions.size());
    for (size_t i = 0; i < out.positions.size(); ++i) {
      EXPECT_NEAR(glm::length(out.normals[i]), 1, 1e-9);
      EXPECT_GT(glm::dot(out.normals[i], out.positions[i]), 0) << "limit normals point out";
    }
    vols.push_back(st.volume);
  }
  // Every level's points lie on one limit surface: the polyhedra converge.
  for (size_t i = 2; i < vols.size(); ++i)
    EXPECT_LT(std::fabs(vols[i] - vols[i - 1]), 0.5 * std::fabs(vols[i - 1] - vols[i - 2]));
  // Loop for triangles.
  Mesh t = triangulated(c), out;
  std::string err;
  ASSERT_TRUE(smoothMesh(t, SmoothOptions{}, out, err)) << err;
  EXPECT_EQ(out.faceSizes[0], 3);
  EXPECT_TRUE(meshStats(out).closed());
}

TEST(Join, ACreasedSeamStaysSharpThroughSmoothing) {
  Diagnostics d1, d2;
  std::vector<ExportNode> sharp = build(crossing(3, 9, "flat", "smooth(union(a, b, crease: 10), level: 2)"), d1);
  std::vector<ExportNode> soft = build(crossing(3, 9, "flat", "smooth(union(a, b), level: 2)"), d2);
  ASSERT_EQ(sharp.size(), 1u) << d1.formatBrief();
  ASSERT_EQ(soft.size(), 1u) << d2.formatBrief();
  DihedralStats s = dihedralStats(sharp[0].mesh), t = dihedralStats(soft[0].mesh);
  // The seam's edges are kept as creases: refined along the seam, still folded
  // at about the cylinders' right angle, and left out of the other figures.
  EXPECT_GT(s.creaseEdges, 500u);
  EXPECT_GT(s.creaseMax, 70);
  EXPECT_EQ(t.creaseEdges, 0u);
  // Without the crease the seam was smoothed. (Equal cylinders touch
  // tangentially at two points, where a few needle faces keep a spike: the
  // percentile, not the maximum, shows the seam.)
  EXPECT_LT(t.p999, s.creaseMax - 20);
  EXPECT_TRUE(meshStats(sharp[0].mesh).closed());
  // A mirror carries the creases with the surface.
  Mesh m = transformed(sharp[0].mesh, glm::scale(Mat4(1.0), Vec3(1, -1, 1)));
  EXPECT_EQ(creaseEdges(m).size(), s.creaseEdges);
}

TEST(Join, CreaseArgumentsAreChecked) {
  const std::string two = test::kPrefix + std::string("part a = sweep p {\n key 0 s\n key 1 s\n}\npart b = translate(a, (1, 0, 0))\n");
  Diagnostics d;
  Scene sc = test::evalString(two + "part c = union(a, b, crease: 3)\n", d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_EQ(sc.solids.back().crease, 3);
  test::expectError(two + "part c = union(a, b, crease: 11)\n", "18:30", "from 0 (smooth) to 10 (sharp)");
  test::expectError(two + "part c = union(a, b, crease: 2 mm)\n", "18:30", "plain number");
  test::expectError(two + "part c = difference(a, b, radius: 1 mm, crease: 2)\n", "18:49", "both rounded and creased");
  test::expectError(two + "part c = blend(a, b, radius: 1 mm, crease: 2)\n", "18:36", "no argument named 'crease'");
}

// The bound on creases: built at final quality, the default ear's largest
// dihedral angle is at most 25 degrees and its 99.9th percentile at most 10
// (it asks for no creases); the plain unions and cuts it starts from, at
// preview, are far above both.
TEST(Build, TheDefaultEarHasNoCreases) {
  // Under the sanitizers the build takes minutes and checks nothing about
  // memory that Models/ShippedModel.BuildsToAValidWatertightFile/ear does not.
  if (test::kSanitized) GTEST_SKIP() << "the figures are checked by the plain suite";
  Mesh fin = test::buildModel("ear.ear"), pre = test::buildModel("ear.ear", Quality::Preview);
  ASSERT_TRUE(meshStats(fin).closed());
  DihedralStats f = dihedralStats(fin), p = dihedralStats(pre);
  EXPECT_EQ(f.creaseEdges, 0u);
  EXPECT_LE(f.max, test::kNoCrease);
  EXPECT_LE(f.p999, 10);
  EXPECT_GT(p.max, 90);
  EXPECT_GT(p.p999, 90);
}

// The incisure (`lip_shift`, which d1, d2 and d4 move) anywhere in its
// travel gives an ear that builds at final quality. At 5.5 and 5.6 mm the
// pinna's blend used to fold below the notch, where the antitragus's front
// end lay just over the lobe's edge and the sheet's face; its end now dips
// into the sheet. The travel's ends are built too.
TEST(Build, TheEarBuildsWithItsIncisureAnywhereInItsTravel) {
  if (test::kSanitized) GTEST_SKIP() << "four final builds: the plain suite runs them";
  for (const char* lip : {"-2mm", "5.5mm", "5.6mm", "8mm"}) {
    SCOPED_TRACE(std::string("lip_shift ") + lip);
    MeshStats st = meshStats(test::buildModel("ear.ear", Quality::Final, {{"lip_shift", lip}}));
    EXPECT_TRUE(st.closed());
    EXPECT_TRUE(st.manifold());
    EXPECT_EQ(st.components, 1u);
  }
}

TEST(Build, TheLeftEarIsTheMirroredRightEar) {
  // At preview under the sanitizers, where two final builds take minutes; the
  // mirror is the same at either quality.
  Quality q = test::kSanitized ? Quality::Preview : Quality::Final;
  Mesh right = test::buildModel("ear.ear", q), left = test::buildModel("ear-left.ear", q);
  MeshStats r = meshStats(right), l = meshStats(left);
  ASSERT_TRUE(l.closed());
  EXPECT_GT(l.volume, 0);  // outward after the mirror
  EXPECT_NEAR(l.volume, r.volume, 1e-6 * r.volume);
  EXPECT_NEAR(l.min.y, -r.max.y, 1e-9);
  EXPECT_NEAR(l.max.y, -r.min.y, 1e-9);
  EXPECT_NEAR(l.min.x, r.min.x, 1e-9);
  EXPECT_NEAR(l.max.z, r.max.z, 1e-9);
  // The right ear stands out toward -y, the left toward +y, from the head at y > 0 / y < 0.
  EXPECT_LT(r.min.y, -10);
  EXPECT_GT(l.max.y, 10);
  // To the bit: the left is mirrored after smoothing, and negating y is exact.
  // (Smoothed after the mirror, its reversed faces were refined in another
  // order, and the same asks fitted on either side could end apart.)
  ASSERT_EQ(left.positions.size(), right.positions.size());
  ASSERT_EQ(left.faceVerts.size(), right.faceVerts.size());
  size_t off = 0;
  for (size_t i = 0; i < right.positions.size(); ++i) {
    const Vec3 &a = left.positions[i], &b = right.positions[i];
    off += !(a.x == b.x && a.y == -b.y && a.z == b.z);
  }
  EXPECT_EQ(off, 0u) << "vertices not mirrored exactly";
  size_t at = 0, unreversed = 0;
  for (size_t f = 0; f < right.faceSizes.size(); ++f) {
    const int n = right.faceSizes[f];
    for (int k = 0; k < n; ++k)
      unreversed += left.faceVerts[at + static_cast<size_t>(k)] != right.faceVerts[at + static_cast<size_t>(n - 1 - k)];
    at += static_cast<size_t>(n);
  }
  EXPECT_EQ(unreversed, 0u) << "faces not the right's reversed";
}

// The block of head behind the ear has a flat back face, however flat the
// pinna lies: its back mound, flared with the pinna, reaches deepest into the
// head in the flattest ear (theta2 at CIPIC's least, 5.81 degrees), and in a
// 16 mm block it stood 0.86 mm out of the face there (the deepest points were
// the mound's top, a single point).
TEST(Build, TheHeadsBackFaceStaysFlatBehindTheFlattestEar) {
  Quality q = test::kSanitized ? Quality::Preview : Quality::Final;
  Mesh m = test::buildModel("ear.ear", q, {{"theta2", "5.81deg"}});
  MeshStats st = meshStats(m);
  ASSERT_TRUE(st.closed());
  double x0 = 1e9, x1 = -1e9, z0 = 1e9, z1 = -1e9;
  for (const Vec3& p : m.positions)
    if (p.y > st.max.y - 1e-3) x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), z0 = std::min(z0, p.z), z1 = std::max(z1, p.z);
  // The face is the block's 64 x 104 mm oval less its 1.5 mm rounded rim.
  EXPECT_GT(x1 - x0, 50);
  EXPECT_GT(z1 - z0, 75);
}

// The block of head reaches round the tallest, most upright ears: CIPIC's
// tallest pinna (79.55 mm) turned as upright as any (5.94 degrees), and a
// 75 mm one as upright with its tallest fossa (22.4 mm: the upper ear
// stretched, 79 mm tall built without the fit). Every point of the pinna
// standing more than 1 mm out of the head lies within the block's oval
// (the ear's extent across the head, the block's wherever the pinna stays
// on it) less its 1.5 mm rounded rim: on its flat face (0.79 and 0.94 of
// that oval). The block was 92 mm tall, from 41 mm below the canal to 51
// above: the first ear's helix stood 2.1 mm above its top, the second's 5.7
// mm (1.09 and 1.06).
TEST(Build, TheTallestUprightEarStandsWithinTheBlockOfHead) {
  const std::vector<std::vector<Define>> ears = {
      {{"d5", "79.55mm"}, {"theta1", "5.94deg"}},
      {{"d5", "75mm"}, {"d4", "22.4mm"}, {"theta1", "6deg"}}};
  for (const std::vector<Define>& asked : ears) {
    SCOPED_TRACE(asked[0].value + " " + asked.back().value);
    Mesh m = test::buildModel("ear.ear", Quality::Preview, asked);
    ASSERT_FALSE(m.positions.empty());
    const MeshStats st = meshStats(m);
    const double cx = (st.min.x + st.max.x) / 2, cz = (st.min.z + st.max.z) / 2;
    const double ax = (st.max.x - st.min.x) / 2 - 1.5, az = (st.max.z - st.min.z) / 2 - 1.5;
    double worst = 0;
    for (const Vec3& p : m.positions)
      if (p.y < -1) worst = std::max(worst, std::pow((p.x - cx) / ax, 2) + std::pow((p.z - cz) / az, 2));
    EXPECT_LT(worst, 1.0);
  }
}

// A shallow cavum's floor is a plate raised out of the head whose sides
// slope down to it; in the head they go straight down. Sloping all the way
// to the plate's bottom, 12 mm in, the plate of a wide, flared ear with its
// floor raised (a sampled ear's fitted params: d8 5 mm raises it 2.7 mm)
// was 46 mm wider there than at its top and came out through the side of
// the block of head. Inside the head, away from its rounded rims, the
// block's side is all there is as far out as the plate reaches.
TEST(Build, TheRaisedFloorStaysInsideTheBlockOfHead) {
  const std::vector<Define> asked = {{"d1", "19.74mm"},     {"d2", "7.91mm"},      {"d3", "25.15mm"}, {"d4", "13.28mm"},
                                     {"d5", "59.75mm"},     {"d6", "36.46mm"},     {"d7", "5.87mm"},  {"d8", "5.03mm"},
                                     {"theta1", "25.2deg"}, {"theta2", "40.91deg"}};
  Mesh m = test::buildModel("ear.ear", Quality::Preview, asked);
  ASSERT_FALSE(m.positions.empty());
  // The block is the model's extent across the head (the ear stands within
  // it: TheTallestUprightEarStandsWithinTheBlockOfHead), and runs from
  // y = 1.5 mm to 18 mm with rims rounded 1.5 mm.
  const MeshStats st = meshStats(m);
  const double cx = (st.min.x + st.max.x) / 2, cz = (st.min.z + st.max.z) / 2;
  const double ax = (st.max.x - st.min.x) / 2, az = (st.max.z - st.min.z) / 2;
  int outside = 0, side = 0;
  for (const Vec3& p : m.positions) {
    if (p.y < 3.5 || p.y > 16) continue;
    const double r = std::sqrt(std::pow((p.x - cx) / ax, 2) + std::pow((p.z - cz) / az, 2));
    if (r > 0.6) ++side;
    if (r > 0.6 && std::abs(r - 1) > 0.005) ++outside;  // neither on the block's side nor in the canal
  }
  EXPECT_GT(side, 50);
  EXPECT_EQ(outside, 0);
}

// The raised floor's plate is an oval laid square to the head from one point
// of the tracing to another (`floor_top` to `floor_bottom`, carried by
// pinna_frame): the long axis of its outline on the head runs along the line
// between them, however far the pinna is turned. (An oval swept the other
// way, into the head, takes the opposite turn: the cavum's floor, once such
// an oval given the plate's turn, lay 22 degrees off its line in the default
// ear and 62 in one turned back 44.)
TEST(Build, TheRaisedFloorsPlateLiesAlongItsEnds) {
  for (const char* theta1 : {"6deg", "23.9deg", "44deg"}) {
    SCOPED_TRACE(theta1);
    Diagnostics d;
    EvalOptions eo;
    eo.defines = {{"theta1", theta1}};
    Scene s = evaluateFile(std::string(PINNA_SOURCE_DIR) + "/models/ear.ear", eo, d);
    ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
    auto param = [&](const std::string& name) {
      for (const ParamInfo& p : s.params)
        if (p.name == name) return p.value;
      ADD_FAILURE() << "no param " << name;
      return Vec3(0);
    };
    const Vec3 line = param("floor_top") - param("floor_bottom");
    ASSERT_GT(std::hypot(line.x, line.z), 10.0);
    int solid = -1;
    for (size_t i = 0; i < s.solids.size(); ++i)
      if (s.solids[i].kind == Solid::Kind::Sweep && s.solids[i].name == "concha_floor") solid = static_cast<int>(i);
    ASSERT_GE(solid, 0);
    PartMesh pm;
    ASSERT_TRUE(sweepSolid(s, solid, SweepOptions{}, d, pm)) << d.formatBrief();
    // The outline's principal axis in the head's plane (x, z).
    double mx = 0, mz = 0;
    for (const Vec3& p : pm.mesh.positions) mx += p.x, mz += p.z;
    mx /= pm.mesh.positions.size(), mz /= pm.mesh.positions.size();
    double sxx = 0, szz = 0, sxz = 0;
    for (const Vec3& p : pm.mesh.positions)
      sxx += (p.x - mx) * (p.x - mx), szz += (p.z - mz) * (p.z - mz), sxz += (p.x - mx) * (p.z - mz);
    const double axis = 0.5 * std::atan2(2 * sxz, szz - sxx);  // from +z toward +x
    EXPECT_LT(std::abs(axis - std::atan(line.x / line.z)) * 180 / kPi, 1.0);
  }
}

// The ear canal runs in and then forward, toward the face, as a real one
// does: a millimetre below its entrance it turns, so that 5 to 9 mm in, its
// wall lies on average well in front of the entrance (a straight tube's is
// centred on it) and reaches more than 4.5 mm forward of it.
TEST(Build, TheEarCanalTurnsForwardBelowItsEntrance) {
  Diagnostics d;
  Scene s = evaluateFile(std::string(PINNA_SOURCE_DIR) + "/models/ear.ear", EvalOptions{}, d);
  BuildOptions bo;
  bo.quality = Quality::Preview;
  std::vector<ExportNode> nodes = buildScene(s, bo, d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(nodes.size(), 1u);
  const Mesh& m = nodes[0].mesh;
  const std::map<std::string, Vec3> marks = placedLandmarks(s);
  ASSERT_EQ(marks.count("canal_entrance"), 1u);
  const Vec3 c = marks.at("canal_entrance");
  double sum = 0, front = -1e300;
  int n = 0;
  for (const Vec3& p : m.positions) {
    if (std::abs(p.z - c.z) > 3 || std::abs(p.x - c.x) > 8 || p.y < c.y + 5 || p.y > c.y + 9) continue;
    sum += p.x - c.x, ++n;
    front = std::max(front, p.x - c.x);
  }
  ASSERT_GT(n, 100);
  EXPECT_GT(sum / n, 2.0);
  EXPECT_GT(front, 4.5);
}

}  // namespace
}  // namespace pinna
