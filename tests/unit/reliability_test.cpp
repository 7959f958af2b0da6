// Reliability of the `pinna` executable: failures at every stage become
// diagnostics with the right exit status and leave no broken file; hostile
// scripts stop fast in little memory; outputs are byte-for-byte repeatable;
// every shipped model builds to a valid, watertight file, and every human one
// has all ten CIPIC measures; and the default ear's cavum has its floor at
// the head behind the canal.
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <queue>

#include "../support/process.hpp"
#include "../support/solid_check.hpp"
#include "pinna/scene.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

fs::path outDir(const std::string& name) {
  fs::path d = fs::path(PINNA_BUILD_DIR) / "test-out" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

// Two blended, smoothed crossing rods: every build stage runs, in well under a second.
const char* kRods = R"(section disc {
  start (2, 0)
  curve (2, 1.1), (1.1, 2), (0, 2)
  smooth (-2, 1.1), (-2, 0)
  smooth (-1.1, -2), (0, -2)
  smooth (2, -1.1), (2, 0)
}
path xa {
  start (-8, 0, 0)
  line (8, 0, 0)
}
path za {
  start (0, 0.5, -8)
  line (0, 0.5, 8)
}
part a = sweep xa {
  samples 32
  key 0 disc
  key 1 disc
}
part b = sweep za {
  samples 32
  key 0 disc
  key 1 disc
}
part rods = blend(a, b, radius: 1 mm)
export smooth(rods, level: 1)
)";

// Files other than those expected in `dir`: temporaries left behind.
std::vector<std::string> strayFiles(const fs::path& dir, const std::set<std::string>& expected) {
  std::vector<std::string> stray;
  for (const auto& e : fs::directory_iterator(dir))
    if (!expected.count(e.path().filename().string())) stray.push_back(e.path().filename().string());
  return stray;
}

struct Fault {
  const char* spec;
  const char* stage;  // the words the diagnostic must contain
  int status;
  const char* at;     // "line:col" of the statement it must name
};

TEST(Reliability, AFailureAtAnyStageIsADiagnosticAndWritesNothing) {
  fs::path dir = outDir("faults");
  std::string script = write(dir / "rods.ear", kRods);
  const Fault faults[] = {
      {"evaluate:alloc", "out of memory in the evaluate stage", 3, "1:1"},
      {"sweep:alloc", "internal error in the sweep stage of part 'a': out of memory", 3, "16:1"},
      {"check:alloc", "internal error in the check stage of part 'a': out of memory", 3, "16:1"},
      {"union:alloc", "internal error in the union stage of part 'rods': out of memory", 3, "26:1"},
      {"union:cgal", "internal error in the union stage of part 'rods': CGAL ERROR", 3, "26:1"},
      {"blend:alloc", "internal error in the blend stage of part 'rods': out of memory", 3, "26:1"},
      {"smooth:alloc", "internal error in the smooth stage of this part: out of memory", 3, "27:8"},
      {"smooth:osd", "internal error in the smooth stage of this part: OpenSubdiv: a fault injected", 3, "27:8"},
      {"encode:alloc", "internal error in the encode stage: out of memory", 3, "27:1"},
      {"encode:gltf", "internal error in the encode stage: tinygltf could not write", 3, "27:1"},
  };
  for (const Fault& f : faults) {
    SCOPED_TRACE(f.spec);
    fs::path out = dir / "rods.glb";
    test::ChildResult r = test::runChild({"build", script, "-o", out.string()}, {std::string("PINNA_FAULT=") + f.spec});
    EXPECT_EQ(r.status, f.status) << r.err;
    EXPECT_NE(r.err.find(f.stage), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("rods.ear:" + std::string(f.at) + ": error:"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("Aborted"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(strayFiles(dir, {"rods.ear"}), std::vector<std::string>{});
  }
  // Without a fault the same build succeeds, so the faults above were the only cause.
  test::ChildResult ok = test::runChild({"build", script, "-o", (dir / "rods.glb").string()});
  EXPECT_EQ(ok.status, 0) << ok.err;
}

TEST(Reliability, AWriteThatFailsHalfWayKeepsThePreviousFile) {
  fs::path dir = outDir("truncate");
  std::string script = write(dir / "rods.ear", kRods);
  for (const char* ext : {".glb", ".gltf", ".stl", ".obj", ".ply"}) {
    SCOPED_TRACE(ext);
    fs::path out = dir / (std::string("rods") + ext);
    // Nothing there before: nothing there after.
    test::ChildResult r = test::runChild({"build", script, "-o", out.string()}, {"PINNA_FAULT=write:truncate"});
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("cannot write"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    // A previous file stays exactly as it was.
    write(out, "the previous file");
    r = test::runChild({"build", script, "-o", out.string()}, {"PINNA_FAULT=write:truncate"});
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(test::readText(out.string()), "the previous file");
    EXPECT_EQ(strayFiles(dir, {"rods.ear", out.filename().string()}), std::vector<std::string>{});
    fs::remove(out);
  }
  // The same for a picture.
  fs::path png = dir / "rods.png";
  test::ChildResult r = test::runChild({"render", script, "-o", png.string(), "--quality", "preview", "--size", "64x64"},
                                       {"PINNA_FAULT=write:truncate"});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_FALSE(fs::exists(png));
}

TEST(Reliability, AScriptErrorWritesNothingAndKeepsThePreviousFile) {
  fs::path dir = outDir("script-error");
  std::string text = kRods;
  text.replace(text.find("radius: 1 mm"), 12, "radius: -1 mm");
  std::string script = write(dir / "bad.ear", text);
  fs::path out = dir / "bad.glb";
  write(out, "previous");
  test::ChildResult r = test::runChild({"build", script, "-o", out.string()});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(test::readText(out.string()), "previous");
  EXPECT_EQ(strayFiles(dir, {"bad.ear", "bad.glb"}), std::vector<std::string>{});
}

// ---- hostile scripts -----------------------------------------------------------

struct Hostile {
  const char* name;
  std::string script;
  const char* message;
};

std::string tube(const std::string& name, int samples, int between, int keys) {
  std::string s = "part " + name + " = sweep xa {\n  samples " + std::to_string(samples) + "\n  between " +
                  std::to_string(between) + "\n";
  for (int k = 0; k < keys; ++k) s += "  key " + std::to_string(double(k) / (keys - 1)) + " disc\n";
  return s + "}\n";
}

std::string rodsPrefix() {
  std::string s = kRods;
  return s.substr(0, s.find("part a"));
}

TEST(Reliability, HostileScriptsStopFastInLittleMemory) {
  fs::path dir = outDir("hostile");
  std::vector<Hostile> cases;
  cases.push_back({"huge_sweep", rodsPrefix() + tube("t", kMaxSamples, kMaxBetween, 3), "a sweep may have at most"});
  {
    std::string s = rodsPrefix();
    std::string all = "export union(";
    for (int i = 0; i < 12; ++i) {
      s += tube("t" + std::to_string(i), 1024, 200, 2);
      all += (i ? ", t" : "t") + std::to_string(i);
    }
    cases.push_back({"many_sweeps", s + all + ")\n", "points in all; this part passes the limit"});
  }
  {
    std::string s = kRods;
    s.replace(s.find("level: 1"), 8, "level: 4");
    for (size_t at; (at = s.find("samples 32")) != std::string::npos;) s.replace(at, 10, "samples 400");
    cases.push_back({"deep_smooth", s, "a build may make at most"});
  }
  cases.push_back({"exponential_rules", test::readText(std::string(PINNA_SOURCE_DIR) + "/tests/bad/exponential_rules.ear"),
                   "rule expansions"});
  {
    std::string s = "param n = ";
    s += std::string(10000, '7');
    cases.push_back({"long_number", s + "\n", "number"});
  }
  {
    std::string s = "param n = " + std::string(100000, '(') + "1" + std::string(100000, ')') + "\n";
    cases.push_back({"deep_nesting", s, "nested too deeply"});
  }
  // Imports: a chain deeper than the limit, and a cycle.
  for (int i = 0; i < 40; ++i)
    write(dir / ("chain" + std::to_string(i) + ".ear"),
          "import \"chain" + std::to_string(i + 1) + ".ear\"\nparam p" + std::to_string(i) + " = 1\n");
  write(dir / "chain40.ear", "param end = 1\n");
  cases.push_back({"deep_imports", "import \"chain0.ear\"\n", "imports are nested more than"});
  write(dir / "cycle_a.ear", "import \"cycle_b.ear\"\n");
  write(dir / "cycle_b.ear", "import \"cycle_a.ear\"\n");
  cases.push_back({"import_cycle", "import \"cycle_a.ear\"\n", "import cycle: "});

  for (const Hostile& h : cases) {
    SCOPED_TRACE(h.name);
    std::string script = write(dir / (std::string(h.name) + ".ear"), h.script);
    fs::path out = dir / (std::string(h.name) + ".glb");
    test::ChildResult r = test::runChild({"build", script, "-o", out.string()}, {}, 60);
    EXPECT_FALSE(r.timedOut);
    EXPECT_EQ(r.status, 1) << r.err.substr(0, 2000);
    EXPECT_NE(r.err.find(h.message), std::string::npos) << r.err.substr(0, 2000);
    EXPECT_FALSE(fs::exists(out));
    EXPECT_LT(r.seconds, test::kSanitized ? 60 : 10);
    if (!test::kSanitized) {
      EXPECT_LT(r.maxRssMb, 1024);
    }
    std::printf("  %-18s %6.2f s %6ld MB\n", h.name, r.seconds, r.maxRssMb);
  }
}

TEST(Reliability, AHundredMegabyteInputIsRefusedWithoutReadingIt) {
  fs::path dir = outDir("big-input");
  fs::path big = dir / "big.ear";
  {
    std::ofstream f(big, std::ios::binary);
    std::string line(1023, ' ');
    line += '\n';
    for (int i = 0; i < 100 * 1024; ++i) f << line;
  }
  ASSERT_EQ(fs::file_size(big), 100u << 20);
  test::ChildResult r = test::runChild({"build", big.string(), "-o", (dir / "big.glb").string()}, {}, 60);
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("larger than 16 MiB"), std::string::npos) << r.err;
  EXPECT_LT(r.seconds, 5);
  if (!test::kSanitized) {
    EXPECT_LT(r.maxRssMb, 200);
  }
  fs::remove(big);
}

TEST(Reliability, BrokenGltfFilesAreRefusedCleanly) {
  fs::path dir = outDir("broken-gltf");
  std::string ear = test::readText(std::string(PINNA_SOURCE_DIR) + "/docs/images/ear-lateral.png");
  std::vector<std::pair<std::string, std::string>> files = {
      {"junk.glb", std::string(4000, '\x5a')},
      {"header.glb", std::string("glTF\x02\x00\x00\x00\xff\xff\xff\x7f", 12)},
      {"picture.glb", ear.substr(0, 5000)},
      {"huge.gltf", R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":999999999999}],"meshes":[]})"},
      {"empty.gltf", ""},
  };
  for (const auto& [name, bytes] : files) {
    SCOPED_TRACE(name);
    std::string path = write(dir / name, bytes);
    fs::path png = dir / (name + ".png");
    test::ChildResult r = test::runChild({"render", path, "-o", png.string(), "--size", "32x32"}, {}, 30);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find(name + ": error:"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(png));
  }
}

// ---- determinism ------------------------------------------------------------------

TEST(Reliability, OutputsAreByteIdenticalAcrossRunsAndThreadCounts) {
  fs::path dir = outDir("determinism");
  std::string ear = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  for (const char* ext : {".glb", ".stl", ".obj", ".ply"}) {
    SCOPED_TRACE(ext);
    std::string first;
    for (const char* threads : {"1", "2", "7"}) {
      fs::path out = dir / (std::string("ear-") + threads + ext);
      test::ChildResult r =
          test::runChild({"build", ear, "-o", out.string(), "--quality", "preview", "--threads", threads});
      ASSERT_EQ(r.status, 0) << r.err;
      std::string bytes = test::readText(out.string());
      ASSERT_GT(bytes.size(), 1000u);
      if (first.empty()) first = bytes;
      EXPECT_TRUE(bytes == first) << "threads " << threads << " gave different bytes";
    }
  }
  // Final quality (blend fairing and subdivision) too, serial against parallel.
  // Under the sanitizers these two builds take minutes and check nothing about
  // memory that Models/ShippedModel.BuildsToAValidWatertightFile/ear does not.
  if (test::kSanitized) return;
  std::string a, b;
  for (const char* threads : {"1", "2"}) {
    fs::path out = dir / (std::string("final-") + threads + ".glb");
    test::ChildResult r = test::runChild({"build", ear, "-o", out.string(), "--threads", threads});
    ASSERT_EQ(r.status, 0) << r.err;
    (a.empty() ? a : b) = test::readText(out.string());
  }
  EXPECT_TRUE(a == b) << "final quality differs between 1 and 2 threads";
}

// ---- every shipped model ---------------------------------------------------------------

// Every shipped script, as a path relative to models/ ("variants/ear2.ear").
std::vector<std::string> shippedModels() {
  std::vector<std::string> out;
  fs::path root = fs::path(PINNA_SOURCE_DIR) / "models";
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.path().extension() == ".ear") out.push_back(fs::relative(e.path(), root).generic_string());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Reliability, EveryShippedModelIsTested) { EXPECT_GE(shippedModels().size(), 10u); }

// One test per model, so ctest runs them side by side. Each builds at final
// quality to .glb, which goes through the Khronos validator and the
// independent solid check; the default ear is also written and checked as STL.
// Under the sanitizers, where a final build takes one to two minutes, only the
// default ear is built at final quality; the others are built at preview, so
// every script's own path through parse, evaluation, sweep and union still runs
// sanitized, and the final stages run on the default ear.
class ShippedModel : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedModel, BuildsToAValidWatertightFile) {
  fs::path tools = fs::path(PINNA_BUILD_DIR) / "tools/node_modules";
  ASSERT_TRUE(fs::exists(tools / "gltf-validator")) << "the glTF validator is not installed; scripts/deps installs it";
  fs::path script = fs::path(PINNA_SOURCE_DIR) / "models" / GetParam();
  std::string stem = fs::path(GetParam()).replace_extension().string();
  std::replace(stem.begin(), stem.end(), '/', '-');
  fs::path dir = outDir("model-" + stem);  // one folder each: the tests run side by side
  fs::path glb = dir / (stem + ".glb"), stl = dir / (stem + ".stl");
  std::vector<std::string> args = {"build", script.string(), "-o", glb.string()};
  if (test::kSanitized && GetParam() != "ear.ear") args.insert(args.end(), {"--quality", "preview"});
  test::ChildResult r = test::runChild(args);
  ASSERT_EQ(r.status, 0) << r.err;
  std::vector<fs::path> files = {glb};
  if (GetParam() == "ear.ear") {
    // The STL too; at preview under the sanitizers, where the final build
    // above already ran every final stage and a second takes minutes.
    std::vector<std::string> stlArgs = {"build", script.string(), "-o", stl.string()};
    if (test::kSanitized) stlArgs.insert(stlArgs.end(), {"--quality", "preview"});
    ASSERT_EQ(test::runChild(stlArgs).status, 0);
    files.push_back(stl);
  }
  // The Khronos validator: no errors, no warnings.
  std::string cmd = "NODE_PATH=" + tools.string() + " node " + PINNA_SOURCE_DIR + "/tests/tools/validate_gltf.js " +
                    glb.string() + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string report;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) report.append(buf, n);
  EXPECT_EQ(pclose(p), 0) << report;
  EXPECT_NE(report.find("errors=0 warnings=0"), std::string::npos) << report;
  // Closed, manifold, outward, one piece, no crossing triangles: checked on the bytes.
  for (const fs::path& file : files) {
    test::Soup soup;
    std::string why;
    std::string bytes = test::readText(file.string());
    bool read = file.extension() == ".glb" ? test::readGlbSoup(bytes, soup, why) : test::readStlSoup(bytes, soup, why);
    ASSERT_TRUE(read) << file << ": " << why;
    test::SolidReport rep = test::checkSoup(soup);
    EXPECT_TRUE(rep.ok()) << file << ": " << rep.problem;
    EXPECT_TRUE(rep.closed && rep.manifold && rep.oriented) << file;
    EXPECT_FALSE(rep.selfIntersecting) << file;
    EXPECT_EQ(rep.components, 1u) << file;
    EXPECT_GT(rep.volume, 0) << file;
  }
  // A human ear has every feature the CIPIC measures are taken on: each of
  // the ten is found on its surface (a tragus faired away into the head
  // leaves d8 and theta2 with no rim to measure from).
  if (GetParam() != "variants/chimpanzee.ear") {
    test::ChildResult m = test::runChild({"measure", glb.string(), "--json"});
    ASSERT_EQ(m.status, 0) << m.err;
    EXPECT_TRUE(test::unmeasured(m.out).empty()) << m.out;
  }
}

INSTANTIATE_TEST_SUITE_P(Models, ShippedModel, ::testing::ValuesIn(shippedModels()), [](const auto& p) {
  std::string name = fs::path(p.param).replace_extension().string();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return name;
});

// A narrow ear with a narrow cavum (d6 25 mm, d3 10 mm, both inside CIPIC's
// range), where CGAL's remeshing of the head's rounded band threw
// std::out_of_range and the build failed with "the blend failed: map::at".
TEST(Reliability, ANarrowEarWithANarrowCavumBuilds) {
  if (test::kSanitized) GTEST_SKIP() << "a final build takes minutes under the sanitizers";
  fs::path glb = outDir("narrow-cavum") / "ear.glb";
  std::string ear = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  test::ChildResult r = test::runChild({"build", ear, "--no-fit", "-D", "d6=25mm", "-D", "d3=10mm", "-o", glb.string()});
  ASSERT_EQ(r.status, 0) << r.err;
  test::expectOneSolidFile(glb.string());
}

// The default ear built at preview into outDir(dir), read back (empty, with
// a failure recorded, if it is not built).
test::Soup defaultEarAtPreview(const std::string& dir) {
  fs::path glb = outDir(dir) / "ear.glb";
  std::string ear = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  test::ChildResult r = test::runChild({"build", ear, "--quality", "preview", "-o", glb.string()});
  test::Soup soup;
  std::string why;
  EXPECT_EQ(r.status, 0) << r.err;
  if (r.status == 0) {
    EXPECT_TRUE(test::readGlbSoup(test::readText(glb.string()), soup, why)) << why;
  }
  return soup;
}

// A triangle of `soup` (in metres) in mm.
std::array<std::array<double, 3>, 3> triangleMm(const test::Soup& soup, const std::array<uint32_t, 3>& t) {
  std::array<std::array<double, 3>, 3> p;
  for (int k = 0; k < 3; ++k)
    for (int c = 0; c < 3; ++c) p[k][c] = soup.points[t[k]][c] * 1000;
  return p;
}

// How far out of the head (+z, mm) the outermost surface of `soup` (in
// metres) lies over the point (x, y) mm of the head's plane; -1e9 where no
// triangle covers it.
double outermostAt(const test::Soup& soup, double x, double y) {
  double best = -1e9;
  for (const std::array<uint32_t, 3>& t : soup.triangles) {
    const std::array<std::array<double, 3>, 3> p = triangleMm(soup, t);
    double ax = p[1][0] - p[0][0], ay = p[1][1] - p[0][1], bx = p[2][0] - p[0][0], by = p[2][1] - p[0][1];
    double det = ax * by - ay * bx;
    if (std::abs(det) < 1e-12) continue;
    double qx = x - p[0][0], qy = y - p[0][1];
    double u = (qx * by - qy * bx) / det, v = (ax * qy - ay * qx) / det;
    if (u < 0 || v < 0 || u + v > 1) continue;
    best = std::max(best, p[0][2] + u * (p[1][2] - p[0][2]) + v * (p[2][2] - p[0][2]));
  }
  return best;
}

// The cavum's floor behind the canal lies at the head's surface, as a real
// ear's does, not on a shelf of the sheet: over a window 3.5 to 6.5 mm behind
// the canal's centre and up to 1.5 mm above or below it, the default ear's
// outermost surface stood 5.1 to 7.9 mm out of the head (at preview) while
// its bowl was pressed in round the canal only.
TEST(Anatomy, TheCavumsFloorLiesAtTheHeadBehindTheCanal) {
  const test::Soup soup = defaultEarAtPreview("cavum-floor");
  ASSERT_FALSE(soup.triangles.empty());
  double highest = -1e9, lowest = 1e9;
  for (double x = -6.5; x <= -3.5 + 1e-9; x += 0.5)
    for (double y = -1.5; y <= 1.5 + 1e-9; y += 0.5) {
      double z = outermostAt(soup, x, y);
      highest = std::max(highest, z);
      lowest = std::min(lowest, z);
    }
  EXPECT_LT(highest, 1.5) << "the floor stands out of the head";
  EXPECT_GT(lowest, -3.0) << "the window is over the canal, not the floor";
}

// The concha is one hollow: behind the crus of the helix, which ends in it,
// the cymba runs down into the cavum, as in a real ear. Over the outermost
// surface, the lowest way from the cymba's floor to the cavum's floor behind
// the canal climbs less than 1.5 mm out of the head (at preview, -0.1 mm);
// with the cymba a pocket apart and the crus crossing the concha to the
// antihelix as a band, it climbed 4.6 mm, round the cymba's front.
TEST(Anatomy, TheCymbaRunsDownIntoTheCavumBehindTheCrus) {
  const test::Soup soup = defaultEarAtPreview("concha");
  ASSERT_FALSE(soup.triangles.empty());
  // The outermost surface over a 0.25 mm grid of the head's plane, x -14 to
  // 2 mm, y -2 to 18 mm.
  const double step = 0.25, x0 = -14, y0 = -2;
  const int nx = 65, ny = 81;
  std::vector<double> height(static_cast<size_t>(nx * ny), -1e9);
  for (const std::array<uint32_t, 3>& t : soup.triangles) {
    const std::array<std::array<double, 3>, 3> p = triangleMm(soup, t);
    double ax = p[1][0] - p[0][0], ay = p[1][1] - p[0][1], bx = p[2][0] - p[0][0], by = p[2][1] - p[0][1];
    double det = ax * by - ay * bx;
    if (std::abs(det) < 1e-12) continue;
    int i0 = std::max(0, static_cast<int>(std::ceil((std::min({p[0][0], p[1][0], p[2][0]}) - x0) / step)));
    int i1 = std::min(nx - 1, static_cast<int>(std::floor((std::max({p[0][0], p[1][0], p[2][0]}) - x0) / step)));
    int j0 = std::max(0, static_cast<int>(std::ceil((std::min({p[0][1], p[1][1], p[2][1]}) - y0) / step)));
    int j1 = std::min(ny - 1, static_cast<int>(std::floor((std::max({p[0][1], p[1][1], p[2][1]}) - y0) / step)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        double qx = x0 + i * step - p[0][0], qy = y0 + j * step - p[0][1];
        double u = (qx * by - qy * bx) / det, v = (ax * qy - ay * qx) / det;
        if (u < 0 || v < 0 || u + v > 1) continue;
        double& h = height[static_cast<size_t>(j * nx + i)];
        h = std::max(h, p[0][2] + u * (p[1][2] - p[0][2]) + v * (p[2][2] - p[0][2]));
      }
  }
  auto cell = [&](double x, double y) {
    return static_cast<int>(std::lround((y - y0) / step)) * nx + static_cast<int>(std::lround((x - x0) / step));
  };
  const int from = cell(-6.5, 15.5), to = cell(-3, 0);
  ASSERT_LT(height[static_cast<size_t>(from)], 1.0) << "no cymba floor at the start";
  ASSERT_LT(height[static_cast<size_t>(to)], 1.0) << "no cavum floor at the end";
  // The way whose highest point is lowest (Dijkstra on the highest point).
  std::vector<double> best(height.size(), 1e300);
  std::priority_queue<std::pair<double, int>, std::vector<std::pair<double, int>>, std::greater<>> open;
  best[static_cast<size_t>(from)] = height[static_cast<size_t>(from)];
  open.push({best[static_cast<size_t>(from)], from});
  while (!open.empty()) {
    auto [h, c] = open.top();
    open.pop();
    if (c == to) break;
    if (h > best[static_cast<size_t>(c)]) continue;
    const int i = c % nx, j = c / nx;
    for (auto [di, dj] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
      if (i + di < 0 || i + di >= nx || j + dj < 0 || j + dj >= ny) continue;
      const int n = (j + dj) * nx + i + di;
      const double nh = std::max(h, height[static_cast<size_t>(n)]);
      if (nh < best[static_cast<size_t>(n)]) best[static_cast<size_t>(n)] = nh, open.push({nh, n});
    }
  }
  EXPECT_LT(best[static_cast<size_t>(to)], 1.5);
}

// A notch as wide as 7 mm (CIPIC's 90th percentile or so) at the default
// size builds without the antihelix crimping at its foot, which follows the
// antitragus back: it crimped from about 5.6 mm while the foot's first span
// shortened toward its end as the foot came back.
TEST(Reliability, AWideNotchLeavesTheAntihelixUncrimped) {
  fs::path glb = outDir("wide-notch") / "ear.glb";
  std::string ear = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  test::ChildResult r = test::runChild(
      {"build", ear, "--no-fit", "--quality", "preview", "--strict", "-D", "d7=7mm", "-o", glb.string()});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err.find("crimps"), std::string::npos) << r.err;
}

// The checker itself must find what it claims to: an open, a flipped, a
// two-piece and a crossing mesh each fail.
TEST(Reliability, TheIndependentCheckerCatchesBrokenSolids) {
  auto tetra = [](double dx) {
    test::Soup s;
    s.points = {{0 + dx, 0, 0}, {1 + dx, 0, 0}, {0 + dx, 1, 0}, {0 + dx, 0, 1}};
    s.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    return s;
  };
  auto join = [](test::Soup a, const test::Soup& b) {
    uint32_t base = static_cast<uint32_t>(a.points.size());
    a.points.insert(a.points.end(), b.points.begin(), b.points.end());
    for (auto t : b.triangles) a.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    return a;
  };
  test::SolidReport good = test::checkSoup(tetra(0));
  EXPECT_TRUE(good.ok()) << good.problem;
  EXPECT_NEAR(good.volume, 1.0 / 6, 1e-12);
  test::Soup open = tetra(0);
  open.triangles.pop_back();
  EXPECT_FALSE(test::checkSoup(open).closed);
  test::Soup flipped = tetra(0);
  std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
  EXPECT_FALSE(test::checkSoup(flipped).oriented);
  test::Soup inward = tetra(0);
  for (auto& t : inward.triangles) std::swap(t[1], t[2]);
  EXPECT_LT(test::checkSoup(inward).volume, 0);
  EXPECT_FALSE(test::checkSoup(inward).ok());
  EXPECT_EQ(test::checkSoup(join(tetra(0), tetra(5))).components, 2u);
  // (Faces that overlap in one plane are not looked for: the shifted copy
  // is moved off every plane of the first.)
  auto shifted = tetra(0);
  for (auto& p : shifted.points) p = {p[0] + 0.2, p[1] + 0.15, p[2] + 0.1};
  EXPECT_TRUE(test::checkSoup(join(tetra(0), shifted)).selfIntersecting);
  EXPECT_FALSE(test::checkSoup(join(tetra(0), tetra(1.5))).selfIntersecting);
}

}  // namespace
}  // namespace pinna
