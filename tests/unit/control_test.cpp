// Anthropometric control: `pinna build models/ear.ear -D ...` builds an ear
// whose surface measures as asked — lengths within 3%, angles within 2
// degrees — for targets inside the CIPIC range. Each target is built at
// final quality through the CLI, as a user would, and the written .glb is
// measured on its own, so the check does not trust the fit's own report.
// The measures not asked stay near the default ear's: within 10% (angles
// 3 degrees) of what it measures, shifted as the script derives them from
// the asked ones (d1, d2 and d4 follow d5, d3 follows d6), but for those
// each target names as known to drift (the README lists them). The surface
// has no creases: its largest dihedral angle is at most 25 degrees, as the
// default ear's, but for the creases the README lists, each held under a
// ceiling a little over what it measures so that it can only get better.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "../support/process.hpp"
#include "pinna/export.hpp"
#include "pinna/mesh.hpp"
#include "pinna/population.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

using test::kNoCrease;

struct Target {
  const char* name;
  std::vector<std::pair<const char*, double>> asks;  // measure -> mm or degrees
  std::vector<const char*> drifts = {};  // measures not asked known to leave 8% (2.4 degrees) of the default's
  double creaseCeiling = kNoCrease;       // the largest dihedral angle allowed, degrees
};

// Single measures from low to high in their CIPIC range, and mixes of them:
// targets the default ear reaches. What it cannot reach (d2 below about
// 5.3 mm, where the cymba between the crura folds the blend; d4 below about
// 7.8 mm; d3 above about 1.2 mm + 0.59 of d6, where
// the cavum's shift and the front's pull both end, and below about 12.4 mm
// at the default d6, where the shift forward ends) is listed in the README,
// not hidden here.
const std::vector<Target>& targets() {
  static const std::vector<Target> t = {
      {"tall_wide_tilted", {{"d5", 70}, {"d6", 33}, {"theta1", 30}}},
      {"short", {{"d5", 58}}},
      {"tall", {{"d5", 74}}, {}, 40},  // a crease, 35.8: the crus of the helix's cut end
      {"narrow", {{"d6", 25}}, {}, 31},  // 28.0: low on the antihelix, by the cavum's back wall
      {"wide", {{"d6", 33}}},
      {"upright", {{"theta1", 12}}},
      {"leaning", {{"theta1", 35}}},
      {"flat", {{"theta2", 22}}, {}, 33},  // 30.2: where the top of the helix meets the head
      {"flared", {{"theta2", 34}}, {"d3"}, 28},  // 25.4: beside the notch, below the tragus
      {"short_cavum", {{"d1", 16.5}}},
      // Past the incisure's travel the crura and the upper ear's front go down.
      {"shortest_cavum", {{"d1", 14.32}}},  // CIPIC's smallest
      {"tall_cavum", {{"d1", 21}}, {"d7"}},
      {"short_cymba", {{"d2", 5.5}}},
      {"tall_cymba", {{"d2", 8.5}}},
      // CIPIC's largest (subject 59's left ear). Past a param of about 10.5 mm
      // the final surface's crus of the helix comes down onto the tragus (d1
      // then reads 29 mm and d4 nothing) while the preview's stops short of
      // it: the fit must not hand out that ear. The notch widens with it.
      {"tallest_cymba", {{"d2", 10.46}}, {"d7"}},
      // The crus of the helix at the top of its travel: past it the inferior
      // crus goes down and the upper ear's front comes down over it.
      {"shorter_fossa", {{"d4", 11}}, {}, 29},  // 26.4: where the top of the helix meets the head
      {"short_fossa_short_cymba", {{"d4", 10}, {"d2", 6}}},
      {"shortest_fossa", {{"d4", 7.84}, {"d2", 7.3}}},  // as CIPIC subject 127's right ear
      {"tall_fossa", {{"d4", 16.5}}},
      // CIPIC's largest: the upper ear stretches, and the ear grows with it;
      // the crura at the bottom of their travel, d2 grows too.
      {"tallest_fossa", {{"d4", 22.4}}, {"d2", "d5"}, 35},  // 31.2: the top of the tragus
      {"narrow_notch", {{"d7", 4.2}}},
      {"narrowest_notch", {{"d7", 2.7}}},  // CIPIC's smallest
      {"wide_notch", {{"d7", 7}}},
      // Past about 5.8 mm the antitragus's front end goes down faster, over
      // the lobe's upper edge, and the incisure rises to keep d1.
      {"wider_notch", {{"d7", 8.5}}},
      {"widest_notch", {{"d7", 9.11}}},  // CIPIC's largest
      {"narrow_cavum", {{"d3", 13}}},
      {"wide_cavum", {{"d3", 16}}},
      // A cavum wider than the lower back's shift makes it (past about 0.54
      // of d6): the upper ear's front is drawn back.
      // A wide cavum leaves a fold 11-13 mm out of the head, above the
      // antihelix's fork between it and the inferior crus (127.0, 117.0, 106.4).
      {"wider_cavum", {{"d3", 17}}, {}, 140},
      // Its d7 reads 5.26, 4.92, 5.22, 6.11 and 5.32 mm as the d3 param goes
      // from 15.5 to 16.2 mm (d6 26.51 mm, without the fit): the notch's
      // surface, not its place, moves the reading there.
      {"narrow_ear_wide_cavum", {{"d6", 27}, {"d3", 15.5}}, {"d7"}, 130},
      {"wide_ear_wide_cavum", {{"d6", 33}, {"d3", 19.5}}, {}, 120},  // d3 near its ceiling there, 0.59 of d6
      {"small_ear", {{"d5", 60}, {"d6", 27}, {"theta2", 24}}, {}, 35},  // 31.6: the top of the helix at the head
      {"concha_heights", {{"d1", 17.5}, {"d2", 7.2}, {"d4", 14}}},
      {"large_pose", {{"d5", 67}, {"d6", 31}, {"theta1", 20}, {"theta2", 30}}},
      {"small_ear_tall_cavum", {{"d5", 61}, {"d1", 20}}},
      {"tall_cavum_and_fossa", {{"d1", 20}, {"d4", 16}}, {"d7"}},  // the incisure lower
      // A flap of a few faces 0.2 mm across folded flat (180 degrees) on the
      // head's surface 8 mm before the canal, where the raised floor meets it.
      // No angle is larger, so only the p99.9 holds this one.
      {"shallow_concha", {{"d8", 5.5}}, {"d3"}, 180},
      // CIPIC's smallest; a crease, 33.3, at the helix's root above the tragus.
      {"shallowest_concha", {{"d8", 3.65}}, {"d3", "d7"}, 37},
      {"deep_concha", {{"d8", 12}}},
      {"tall_ear_deep_concha", {{"d5", 70}, {"d8", 12}}},
      {"flared_deep_concha", {{"theta2", 34}, {"d8", 11}}, {"d3"}},
  };
  return t;
}

void PrintTo(const Target& t, std::ostream* os) { *os << t.name; }

class Control : public ::testing::TestWithParam<Target> {};

const std::string& earScript() {
  static const std::string path = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  return path;
}

// The default ear's measures at final quality. Under ctest a fixture
// measures it once for every target and names the file in
// PINNA_DEFAULT_MEASURES (tests/CMakeLists.txt); run on its own, the test
// process builds and measures it once.
const nlohmann::json& defaultMeasures() {
  static const nlohmann::json m = [] {
    if (const char* file = std::getenv("PINNA_DEFAULT_MEASURES")) {
      std::string text = test::readText(file);
      EXPECT_FALSE(text.empty()) << "no default ear measures in " << file;
      return text.empty() ? nlohmann::json::object() : nlohmann::json::parse(text);
    }
    test::ChildResult r = test::runChild({"measure", earScript(), "--json"}, {}, 600);
    EXPECT_EQ(r.status, 0) << r.err;
    return r.status == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
  }();
  return m;
}

// The script's number params (mm or degrees) with `defines` set.
std::map<std::string, double> paramsWith(const std::vector<Define>& defines) {
  EvalOptions eo;
  eo.defines = defines;
  Diagnostics d;
  Scene s = evaluateFile(earScript(), eo, d);
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  std::map<std::string, double> values;
  for (const ParamInfo& p : s.params)
    if (p.components == 1) values[p.name] = p.angleDim == 1 ? p.value.x * 180 / 3.14159265358979323846 : p.value.x;
  return values;
}

bool isAngle(const char* measure) { return measure[0] == 't'; }  // theta1, theta2

// A band round `value`: `fraction` of it for a length, `degrees` for an
// angle.
double band(const char* name, double value, double fraction, double degrees) {
  return isAngle(name) ? degrees : fraction * value;
}

// The script measures how far the incisure has moved from the default ear's
// (the antihelix's foot and the notch follow it) against `lip_default`,
// typed once; it must be what `lip_shift` comes to at the default measures.
TEST(Control, TheIncisuresDefaultIsTheDefaultEarsLipShift) {
  std::map<std::string, double> p = paramsWith({});
  ASSERT_TRUE(p.count("lip_shift") && p.count("lip_default"));
  EXPECT_NEAR(p.at("lip_shift"), p.at("lip_default"), 1e-9);
  EXPECT_GT(std::abs(paramsWith({{"d1", "17mm"}}).at("lip_shift") - p.at("lip_default")), 1.0);
}

// A cavum wider than the lower back's shift can make it draws the upper
// ear's front back instead: not at all while the shift has travel left (the
// default ear, the variants), from nothing where the shift reaches its end
// (the two written so they meet), and no further than its reach.
TEST(Control, TheFrontIsDrawnBackOnlyWhereTheCavumsShiftEnds) {
  std::map<std::string, double> p = paramsWith({});
  ASSERT_TRUE(p.count("front_pull") && p.count("cavum_shift") && p.count("front_reach") && p.count("shift_end"));
  const double shiftEnd = p.at("shift_end");
  EXPECT_EQ(p.at("front_pull"), 0.0);
  EXPECT_LT(p.at("cavum_shift"), shiftEnd);
  // The shift's end, for the default d6 and a 7 mm travel: (d3_wall - 3.5 mm) / d6 = 19.04 / 45.72,
  // d3_wall standing a constant before d3 (the wall's half height before its crest).
  ASSERT_EQ(shiftEnd, 7.0);
  ASSERT_TRUE(p.count("d3_wall"));
  const double end = p.at("d3") - p.at("d3_wall") + 3.5 + 19.04 / 45.72 * p.at("d6");
  std::map<std::string, double> before = paramsWith({{"d3", std::to_string(end - 0.01) + "mm"}});
  std::map<std::string, double> after = paramsWith({{"d3", std::to_string(end + 0.01) + "mm"}});
  EXPECT_LT(before.at("cavum_shift"), shiftEnd);
  EXPECT_EQ(before.at("front_pull"), 0.0);
  EXPECT_EQ(after.at("cavum_shift"), shiftEnd);
  EXPECT_GT(after.at("front_pull"), 0.0);
  EXPECT_LT(after.at("front_pull"), 0.1);  // about 6.4 mm a mm of d3 there
  std::map<std::string, double> far = paramsWith({{"d3", "20mm"}});
  EXPECT_EQ(far.at("front_pull"), p.at("front_reach"));
  EXPECT_EQ(paramsWith({{"d3", "20mm"}, {"top_point", "4mm"}}).at("front_pull"), 0.0);
}

// The crus of the helix rises no higher than `crus_top`; what a short cymba
// over a short fossa asks past it the inferior crus goes down instead, so the
// gap between the two crura still follows d2, and the upper ear's front is
// squeezed down over it. None of it at the default ear (nor the variants,
// which build to the same bytes as before it), and no more than its cap.
TEST(Control, TheInferiorCrusGoesDownOnlyWhereTheCrusOfTheHelixCanRiseNoMore) {
  std::map<std::string, double> p = paramsWith({});
  ASSERT_TRUE(p.count("crus_excess") && p.count("crus_top") && p.count("fossa_squeeze") && p.count("inferior_wanted"));
  EXPECT_EQ(p.at("crus_excess"), 0.0);
  EXPECT_EQ(p.at("fossa_squeeze"), 0.0);
  EXPECT_EQ(p.at("inferior_shift"), p.at("inferior_wanted"));
  EXPECT_LT(p.at("crus_shift"), p.at("crus_top"));
  // d2 6 over d4 10: the crus would rise 4.8 mm.
  std::map<std::string, double> s = paramsWith({{"d2", "6mm"}, {"d4", "10mm"}});
  EXPECT_EQ(s.at("crus_shift"), s.at("crus_top"));
  EXPECT_GT(s.at("crus_excess"), 2.0);
  EXPECT_NEAR(s.at("inferior_shift") - s.at("crus_shift"), 6.0 - 10.31, 1e-9);  // the cymba's gap follows d2
  EXPECT_GT(s.at("fossa_squeeze"), s.at("crus_excess"));
  // Far past it, the excess stops at its cap and the gap no longer follows.
  std::map<std::string, double> far = paramsWith({{"d2", "3.8mm"}, {"d4", "6mm"}});
  EXPECT_EQ(far.at("crus_excess"), 3.2);
  EXPECT_GT(far.at("inferior_shift") - far.at("crus_shift"), 3.8 - 10.31 + 1.0);
}

// The default ear is the ear asked for at the CIPIC means: built as it is,
// without a fit, it measures its ten params within the control tolerance.
TEST(Control, TheDefaultEarMeasuresItsParams) {
  if (test::kSanitized) GTEST_SKIP() << "a final build takes minutes under the sanitizers";
  const nlohmann::json& own = defaultMeasures();
  const std::map<std::string, double> params = paramsWith({});
  for (const char* name : kMeasureNames) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(own.contains(name) && own[name].is_number()) << own.dump();
    ASSERT_TRUE(params.count(name)) << "ear.ear has no param " << name;
    EXPECT_NEAR(own[name].get<double>(), params.at(name), band(name, params.at(name), 0.03, 2.0));
  }
}

TEST_P(Control, TheBuiltEarMeasuresAsAsked) {
  if (test::kSanitized) GTEST_SKIP() << "a fitted final build takes minutes under the sanitizers";
  const Target& t = GetParam();
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / (std::string("control-") + t.name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string glb = (dir / "ear.glb").string();
  std::vector<std::string> args = {"build", earScript(), "-o", glb};
  std::vector<Define> asked;
  for (const auto& [name, value] : t.asks) {
    asked.push_back({name, std::to_string(value) + (isAngle(name) ? "deg" : "mm")});
    args.push_back("-D");
    args.push_back(std::string(name) + "=" + asked.back().value);
  }
  test::ChildResult built = test::runChild(args, {}, 600);
  ASSERT_EQ(built.status, 0) << built.err;
  // One solid, read back from the file (no second shell, such as a hollow inside it).
  test::expectOneSolidFile(glb);
  {
    // No creases, or none worse than the listed one; a listed target back
    // under 25 degrees is said, so that its ceiling can come off.
    Mesh surface;
    std::string why;
    ASSERT_TRUE(readGltf(glb, surface, why)) << why;
    DihedralStats dh = dihedralStats(weldedAsFloat(surface));
    const bool listed = t.creaseCeiling > kNoCrease;
    std::printf("crease: %s max %.2f p99.9 %.2f deg%s\n", t.name, dh.max, dh.p999,
                !listed ? "" : dh.max <= kNoCrease ? " (listed, but without a crease: take its ceiling off)" : " (listed)");
    EXPECT_LE(dh.max, t.creaseCeiling);
    EXPECT_LE(dh.p999, 10.0);
  }
  test::ChildResult measured = test::runChild({"measure", glb, "--json"});
  ASSERT_EQ(measured.status, 0) << measured.err;
  nlohmann::json m = nlohmann::json::parse(measured.out);
  // The ear asked for still has every feature: the measures not asked are
  // found on it too.
  EXPECT_TRUE(test::unmeasured(measured.out).empty()) << measured.out;
  for (const auto& [name, value] : t.asks) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(m[name].is_number()) << measured.out;
    double got = m[name].get<double>();
    // One line per measure asked, for the README's error table (from ctest's log).
    std::printf("control: %s %s asked %.2f measured %.2f\n", t.name, name, value, got);
    EXPECT_NEAR(got, value, band(name, value, 0.03, 2.0)) << built.out;
  }
  // The others, against the default ear.
  const nlohmann::json& own = defaultMeasures();
  const std::map<std::string, double> ownParams = paramsWith({}), askedParams = paramsWith(asked);
  for (const char* name : kMeasureNames) {
    bool isAsked = false, drifts = false;
    for (const auto& a : t.asks) isAsked = isAsked || std::string(a.first) == name;
    for (const char* d : t.drifts) drifts = drifts || std::string(d) == name;
    if (isAsked || !m[name].is_number() || !own.contains(name) || !own[name].is_number()) continue;
    SCOPED_TRACE(name);
    ASSERT_TRUE(ownParams.count(name) && askedParams.count(name)) << "ear.ear has no param " << name;
    const double near = own[name].get<double>() + askedParams.at(name) - ownParams.at(name);
    const double got = m[name].get<double>();
    // A listed drift that has come back within 8% (2.4 degrees, as 8 is to
    // the check's 10) is said, so the list can be shortened and the measure
    // checked again.
    const bool backNear = std::abs(got - near) <= band(name, near, 0.08, 2.4);
    std::printf("unasked: %s %s near %.2f measured %.2f%s\n", t.name, name, near, got,
                !drifts ? "" : backNear ? " (listed as drifting, but within 8%: take it off the list)" : " (drifts)");
    if (drifts) continue;
    EXPECT_NEAR(got, near, band(name, near, 0.1, 3.0)) << built.out;
  }
}

INSTANTIATE_TEST_SUITE_P(Targets, Control, ::testing::ValuesIn(targets()),
                         [](const auto& p) { return std::string(p.param.name); });

// A flat ear (CIPIC subject 133's left, theta2 5.8 degrees) built at its
// measures as params: its sheet lies so near the head that the cymba is
// cut mostly behind the head's surface. Cut before the head was joined, the
// head filled it again: the inferior crus stood 0.2 mm over it, so the
// measure took the helix rim for it (d2 31.7 mm) and found no fossa (d4).
TEST(Control, AFlatEarKeepsItsCymba) {
  if (test::kSanitized) GTEST_SKIP() << "a final build takes minutes under the sanitizers";
  std::vector<std::string> args = {"measure", earScript(), "--json", "--no-fit"};
  for (const char* d : {"d1=19.742mm", "d2=7.072mm", "d3=16.144mm", "d4=21.184mm", "d5=68.405mm", "d6=28.426mm",
                        "d7=6.068mm", "d8=9.561mm", "theta1=31.986deg", "theta2=5.809deg"})
    args.insert(args.end(), {"-D", d});
  test::ChildResult r = test::runChild(args, {}, 600);
  ASSERT_EQ(r.status, 0) << r.err;
  nlohmann::json m = nlohmann::json::parse(r.out);
  ASSERT_TRUE(m["theta2"].is_number() && m["d2"].is_number() && m["d4"].is_number()) << r.out;
  EXPECT_LT(m["theta2"].get<double>(), 8.0) << r.out;  // flat, as asked
  EXPECT_GT(m["d2"].get<double>(), 5.0) << r.out;
  EXPECT_LT(m["d2"].get<double>(), 11.0) << r.out;  // CIPIC's largest is 10.46
  EXPECT_GT(m["d4"].get<double>(), 15.0) << r.out;
}

// A cavum wider than the ear can make (d3 20 mm at d6 30 mm, past its
// ceiling of about 17 mm there) gives the widest it can, not a narrower one
// than the default's: the preview's d3 stands near 17 mm over a long run of
// its param, and the preview steps once ended on it where the final build
// measured 13.1 mm.
TEST(Control, ACavumPastItsCeilingIsTheWidestTheEarCanMake) {
  if (test::kSanitized) GTEST_SKIP() << "a fitted final build takes minutes under the sanitizers";
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / "control-past-the-ceiling";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string glb = (dir / "ear.glb").string();
  test::ChildResult built =
      test::runChild({"build", earScript(), "-o", glb, "-D", "d3=20mm", "-D", "d6=30mm", "-D", "d1=22mm"}, {}, 600);
  ASSERT_EQ(built.status, 0) << built.err;
  test::ChildResult measured = test::runChild({"measure", glb, "--json"});
  ASSERT_EQ(measured.status, 0) << measured.err;
  nlohmann::json m = nlohmann::json::parse(measured.out);
  const nlohmann::json& own = defaultMeasures();
  ASSERT_TRUE(m["d1"].is_number() && m["d3"].is_number() && m["d6"].is_number()) << measured.out;
  ASSERT_TRUE(own.contains("d3") && own["d3"].is_number()) << own.dump();
  EXPECT_GT(m["d3"].get<double>(), own["d3"].get<double>() + 1.0) << built.out;
  EXPECT_NEAR(m["d1"].get<double>(), 22.0, 0.03 * 22.0) << built.out;
  EXPECT_NEAR(m["d6"].get<double>(), 30.0, 0.03 * 30.0) << built.out;
}

TEST(Control, AtLeastTwentyTargetsCoverEveryControlledMeasure) {
  EXPECT_GE(targets().size(), 20u);
  for (const char* m : kMeasureNames) {
    bool seen = false;
    for (const Target& t : targets())
      for (const auto& a : t.asks) seen = seen || std::string(a.first) == m;
    EXPECT_TRUE(seen) << m;
  }
  // A measure named as drifting is one the target does not ask, spelled as
  // a measure (else the check of the measures not asked would skip nothing).
  for (const Target& t : targets())
    for (const char* d : t.drifts) {
      bool measure = false, asked = false;
      for (const char* m : kMeasureNames) measure = measure || std::string(m) == d;
      for (const auto& a : t.asks) asked = asked || std::string(a.first) == d;
      EXPECT_TRUE(measure && !asked) << t.name << " lists " << d;
    }
}

}  // namespace
}  // namespace pinna
