// The `pinna` executable: exit statuses and output.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pinna/export.hpp"

#include "test_util.hpp"

namespace pinna {
namespace {

struct RunResult {
  int status = -1;
  std::string out;
};

RunResult runPinna(const std::string& args) {
  std::string cmd = std::string(PINNA_EXE) + " " + args + " 2>&1";
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

const std::string kSrc = PINNA_SOURCE_DIR;

TEST(Cli, CheckDefaultEar) {
  RunResult r = runPinna("check " + kSrc + "/models/ear.ear");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find(": ok: "), std::string::npos) << r.out;
}

TEST(Cli, OverridesAreChecked) {
  EXPECT_EQ(runPinna("check " + kSrc + "/models/ear.ear -D d5=70mm -D theta1=30deg").status, 0);
  RunResult r = runPinna("check " + kSrc + "/models/ear.ear -D theta1=30");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("-D theta1:1:1: error: -D theta1 must be an angle"), std::string::npos) << r.out;
  EXPECT_EQ(runPinna("check " + kSrc + "/models/ear.ear -D d5").status, 2);
}

TEST(Cli, ErrorsPrintLocationSourceAndCaret) {
  RunResult r = runPinna("check " + kSrc + "/tests/bad/unknown_name.ear");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("tests/bad/unknown_name.ear:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("^~~~"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hint: did you mean"), std::string::npos) << r.out;
}

TEST(Cli, UsageErrorsAndInfo) {
  EXPECT_EQ(runPinna("").status, 2);
  EXPECT_EQ(runPinna("frobnicate").status, 2);
  EXPECT_EQ(runPinna("check").status, 2);
  RunResult v = runPinna("--version");
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("pinna 0."), std::string::npos);
  RunResult h = runPinna("--help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("check"), std::string::npos);
}

TEST(Cli, EveryBadScriptExitsWithStatusOne) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(kSrc + "/tests/bad")) {
    if (e.path().extension() != ".ear") continue;
    RunResult r = runPinna("check " + e.path().string());
    EXPECT_EQ(r.status, 1) << e.path() << "\n" << r.out;
    EXPECT_NE(r.out.find(": error: "), std::string::npos) << e.path();
    ++n;
  }
  EXPECT_GE(n, 30);
}

TEST(Cli, MissingFileIsAScriptError) {
  RunResult r = runPinna("check /nonexistent/ear.ear");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("cannot read '/nonexistent/ear.ear'"), std::string::npos) << r.out;
}

// measure and render read a script or a glTF file. An STL (which carries no
// landmarks) is refused with a hint, not read as a script; a missing glTF
// file is said as plainly as a missing script.
TEST(Cli, MeasureAndRenderReadScriptsAndGltfOnly) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / "cli-inputs";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string stl = (dir / "ear.STL").string(), png = (dir / "ear.png").string();
  std::ofstream(stl) << "solid ear\nendsolid ear\n";
  RunResult m = runPinna("measure " + stl);
  EXPECT_EQ(m.status, 2) << m.out;
  EXPECT_NE(m.out.find(stl + ": error: pinna measure reads an .ear script or a .glb/.gltf file"), std::string::npos)
      << m.out;
  EXPECT_NE(m.out.find("(an .STL file carries no landmarks)"), std::string::npos) << m.out;
  EXPECT_EQ(m.out.find("expected a statement"), std::string::npos) << m.out;
  RunResult r = runPinna("render " + stl + " -o " + png);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("pinna render reads"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(png));
  RunResult g = runPinna("measure /nonexistent/ear.glb");
  EXPECT_EQ(g.status, 1) << g.out;
  EXPECT_NE(g.out.find("cannot read '/nonexistent/ear.glb': no such file or not readable"), std::string::npos)
      << g.out;
}

// A mirrored export (the left ear) carries its landmarks mirrored into the
// written file, so a built file's landmarks lie on its own surface.
TEST(Cli, LandmarksFollowTheExportsTransforms) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / "landmarks";
  fs::create_directories(dir);
  {
    std::ofstream f(dir / "rod.ear");
    f << "path p {\n  start (0, -2, 0)\n  line (0, -2, 10)\n}\n"
         "section s {\n  start (1, 0)\n  curve (1, 0.55), (0.55, 1), (0, 1)\n  curve (-0.55, 1), (-1, 0.55), (-1, 0)\n"
         "  curve (-1, -0.55), (-0.55, -1), (0, -1)\n  curve (0.55, -1), (1, -0.55), (1, 0)\n}\n"
         "part rod = sweep p {\n  key 0 s\n  key 1 s\n}\n"
         "landmark tip = (1, -2, 10)\n"
         "export smooth(translate(mirror(rod, (0, 1, 0)), (5, 0, 0)), level: 1)\n";
  }
  RunResult r = runPinna("build " + (dir / "rod.ear").string() + " -o " + (dir / "rod.glb").string());
  ASSERT_EQ(r.status, 0) << r.out;
  Mesh mesh;
  std::map<std::string, Vec3> landmarks;
  std::string err;
  ASSERT_TRUE(readGltf((dir / "rod.glb").string(), mesh, err, &landmarks)) << err;
  ASSERT_EQ(landmarks.count("tip"), 1u);
  // Mirrored through y = 0, then moved 5 mm forward: (1, -2, 10) -> (6, 2, 10).
  EXPECT_NEAR(landmarks["tip"].x, 6, 1e-4);
  EXPECT_NEAR(landmarks["tip"].y, 2, 1e-4);
  EXPECT_NEAR(landmarks["tip"].z, 10, 1e-4);
  double ymin = 1e9;
  for (const Vec3& p : mesh.positions) ymin = std::min(ymin, p.y);
  EXPECT_GT(ymin, 0.5);  // the rod itself went to y > 0 with its landmark
}

}  // namespace
}  // namespace pinna
