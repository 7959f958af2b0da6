// `pinna measure` on synthetic shapes whose answers are known.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>

#include "../support/process.hpp"
#include "pinna/fit.hpp"
#include "pinna/measure.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

// A closed prism: the polygon `ring` in the x-z plane, from y0 to y1.
Mesh prism(const std::vector<Vec2>& ring, double y0, double y1) {
  Mesh m;
  const int n = static_cast<int>(ring.size());
  for (const Vec2& p : ring) m.positions.push_back({p.x, y0, p.y});
  for (const Vec2& p : ring) m.positions.push_back({p.x, y1, p.y});
  for (int i = 0; i < n; ++i) {
    int j = (i + 1) % n;
    m.faceSizes.push_back(4);
    m.faceVerts.insert(m.faceVerts.end(), {i, j, n + j, n + i});
  }
  m.faceSizes.push_back(n);
  for (int i = n - 1; i >= 0; --i) m.faceVerts.push_back(i);
  m.faceSizes.push_back(n);
  for (int i = 0; i < n; ++i) m.faceVerts.push_back(n + i);
  m.facePart.assign(m.faceSizes.size(), 0);
  m.partNames = {"shape"};
  return triangulated(m);
}

std::vector<Vec2> ellipse(double a, double b, int n = 720) {
  std::vector<Vec2> r;
  for (int i = 0; i < n; ++i) {
    double t = 2 * kPi * i / n;
    r.push_back({b * std::cos(t), a * std::sin(t)});  // x across, z along: a is the height
  }
  return r;
}

Mesh rotatedY(const Mesh& m, double deg) {
  return transformed(m, glm::rotate(Mat4(1.0), glm::radians(deg), Vec3(0, 1, 0)));
}

TEST(Measure, AnEllipticPlateGivesItsAxesAndTilt) {
  // A 64 x 30 mm elliptic plate 3 mm thick standing 2-5 mm out of the head
  // plane (a right ear: -y), its top leaning 18 degrees back.
  Mesh plate = rotatedY(prism(ellipse(32, 15), -5, -2), -18);  // about +y, -18 degrees takes the top toward -x
  Measurement m;
  std::string err;
  ASSERT_TRUE(measurePinna(plate, {}, m, err)) << err;
  EXPECT_TRUE(m.right);
  ASSERT_TRUE(m.value[4] && m.value[5] && m.value[8]);
  EXPECT_NEAR(*m.value[4], 64, 0.05);
  EXPECT_NEAR(*m.value[5], 30, 0.05);
  EXPECT_NEAR(*m.value[8], 18, 0.05);
  // Without the canal landmark there is no section, and the concha's features are not measured.
  EXPECT_FALSE(m.value[7]);
  EXPECT_FALSE(m.value[9]);
  EXPECT_FALSE(m.value[0]);
  EXPECT_NE(m.why[7].find("canal_entrance"), std::string::npos);
  // Axis landmarks take the axis from the script: across the plate, d5 is its width.
  Measurement across;
  ASSERT_TRUE(measurePinna(plate, {{"axis_top", glm::dvec3(glm::rotate(Mat4(1.0), glm::radians(-18.0), Vec3(0, 1, 0)) * glm::dvec4(10, 0, 0, 1))},
                                   {"axis_bottom", Vec3(0)}},
                           across, err));
  EXPECT_NEAR(*across.value[4], 30, 0.05);
  EXPECT_NEAR(*across.value[8], 18 - 90, 0.05);
}

TEST(Measure, AMirroredPlateIsALeftEarWithTheSameFigures) {
  Mesh plate = rotatedY(prism(ellipse(30, 14), -6, -2), -25);
  Mesh left = transformed(plate, glm::scale(Mat4(1.0), Vec3(1, -1, 1)));
  Measurement r, l;
  std::string err;
  ASSERT_TRUE(measurePinna(plate, {}, r, err));
  ASSERT_TRUE(measurePinna(left, {}, l, err));
  EXPECT_TRUE(r.right);
  EXPECT_FALSE(l.right);
  EXPECT_NEAR(*l.value[4], *r.value[4], 1e-9);
  EXPECT_NEAR(*l.value[8], *r.value[8], 1e-9);
}

TEST(Measure, AnInclinedSlabGivesFlareAndDepth) {
  // A slab 3 mm thick, 30 mm long in x, 40 mm tall, hinged at its front edge
  // (x = 10) on the head plane and flared back by 25 degrees; beside it, a
  // wider block of head inside y > 0 that must be told apart.
  std::vector<Vec2> rect = {{-20, -20}, {10, -20}, {10, 20}, {-20, 20}};
  Mesh slab = prism(rect, -4.5, -1.5);
  slab = transformed(slab, glm::translate(Mat4(1.0), Vec3(10, 0, 0)) *
                               glm::rotate(Mat4(1.0), glm::radians(25.0), Vec3(0, 0, 1)) *
                               glm::translate(Mat4(1.0), Vec3(-10, 0, 0)));
  Mesh head = prism({{-40, -45}, {30, -45}, {30, 45}, {-40, 45}}, 0.5, 20);
  Mesh both = slab;
  both.append(head);
  Measurement m;
  std::string err;
  ASSERT_TRUE(measurePinna(both, {{"canal_entrance", Vec3(-2, 0, 0)}}, m, err)) << err;
  EXPECT_TRUE(m.right);
  ASSERT_TRUE(m.value[9] && m.value[7]);
  EXPECT_NEAR(*m.value[9], 25, 0.01);
  EXPECT_NEAR(*m.value[7], 0, 0.01);  // a flat slab has no concha: its inner face is hidden behind its outer one
  // The head block, wider, is not the pinna: d5 is the slab's silhouette's
  // diameter (a rectangle's is its diagonal), not the block's.
  EXPECT_GT(*m.value[4], 45);
  EXPECT_LT(*m.value[4], 55);
}

// A section with a concha: two ridges standing 8 mm out of the head plane
// (the helix behind, the tragus in front) and between them a floor whose
// outer face is 3 mm out; the head's surface lies 0.3 mm into the plane.
// d8 is the depth seen from the rim line: the floor (5 mm), or through a gap
// in the floor (the canal) the level of the canal entrance (8 mm), never the
// head hidden behind the floor.
TEST(Measure, TheConchaDepthIsTakenToTheFloorSeenFromTheRim) {
  auto rect = [](double x0, double x1) { return std::vector<Vec2>{{x0, -20}, {x1, -20}, {x1, 20}, {x0, 20}}; };
  for (bool gap : {false, true}) {
    Mesh m = prism(rect(-15, -12), -8, -1.5);
    m.append(prism(rect(5, 8), -8, -1.5));
    if (gap) {
      m.append(prism(rect(-12, -4), -3, -1.5));
      m.append(prism(rect(0, 5), -3, -1.5));
    } else {
      m.append(prism(rect(-12, 5), -3, -1.5));
    }
    m.append(prism({{-40, -45}, {30, -45}, {30, 45}, {-40, 45}}, 0.3, 20));
    Measurement r;
    std::string err;
    ASSERT_TRUE(measurePinna(m, {{"canal_entrance", Vec3(-2, 0, 0)}}, r, err)) << err;
    ASSERT_TRUE(r.value[7] && r.value[9]) << gap;
    EXPECT_NEAR(*r.value[9], 0, 0.01) << gap;  // the rim line lies parallel to the head
    EXPECT_NEAR(*r.value[7], gap ? 8.0 : 5.0, 0.01) << gap;
  }
}

// A shallow cavum's floor raised out of the head, 3 mm out, with the canal
// entrance at its level: seen through the canal, the floor is the
// entrance's level (5 mm under the rim line), where the floor closes round
// the canal (a hole in it, 4 by 6 mm). Where the floor only has a slot the
// length of the ear, the landmark floats over an open bowl, and the view
// through it goes down to the head plane (8 mm).
TEST(Measure, AConchaFloorRaisedRoundTheCanalIsItsDepth) {
  auto rect = [](double x0, double x1, double z0, double z1) {
    return std::vector<Vec2>{{x0, z0}, {x1, z0}, {x1, z1}, {x0, z1}};
  };
  for (bool hole : {true, false}) {
    Mesh m = prism(rect(-15, -12, -20, 20), -8, -1.5);
    m.append(prism(rect(5, 8, -20, 20), -8, -1.5));
    m.append(prism(rect(-12, -4, -20, 20), -3, -1.5));
    m.append(prism(rect(0, 5, -20, 20), -3, -1.5));
    if (hole) {
      m.append(prism(rect(-4, 0, -20, -3), -3, -1.5));
      m.append(prism(rect(-4, 0, 3, 20), -3, -1.5));
    }
    m.append(prism({{-40, -45}, {30, -45}, {30, 45}, {-40, 45}}, 0.3, 20));
    Measurement r;
    std::string err;
    ASSERT_TRUE(measurePinna(m, {{"canal_entrance", Vec3(-2, -3, 0)}}, r, err)) << err;
    ASSERT_TRUE(r.value[7]) << hole;
    EXPECT_NEAR(*r.value[7], hole ? 5.0 : 8.0, 0.01) << hole;
  }
}

// A relief whose features sit where the answers are known: a plate 3 mm out
// of the head plane (a right ear), the pinna axis vertical through the canal
// at the origin. Across the axis run the crus of the helix (a ridge at z = 8)
// and the inferior crus (z = 15); from z = 27 up the helix rim is a plateau
// 4 mm higher. Along the axis run the concha's posterior wall (x = -8) and
// its front wall (x = 4); at z = -10 the antitragus (x = -3) and the tragus
// (x = 4) are bumps with the notch between them.
double gauss(double d, double sigma) { return std::exp(-d * d / (2 * sigma * sigma)); }

double reliefHeight(double x, double z) {
  double h = 3;
  double across = gauss(std::max(0.0, std::abs(x + 2) - 5), 1.0);  // the crura span x = -7 .. 3
  h += 3 * gauss(z - 8, 1.2) * across + 3 * gauss(z - 15, 1.2) * across;
  h += 4 / (1 + std::exp(-(z - 27) / 0.6));
  double along = gauss(std::max(0.0, std::abs(z + 2) - 7), 1.0);  // the walls span z = -9 .. 5
  h += 3 * gauss(x + 8, 1.5) * along + 3 * gauss(x - 4, 1.5) * along;
  h += 3 * gauss(std::hypot(x + 3, z + 10), 1.3) + 3 * gauss(std::hypot(x - 4, z + 10), 1.3);
  return h;
}

// A notch with walls as steep as the plate's grid allows, 5 mm wide between
// x = -2 and x = 3 on z = -10, in two flat-topped mesas 3 mm high.
double steepNotchHeight(double x, double z) {
  auto rise = [](double t) { return 1 / (1 + std::exp(-t / 0.02)); };
  double mesas = rise(x + 6) * rise(7 - x) * (1 - rise(x + 2) * rise(3 - x));
  return 3 + 3 * gauss(z + 10, 1.5) * mesas;
}

Mesh reliefPlate(double (*height)(double, double) = reliefHeight) {
  Mesh m;
  const double step = 0.25, x0 = -20, z0 = -25;
  const int nx = 161, nz = 281;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < nx; ++j) {
      double x = x0 + j * step, z = z0 + k * step;
      m.positions.push_back({x, -height(x, z), z});
    }
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < nx; ++j) {
      int a = k * nx + j;
      m.faceSizes.push_back(4);
      m.faceVerts.insert(m.faceVerts.end(), {a, a + 1, a + nx + 1, a + nx});
    }
  m.facePart.assign(m.faceSizes.size(), 0);
  m.partNames = {"relief"};
  return triangulated(m);
}

// The plates' landmarks: the canal at the origin, the axis vertical, the
// notch's sides on the antitragus and the tragus.
std::map<std::string, Vec3> plateMarks() {
  return {{"canal_entrance", Vec3(0, 0, 0)},
          {"axis_top", Vec3(0, 0, 30)},
          {"axis_bottom", Vec3(0, 0, -30)},
          {"incisure_back", Vec3(-3, 0, -10)},
          {"incisure_front", Vec3(4, 0, -10)}};
}

// Where walking along x = 0 (or z = zLine across) from `from` the analytic
// profile first reaches half-way between `floor` and `top`.
double halfWay(double from, double dir, double floor, double top, bool alongAxis, double line) {
  double level = 0.5 * (floor + top);
  for (double s = from;; s += dir * 0.001) {
    double h = alongAxis ? reliefHeight(line, s) : reliefHeight(s, line);
    if (h >= level) return s;
  }
}

// The plate with its features 4 mm higher and 3 mm further out, and the
// canal cut through it at the origin (2.6 mm round), as in a shallow
// cavum's raised floor: the floor rounds over into the canal (a quarter
// circle 3 mm across), then drops straight; 4 mm of flat floor lie between
// the canal's rim and the crus of the helix.
double canalHoleHeight(double x, double z) {
  const double r = std::hypot(x, z), edge = 2.6, round = 3;
  if (r < edge) return -0.8;
  double h = 3 + reliefHeight(x, z - 4);
  if (r < edge + round) h -= round - std::sqrt(round * round - (edge + round - r) * (edge + round - r));
  return h;
}

// Walking up the axis out of the canal, the rise from the hole to the floor
// is the canal's rim: the first rise past it is still the crus of the helix.
TEST(Measure, TheFloorRoundTheCanalIsNotTheCrusOfTheHelix) {
  Mesh plate = reliefPlate(canalHoleHeight);
  std::map<std::string, Vec3> marks = plateMarks();
  marks["incisure_back"].z += 4, marks["incisure_front"].z += 4;
  Measurement m;
  std::string err;
  ASSERT_TRUE(measurePinna(plate, marks, m, err)) << err;
  ASSERT_TRUE(m.value[0] && m.value[1]) << m.why[0] << m.why[1];
  EXPECT_NEAR(*m.value[0], 18, 0.25);
  EXPECT_NEAR(*m.value[1], 7, 0.25);
}

TEST(Measure, TheConchasFeaturesAreFoundWhereTheyAre) {
  Mesh plate = reliefPlate();
  std::map<std::string, Vec3> marks = plateMarks();
  Measurement m;
  std::string err;
  ASSERT_TRUE(measurePinna(plate, marks, m, err)) << err;
  for (int i : {0, 1, 2, 3, 6}) ASSERT_TRUE(m.value[static_cast<size_t>(i)]) << kMeasureNames[static_cast<size_t>(i)] << ": " << m.why[static_cast<size_t>(i)];
  // d7: the notch between the bumps at x = -3 and x = 4 on z = -10; its
  // floor and rims from the analytic profile, its width half-way down.
  double floorX = 0, floorH = 1e9;
  for (double x = -3; x <= 4; x += 0.001)
    if (reliefHeight(x, -10) < floorH) floorH = reliefHeight(x, -10), floorX = x;
  double rimB = -1e9, rimF = -1e9;
  for (double x = -6; x <= floorX; x += 0.001) rimB = std::max(rimB, reliefHeight(x, -10));
  for (double x = floorX; x <= 7; x += 0.001) rimF = std::max(rimF, reliefHeight(x, -10));
  double level = std::min(rimB, rimF);
  double d7 = halfWay(floorX, 1, floorH, level, false, -10) - halfWay(floorX, -1, floorH, level, false, -10);
  EXPECT_NEAR(*m.value[6], d7, 0.25);
  // d1: from the crest of the crus of the helix (z = 8) to the notch's floor
  // (z = -10), on the axis; d2: crest to crest, 15 - 8; d4: from the
  // inferior crus's crest up to the rim's wall, half-way up the plateau.
  EXPECT_NEAR(*m.value[0], 18, 0.25);
  EXPECT_NEAR(*m.value[1], 7, 0.25);
  double valley = 1e9;
  for (double z = 15; z <= 27; z += 0.001) valley = std::min(valley, reliefHeight(0, z));
  double rimWall = halfWay(20, 1, valley, reliefHeight(0, 34), true, 0);
  EXPECT_NEAR(*m.value[3], rimWall - 15, 0.25);
  // d3: from the back wall's crest (x = -8) to the front wall (x = 4) at
  // half its height.
  double d3 = halfWay(-2, 1, reliefHeight(-2, 0), reliefHeight(4, 0), false, 0) + 8;
  EXPECT_NEAR(*m.value[2], d3, 0.25);
  // Without the incisure landmarks there is no notch, so neither d7 nor d1.
  marks.erase("incisure_back");
  Measurement n;
  ASSERT_TRUE(measurePinna(plate, marks, n, err));
  EXPECT_FALSE(n.value[6]);
  EXPECT_FALSE(n.value[0]);
  EXPECT_NE(n.why[6].find("incisure_back"), std::string::npos);
  EXPECT_TRUE(n.value[1]);
}

// The relief with a step in the triangular fossa below the helix rim: the
// fossa's floor rises 1.4 mm at z = 21 (across x = -3 .. 3) to a shelf that
// runs level for 3 mm and more before the rim. The first rise above the
// inferior crus is that step; the rim is the highest rise within reach.
double fossaStepHeight(double x, double z) {
  return reliefHeight(x, z) + 1.4 / (1 + std::exp(-(z - 21) / 0.3)) * gauss(std::max(0.0, std::abs(x) - 3), 1.0);
}

TEST(Measure, AStepInTheFossaIsNotTheHelixRim) {
  Measurement m;
  std::string err;
  ASSERT_TRUE(measurePinna(reliefPlate(fossaStepHeight), plateMarks(), m, err)) << err;
  ASSERT_TRUE(m.value[3]) << m.why[3];
  // The rim's wall half-way up from the shelf (at z = 23.5) to the rim's top.
  const double level = 0.5 * (fossaStepHeight(0, 23.5) + fossaStepHeight(0, 34));
  double wall = 23.5;
  while (fossaStepHeight(0, wall) < level) wall += 0.001;
  EXPECT_GT(wall, 26.5);
  EXPECT_NEAR(*m.value[3], wall - 15, 0.25);
}

// The relief with a lower ridge inside the cavum, between the canal and its
// back wall (as the rim of a pit round the canal stands): it rises 2 mm and
// falls again by more than a rise, but the wall behind it is higher.
double pitRimHeight(double x, double z) {
  double along = gauss(std::max(0.0, std::abs(z + 2) - 7), 1.0);
  return reliefHeight(x, z) + 2 * gauss(x + 3.5, 0.6) * along;
}

TEST(Measure, TheCavumsWidthPassesOverALowerRidgeInsideIt) {
  Mesh plate = reliefPlate(pitRimHeight);
  Measurement m;
  std::string err;
  ASSERT_TRUE(measurePinna(plate, plateMarks(), m, err)) << err;
  ASSERT_TRUE(m.value[2]) << m.why[2];
  // The back wall's crest at x = -8, not the ridge's at x = -3.5; the front
  // wall at x = 4 as on the plain relief.
  double front = halfWay(-2, 1, reliefHeight(-2, 0), reliefHeight(4, 0), false, 0);
  EXPECT_NEAR(*m.value[2], front + 8, 0.25);
}

// The relief with the cavum's back wall rising in two steps, as a flared
// pinna's does: 3 mm off the plate at 6 mm behind the axis, a 4 mm shelf
// gaining `gain` mm, then a ridge 3 mm higher with its crest 12.5 mm
// behind. Half-way up, the wall read 6 mm behind the axis when the shelf
// levelled off (gained under 0.3 mm over 3 mm) and near the ridge's crest
// when it did not; from its crest, d3 is the same either way.
double twoStepWallHeight(double x, double z, double gain) {
  const double along = gauss(std::max(0.0, std::abs(z + 2) - 7), 1.0), s = -x;
  const double wall = 3 / (1 + std::exp(-(s - 6) / 0.3)) + gain * std::clamp((s - 6.5) / 4, 0.0, 1.0) +
                      3 * gauss(s - 12.5, 0.7);
  return reliefHeight(x, z) + (wall - 3 * gauss(x + 8, 1.5)) * along;
}
double levelShelfHeight(double x, double z) { return twoStepWallHeight(x, z, 0.2); }
double risingShelfHeight(double x, double z) { return twoStepWallHeight(x, z, 1.2); }

TEST(Measure, ABackWallInTwoStepsReadsTheSameWhetherItsShelfLevelsOrNot) {
  const double front = halfWay(-2, 1, reliefHeight(-2, 0), reliefHeight(4, 0), false, 0);
  for (auto height : {levelShelfHeight, risingShelfHeight}) {
    Measurement m;
    std::string err;
    ASSERT_TRUE(measurePinna(reliefPlate(height), plateMarks(), m, err)) << err;
    ASSERT_TRUE(m.value[2]) << m.why[2];
    EXPECT_NEAR(*m.value[2], front + 12.5, 0.25) << (height == levelShelfHeight ? "level" : "rising");
  }
}

// The plate leaning out toward its top (as a flared pinna leans off the
// head), its notch running down to the head plane between the bumps on
// z = -10 (a flat floor at height 0 round x = 0.5), and with `pit` a hole
// 2 mm across cut into that floor, as where the notch runs down beside the
// canal's mouth. The fitted plane stands far off the head at the plate's
// middle, so a hole read at the head plane there lies 3 mm below the head
// under the notch.
double leaningNotchHeight(double x, double z, bool pit) {
  if (pit && std::hypot(x - 0.5, z + 10) < 1) return -0.8;
  const double h = reliefHeight(x, z) + 0.15 * (z + 10);
  return std::max(0.0, h - 5 * gauss(std::hypot((x - 0.5) / 1.4, (z + 10) / 2.5), 1));
}
double leaningNotch(double x, double z) { return leaningNotchHeight(x, z, false); }
double leaningNotchPit(double x, double z) { return leaningNotchHeight(x, z, true); }

// A hole under the notch's line is not the notch's floor: the floor is no
// lower than the head, and the notch as wide as its walls leave it there.
TEST(Measure, TheIncisuresWidthPassesOverAHoleInItsFloor) {
  std::string err;
  Measurement plain, pitted;
  ASSERT_TRUE(measurePinna(reliefPlate(leaningNotch), plateMarks(), plain, err)) << err;
  ASSERT_TRUE(measurePinna(reliefPlate(leaningNotchPit), plateMarks(), pitted, err)) << err;
  ASSERT_TRUE(plain.value[6] && pitted.value[6]) << plain.why[6] << pitted.why[6];
  EXPECT_GT(*plain.value[6], 3.0);  // the notch, not the hole (2 mm)
  EXPECT_NEAR(*pitted.value[6], *plain.value[6], 0.1);
  ASSERT_TRUE(plain.value[0] && pitted.value[0]);
  EXPECT_NEAR(*pitted.value[0], *plain.value[0], 0.1);  // d1 ends at that floor
}

// Measured on `plate` stretched along x or z (`axis` 0 or 2) by 0.4% at a
// time, ten times, each of `measures` grows by as much, within 0.01 mm: it
// follows the surface smoothly, not in steps of the sampling (a fit steps
// its params by less).
void expectFollowsStretch(const Mesh& plate, int axis, const std::vector<size_t>& measures) {
  const std::map<std::string, Vec3> marks = plateMarks();
  std::string err;
  Measurement base;
  ASSERT_TRUE(measurePinna(plate, marks, base, err)) << err;
  for (size_t i : measures) ASSERT_TRUE(base.value[i]) << kMeasureNames[i];
  for (int k = 1; k <= 10; ++k) {
    const double s = 1 + 0.004 * k;
    Mesh stretched = plate;
    for (Vec3& p : stretched.positions) p[axis] *= s;
    std::map<std::string, Vec3> moved = marks;
    for (auto& [name, p] : moved) p[axis] *= s;
    Measurement m;
    ASSERT_TRUE(measurePinna(stretched, moved, m, err)) << err;
    for (size_t i : measures) {
      ASSERT_TRUE(m.value[i]) << kMeasureNames[i] << ", stretch " << s;
      EXPECT_NEAR(*m.value[i], *base.value[i] * s, 0.01) << kMeasureNames[i] << ", stretch " << s;
    }
  }
}

// Widths across the axis: d3 and d7 on the concha plate, and d7 on a notch
// whose walls are as steep as the plate's grid allows.
TEST(Measure, WidthsFollowASlightStretchOfTheSurface) {
  {
    SCOPED_TRACE("concha plate");
    expectFollowsStretch(reliefPlate(), 0, {2, 6});
  }
  const Mesh steep = reliefPlate(steepNotchHeight);
  Measurement m;
  std::string err;
  ASSERT_TRUE(measurePinna(steep, plateMarks(), m, err)) << err;
  ASSERT_TRUE(m.value[6]);
  EXPECT_NEAR(*m.value[6], 5, 0.05);
  SCOPED_TRACE("steep notch");
  expectFollowsStretch(steep, 0, {6});
}

// Heights along the axis: crests and walls follow the plate stretched along
// it, so d1, d2 and d4 grow with it.
TEST(Measure, HeightsFollowASlightStretchOfTheSurface) { expectFollowsStretch(reliefPlate(), 2, {0, 1, 3}); }

TEST(Measure, JsonHasExactlyTheTenKeys) {
  Measurement m;
  m.value[4] = 64.2;
  EXPECT_EQ(measurementJson(m),
            "{\"d1\": null, \"d2\": null, \"d3\": null, \"d4\": null, \"d5\": 64.20, \"d6\": null, \"d7\": null, "
            "\"d8\": null, \"theta1\": null, \"theta2\": null}");
}

TEST(Measure, ABuiltFileMeasuresLikeItsScript) {
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / "measure";
  fs::create_directories(dir);
  std::string ear = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear", glb = (dir / "ear.glb").string();
  test::ChildResult fromScript = test::runChild({"measure", ear, "--json", "--quality", "preview"});
  ASSERT_EQ(fromScript.status, 0) << fromScript.err;
  ASSERT_EQ(test::runChild({"build", ear, "-o", glb, "--quality", "preview"}).status, 0);
  // The .glb carries the landmarks in its extras, so the file alone gives the same figures.
  test::ChildResult fromFile = test::runChild({"measure", glb, "--json"});
  ASSERT_EQ(fromFile.status, 0) << fromFile.err;
  EXPECT_EQ(fromFile.out, fromScript.out);
  EXPECT_NE(fromFile.out.find("\"theta2\": "), std::string::npos);
  EXPECT_EQ(fromFile.out.find("\"theta2\": null"), std::string::npos) << fromFile.out;
}

}  // namespace
}  // namespace pinna

namespace pinna {
namespace {

// A plate: a disc d5 across swept along `path`, its rim `samples` round.
std::string discPlate(const char* path, int samples) {
  return std::string("part plate = sweep ") + path + " {\n samples " + std::to_string(samples) +
         "\n between 1\n up (0, 0, 1)\n cap flat\n key 0 disc(d5 / 2)\n key 1 disc(d5 / 2)\n}\n";
}

// Writes a script under the build's test output; returns its path.
std::string writeScript(const std::string& name, const std::string& src) {
  fs::path file = fs::path(PINNA_BUILD_DIR) / "test-out" / name;
  fs::create_directories(file.parent_path());
  std::ofstream(file) << src;
  return file.string();
}

// Fitting: targets inside the CIPIC range for the measures the ear follows.
TEST(Fit, TheEarMeasuresAsAskedWithinTolerance) {
  struct Target {
    double d5, d6, theta1;  // mm, mm, degrees
  };
  const Target targets[] = {{64.2, 29.1, 23.9}, {70, 33, 30}, {57.5, 26, 12}, {75, 31, 35}, {60, 34, 18}, {68, 24, 8}};
  const std::string ear = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  // Under the sanitizers, where each fit takes half a minute, the first two.
  const size_t count = test::kSanitized ? 2 : std::size(targets);
  for (size_t k = 0; k < count; ++k) {
    const Target& t = targets[k];
    SCOPED_TRACE(testing::Message() << t.d5 << " " << t.d6 << " " << t.theta1);
    Diagnostics d;
    FitResult r;
    ASSERT_TRUE(fitToMeasures(ear, EvalOptions{}, {{4, t.d5}, {5, t.d6}, {8, t.theta1}}, FitOptions{}, r, d))
        << d.formatBrief();
    EXPECT_TRUE(r.converged);
    EXPECT_LE(r.builds, 8);
    ASSERT_TRUE(r.measured.value[4] && r.measured.value[5] && r.measured.value[8]);
    EXPECT_NEAR(*r.measured.value[4], t.d5, 0.03 * t.d5);
    EXPECT_NEAR(*r.measured.value[5], t.d6, 0.03 * t.d6);
    EXPECT_NEAR(*r.measured.value[8], t.theta1, 2.0);
    // Fitted within its own, tighter tolerance.
    EXPECT_NEAR(*r.measured.value[4], t.d5, 0.006 * t.d5);
  }
}

TEST(Fit, AskedValuesThatDoNotBuildStartTheFitTowardTheScriptsOwn) {
  // A plate d5 tall with a post across it at z = 16.5..19.5 mm: a plate
  // shorter than 33 mm does not reach the post, and the union fails.
  const std::string src = test::plateAndPost("40 mm", "18 mm");
  const fs::path file = writeScript("fit-homeward.ear", src);
  EvalOptions asked;
  asked.defines = {{"d5", "30 mm"}};
  Diagnostics first;
  Scene s = evaluateFile(file.string(), asked, first);
  ASSERT_FALSE(first.hasErrors()) << first.formatBrief();
  BuildOptions bo;
  bo.quality = Quality::Preview;
  buildScene(s, bo, first);
  ASSERT_TRUE(first.hasErrors()) << "the asked plate should not reach the post";
  Diagnostics d;
  FitResult r;
  ASSERT_TRUE(fitToMeasures(file.string(), EvalOptions{}, {{4, 30.0}}, FitOptions{}, r, d)) << d.formatBrief();
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_EQ(r.homeward, 0.5);
  EXPECT_FALSE(r.converged);
  ASSERT_EQ(r.defines.size(), 1u);
  double param = std::stod(r.defines[0].value);
  EXPECT_GE(param, 33.0);  // it still builds
  EXPECT_LE(param, 35.0);  // started halfway (35 mm), then went toward 30
  ASSERT_TRUE(r.measured.value[4]);
  // It hands out the preview build of those params, the one it measured.
  EvalOptions fitted;
  fitted.defines = r.defines;
  Diagnostics again;
  Scene at = evaluateFile(file.string(), fitted, again);
  std::vector<ExportNode> rebuilt = buildScene(at, bo, again);
  ASSERT_EQ(rebuilt.size(), 1u) << again.formatBrief();
  ASSERT_EQ(r.nodes.size(), 1u);
  EXPECT_TRUE(r.nodes[0].mesh.positions == rebuilt[0].mesh.positions);
  EXPECT_TRUE(r.nodes[0].mesh.faceVerts == rebuilt[0].mesh.faceVerts);
}

TEST(Fit, AFinalBuildThatFailsAtTheFittedValuesIsWalkedTowardTheScriptsOwn) {
  // A rod of radius 4 mm through a plate 0.8 mm thick and d5 across, blended
  // 5 mm wide. A preview does not blend, so every plate builds and measures
  // d5; at final quality the band covers nearly all of a plate under 18 mm,
  // and that blend is refused. Asked for 16 mm, the preview steps reach it,
  // and the final builds must walk the param back toward the script's 30 mm.
  const std::string src = std::string("param d5 = 30 mm\n") + test::kDisc +
                          "path through {\n start (0, -12 mm, 0)\n line (0, 0, 0)\n}\n"
                          "path thick {\n start (0, -6.4 mm, 0)\n line (0, -5.6 mm, 0)\n}\n"
                          "part rod = sweep through {\n samples 24\n between 4\n up (0, 0, 1)\n cap flat\n"
                          " key 0 disc(4 mm)\n key 1 disc(4 mm)\n}\n" +
                          discPlate("thick", 128) + "export blend(rod, plate, radius: 5 mm)\n";
  const fs::path file = writeScript("fit-final-homeward.ear", src);
  auto buildAt = [&](const std::string& d5, Quality q, Diagnostics& d) {
    EvalOptions asked;
    asked.defines = {{"d5", d5}};
    Scene s = evaluateFile(file.string(), asked, d);
    EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
    BuildOptions bo;
    bo.quality = q;
    return buildScene(s, bo, d);
  };
  {
    Diagnostics preview, final;
    EXPECT_EQ(buildAt("16 mm", Quality::Preview, preview).size(), 1u) << preview.formatBrief();
    EXPECT_TRUE(buildAt("16 mm", Quality::Final, final).empty());
    ASSERT_TRUE(final.hasErrors()) << "the asked plate should not blend at final quality";
    EXPECT_NE(final.all()[0].message.find("the band within the radius covers"), std::string::npos)
        << final.formatBrief();
  }
  FitOptions fo;
  fo.quality = Quality::Final;
  Diagnostics d;
  FitResult r;
  ASSERT_TRUE(fitToMeasures(file.string(), EvalOptions{}, {{4, 16.0}}, fo, r, d)) << d.formatBrief();
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_EQ(r.homeward, 0.5);  // 16 mm and the fit's own steps near it failed; 23 mm built
  EXPECT_FALSE(r.converged);
  EXPECT_GE(r.finalBuilds, 2);
  ASSERT_EQ(r.defines.size(), 1u);
  const double param = std::stod(r.defines[0].value);
  EXPECT_GE(param, 17.0);
  EXPECT_LE(param, 23.0 + 1e-9);  // from halfway home, polished back toward 16
  ASSERT_TRUE(r.measured.value[4]);
  EXPECT_NEAR(*r.measured.value[4], param, 0.01 * param);
  // The params it hands out build at final quality, into the very ear the
  // fit ended on and hands out with them (its last builds were refused).
  Diagnostics again;
  std::vector<ExportNode> rebuilt = buildAt(r.defines[0].value, Quality::Final, again);
  ASSERT_EQ(rebuilt.size(), 1u) << again.formatBrief();
  ASSERT_EQ(r.nodes.size(), 1u);
  EXPECT_FALSE(r.diags.hasErrors());
  EXPECT_TRUE(r.nodes[0].mesh.positions == rebuilt[0].mesh.positions);
  EXPECT_TRUE(r.nodes[0].mesh.faceVerts == rebuilt[0].mesh.faceVerts);
  EXPECT_GT(r.timings.blend, 0.0);  // a final build's stage times
}

TEST(Fit, AStepThatCarriesAMeasureNotAskedForAwayIsRefused) {
  // An oval plate 4 mm shorter than d5 (so the fit must raise the param past
  // what it measures) and 20 mm wide, but 35 mm wide once d5 passes 44 mm:
  // asked for a 42 mm plate, the fit's steps toward a param of 46 mm would
  // widen it, and d6, not asked for, would jump from 20 to 35 mm.
  const std::string src = std::string("param d5 = 42 mm\n"
                                      "param w = 20 mm + clamp((d5 - 44 mm) * 100, 0 mm, 15 mm)\n") +
                          test::kOval +
                          "path thick {\n start (0, -8 mm, 0)\n line (0, -4 mm, 0)\n}\n"
                          "part plate = sweep thick {\n samples 64\n between 1\n up (0, 0, 1)\n cap flat\n"
                          " key 0 oval(w, d5 - 4 mm)\n key 1 oval(w, d5 - 4 mm)\n}\n"
                          "export plate\n";
  const fs::path file = writeScript("fit-strays.ear", src);
  Diagnostics d;
  FitResult r;
  ASSERT_TRUE(fitToMeasures(file.string(), EvalOptions{}, {{4, 42.0}}, FitOptions{}, r, d)) << d.formatBrief();
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_TRUE(r.measured.value[4] && r.measured.value[5]);
  EXPECT_NEAR(*r.measured.value[5], 20.0, 0.5);  // still the plate's own width
  ASSERT_EQ(r.defines.size(), 1u);
  EXPECT_LE(std::stod(r.defines[0].value), 44.15);  // short of the widening
  EXPECT_GT(*r.measured.value[4], 39.0);  // it went as far toward 42 as it could
  EXPECT_FALSE(r.converged);
}

TEST(Fit, AnErrorPastTheKneeCountsLinearly) {
  // Within the knee (3 mm here, each tolerance 1 mm) the square of the error
  // in tolerances; beyond it each further tolerance adds twice the knee, so
  // a measure 20 mm out gains 6, not 39, by coming 1 mm closer, and cannot
  // pay for another measure's 6 mm (36) with it.
  EXPECT_DOUBLE_EQ(meritTerm(0.5, 1, 3), 0.25);
  EXPECT_DOUBLE_EQ(meritTerm(-2, 1, 3), 4);
  EXPECT_DOUBLE_EQ(meritTerm(3, 1, 3), 9);
  EXPECT_DOUBLE_EQ(meritTerm(4, 1, 3), 15);
  EXPECT_DOUBLE_EQ(meritTerm(20, 1, 3) - meritTerm(19, 1, 3), 6);
  EXPECT_NEAR(meritTerm(3 + 1e-9, 1, 3) - meritTerm(3 - 1e-9, 1, 3), 2e-9 * 6, 1e-12);  // no kink
  // In other units: a 0.2 mm tolerance and a 1.2 mm knee (0.5% and 3% of 40 mm).
  EXPECT_NEAR(meritTerm(0.4, 0.2, 1.2), 4, 1e-9);
  EXPECT_NEAR(meritTerm(2.4, 0.2, 1.2), 6 * (2 * 12 - 6), 1e-9);
}

TEST(Fit, TheFinalPolishAimsThePreviewPastWhatSmoothingTakesOff) {
  // A disc d5 across and 4 mm thick, its rim a polygon of 12 sides,
  // smoothed at final quality: subdivision draws the corners in toward the
  // smooth curve they control, so the final disc measures about 4% less
  // across than its preview, beyond the polish's 1.5%. The preview steps
  // reach 25 mm first; the polish must go past it by what the smoothing
  // takes off, and hand out the final build of the params it hands out.
  // (A pure offset is closed by either of the polish's two ways, so this
  // guards the polish's result and bookkeeping, not which way wins.)
  const std::string src = std::string("param d5 = 30 mm\n") + test::kDisc +
                          "path thick {\n start (0, -8 mm, 0)\n line (0, -4 mm, 0)\n}\n" +
                          discPlate("thick", 12) + "export smooth(plate, level: 2)\n";
  const fs::path file = writeScript("fit-polish.ear", src);
  auto measureAt = [&](const std::string& d5, Quality q, std::vector<ExportNode>& nodes) {
    EvalOptions asked;
    asked.defines = {{"d5", d5}};
    Diagnostics d;
    Scene s = evaluateFile(file.string(), asked, d);
    BuildOptions bo;
    bo.quality = q;
    nodes = buildScene(s, bo, d);
    EXPECT_EQ(nodes.size(), 1u) << d.formatBrief();
    Measurement m;
    std::string err;
    EXPECT_TRUE(!nodes.empty() && measurePinna(nodes[0].mesh, placedLandmarks(s), m, err)) << err;
    return m.value[4].value_or(0.0);
  };
  std::vector<ExportNode> nodes;
  const double preview = measureAt("25 mm", Quality::Preview, nodes);
  const double final = measureAt("25 mm", Quality::Final, nodes);
  EXPECT_NEAR(preview, 25.0, 0.1);
  EXPECT_LT(final, 25.0 * (1 - 0.02)) << "the smoothing should take off more than the polish's tolerance";
  FitOptions fo;
  fo.quality = Quality::Final;
  Diagnostics d;
  FitResult r;
  ASSERT_TRUE(fitToMeasures(file.string(), EvalOptions{}, {{4, 25.0}}, fo, r, d)) << d.formatBrief();
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.finalBuilds, 2);  // the first final build, then one round
  ASSERT_TRUE(r.measured.value[4]);
  EXPECT_NEAR(*r.measured.value[4], 25.0, 0.015 * 25.0);
  ASSERT_EQ(r.defines.size(), 1u);
  EXPECT_GT(std::stod(r.defines[0].value), 25.0 + 0.5);
  // What it hands out is the final build of the params it hands out, and
  // measures what it reports.
  std::vector<ExportNode> rebuilt;
  EXPECT_DOUBLE_EQ(measureAt(r.defines[0].value, Quality::Final, rebuilt), *r.measured.value[4]);
  ASSERT_EQ(r.nodes.size(), 1u);
  ASSERT_EQ(rebuilt.size(), 1u);
  EXPECT_TRUE(r.nodes[0].mesh.positions == rebuilt[0].mesh.positions);
  EXPECT_TRUE(r.nodes[0].mesh.faceVerts == rebuilt[0].mesh.faceVerts);
}

TEST(Fit, TargetsFromTheCommandLineAreTheOverriddenMeasureParams) {
  Diagnostics d;
  std::string src = "param d5 = 64 mm\nparam theta1 = 20 deg\nparam width = 3 mm\n";
  Scene s = test::evalString(src, d, {}, {{"d5", "70"}, {"theta1", "30 deg"}, {"width", "4"}});
  std::map<int, double> t = measureTargets(s);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_NEAR(t[4], 70, 1e-12);
  EXPECT_NEAR(t[8], 30, 1e-12);
}

}  // namespace
}  // namespace pinna
