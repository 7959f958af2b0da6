#include <sys/wait.h>

#include <cstdio>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "pinna/export.hpp"
#include "pinna/build.hpp"
#include "pinna/measure.hpp"
#include "pinna/render.hpp"
#include "../support/process.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

int shell(const std::string& cmd, std::string* out = nullptr) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  std::string all;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) all.append(buf, n);
  if (out) *out = all;
  int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

fs::path tempDir() {
  fs::path d = fs::path(PINNA_BUILD_DIR) / "test-out";
  fs::create_directories(d);
  return d;
}

// The default ear at final quality; at preview under the sanitizers, where a
// final build takes minutes and the writers' code is the same at either
// quality (Models/ShippedModel.BuildsToAValidWatertightFile/ear builds the
// final one there).
ExportModel defaultEar() {
  Diagnostics d;
  EvalOptions opts;
  Scene s = evaluateFile(std::string(PINNA_SOURCE_DIR) + "/models/ear.ear", opts, d);
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  ExportModel m;
  BuildOptions bo;
  if (test::kSanitized) bo.quality = Quality::Preview;
  m.nodes = buildScene(s, bo, d);
  EXPECT_FALSE(d.hasErrors()) << d.formatBrief();
  return m;
}

TEST(Export, ObjGroupsFacesByPart) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.faceSizes = {3, 3, 3, 3};
  m.faceVerts = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  m.facePart = {1, 0, 1, 0};
  m.partNames = {"helix", "lobe"};
  ExportModel model;
  model.nodes.push_back({"ear", m});
  std::string obj = encodeModel(model, Format::Obj);
  // Each part's faces once, under its name, in part order.
  size_t helix = obj.find("\ng helix\n"), lobe = obj.find("\ng lobe\n");
  ASSERT_NE(helix, std::string::npos) << obj;
  ASSERT_NE(lobe, std::string::npos) << obj;
  EXPECT_LT(helix, lobe);
  EXPECT_EQ(obj.substr(helix, lobe - helix), "\ng helix\nf 1 2 4\nf 2 3 4");
  EXPECT_EQ(obj.substr(lobe), "\ng lobe\nf 1 3 2\nf 1 4 3\n");
}

TEST(Export, FormatsFromExtensions) {
  Format f;
  EXPECT_TRUE(formatFromPath("a/b.GLB", f));
  EXPECT_EQ(f, Format::Glb);
  EXPECT_TRUE(formatFromPath("x.ply", f));
  EXPECT_EQ(f, Format::Ply);
  EXPECT_FALSE(formatFromPath("x.fbx", f));
  EXPECT_FALSE(formatFromPath("noext", f));
}

TEST(Export, GltfAxesAreMetresAndYUp) {
  Vec3 g = toGltf(Vec3(10, -20, 30));  // forward 10, out of the right ear 20, up 30 mm
  EXPECT_NEAR(g.x, 0.010, 1e-15);
  EXPECT_NEAR(g.y, 0.030, 1e-15);
  EXPECT_NEAR(g.z, 0.020, 1e-15);
  EXPECT_NEAR(glm::length(fromGltf(g) - Vec3(10, -20, 30)), 0, 1e-12);
}

TEST(Export, SameInputSameBytes) {
  // Two default ears at final quality: minutes under the sanitizers, for a
  // check of determinism that the plain build makes.
  if (test::kSanitized) GTEST_SKIP() << "determinism is checked without the sanitizers";
  ExportModel a = defaultEar(), b = defaultEar();
  for (Format f : {Format::Glb, Format::Gltf, Format::Stl, Format::Obj, Format::Ply})
    EXPECT_EQ(encodeModel(a, f), encodeModel(b, f)) << static_cast<int>(f);
}

TEST(Export, GlbRoundTripsAndStlCountsTriangles) {
  ExportModel m = defaultEar();
  fs::path dir = tempDir();
  std::string err;
  ASSERT_TRUE(writeFileAtomic((dir / "rt.glb").string(), encodeModel(m, Format::Glb), err)) << err;
  Mesh back;
  ASSERT_TRUE(readGltf((dir / "rt.glb").string(), back, err)) << err;
  // The writers store floats: faces whose corners round together (slivers
  // of a preview's unsmoothed joins) are not written.
  size_t tris = 0;
  for (const ExportNode& n : m.nodes) tris += triangulated(weldedAsFloat(n.mesh)).faceSizes.size();
  EXPECT_EQ(back.faceSizes.size(), tris);
  EXPECT_EQ(back.partNames.size(), m.nodes.size());
  std::string stl = encodeModel(m, Format::Stl);
  ASSERT_EQ(stl.size(), 84 + 50 * tris);
  uint32_t count;
  std::memcpy(&count, stl.data() + 80, 4);
  EXPECT_EQ(count, tris);
  std::string ply = encodeModel(m, Format::Ply);
  EXPECT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  std::string obj = encodeModel(m, Format::Obj);
  EXPECT_NE(obj.find("\no "), std::string::npos);
}

TEST(Export, ValidatorReportsNoErrorsOrWarnings) {
  fs::path tools = fs::path(PINNA_BUILD_DIR) / "tools/node_modules/gltf-validator";
  ASSERT_TRUE(fs::exists(tools)) << "the glTF validator is not installed; scripts/deps installs it";
  ExportModel m = defaultEar();
  fs::path dir = tempDir();
  std::string err;
  ASSERT_TRUE(writeFileAtomic((dir / "v.glb").string(), encodeModel(m, Format::Glb), err));
  ASSERT_TRUE(writeFileAtomic((dir / "v.gltf").string(), encodeModel(m, Format::Gltf), err));
  std::string out;
  int st = shell("NODE_PATH=" + (fs::path(PINNA_BUILD_DIR) / "tools/node_modules").string() + " node " +
                     PINNA_SOURCE_DIR + "/tests/tools/validate_gltf.js " + (dir / "v.glb").string() + " " +
                     (dir / "v.gltf").string(),
                 &out);
  EXPECT_EQ(st, 0) << out;
  EXPECT_NE(out.find("v.glb errors=0 warnings=0"), std::string::npos) << out;
  EXPECT_NE(out.find("v.gltf errors=0 warnings=0"), std::string::npos) << out;
}

TEST(Export, AtomicWriteLeavesNoTemporaryAndKeepsOldFileOnFailure) {
  fs::path dir = tempDir() / "atomic";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string err;
  ASSERT_TRUE(writeFileAtomic((dir / "a.bin").string(), "first", err));
  ASSERT_TRUE(writeFileAtomic((dir / "a.bin").string(), "second", err));
  EXPECT_EQ(test::readText((dir / "a.bin").string()), "second");
  EXPECT_FALSE(writeFileAtomic((dir / "missing/a.bin").string(), "x", err));
  EXPECT_NE(err.find("does not exist"), std::string::npos);
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) ++files, (void)e;
  EXPECT_EQ(files, 1u);
}

TEST(Export, BuildCommandWritesAtomicallyAndDeterministically) {
  fs::path dir = tempDir() / "cli";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string exe = PINNA_EXE, src = PINNA_SOURCE_DIR;
  // Final quality, or preview under the sanitizers (see defaultEar).
  std::string build = exe + (test::kSanitized ? " build --quality preview " : " build ");
  std::string out;
  ASSERT_EQ(shell(build + src + "/models/ear.ear -o " + (dir / "a.glb").string(), &out), 0) << out;
  EXPECT_NE(out.find("wrote "), std::string::npos);
  EXPECT_NE(out.find(" 1 part, "), std::string::npos) << out;
  ASSERT_EQ(shell(build + src + "/models/ear.ear -o " + (dir / "b.glb").string()), 0);
  EXPECT_EQ(test::readText((dir / "a.glb").string()), test::readText((dir / "b.glb").string()));
  for (const char* ext : {"stl", "obj", "ply", "gltf"})
    EXPECT_EQ(shell(exe + " build --quality preview " + src + "/models/ear.ear -o " + (dir / "c.").string() + ext), 0) << ext;
  // A failing build leaves an existing output untouched and writes no new one.
  std::string before = test::readText((dir / "a.glb").string());
  EXPECT_EQ(shell(exe + " build " + src + "/tests/bad/unit_mismatch.ear -o " + (dir / "a.glb").string()), 1);
  EXPECT_EQ(test::readText((dir / "a.glb").string()), before);
  EXPECT_EQ(shell(exe + " build " + src + "/tests/bad/unit_mismatch.ear -o " + (dir / "new.glb").string()), 1);
  EXPECT_FALSE(fs::exists(dir / "new.glb"));
  EXPECT_EQ(shell(exe + " build " + src + "/models/ear.ear -o " + (dir / "x.fbx").string()), 2);
  std::string timings;
  ASSERT_EQ(shell(exe + " build --timings --quality preview " + src + "/models/ear.ear -o " + (dir / "t.glb").string(), &timings), 0);
  for (const char* stage : {"  sweep ", "  union ", "  blend ", "  smooth "})
    EXPECT_NE(timings.find(stage), std::string::npos) << timings;
  EXPECT_EQ(shell(exe + " build --quality rough " + src + "/models/ear.ear -o " + (dir / "t.glb").string()), 2);
}

TEST(Export, RenderWritesAPicture) {
  fs::path dir = tempDir() / "render";
  fs::create_directories(dir);
  std::string exe = PINNA_EXE, src = PINNA_SOURCE_DIR, out;
  ASSERT_EQ(shell(exe + " render --quality preview " + src + "/models/ear.ear -o " + (dir / "e.png").string() + " --size 200x150 --view three-quarter", &out), 0) << out;
  std::string png = test::readText((dir / "e.png").string());
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // Width and height, big-endian, in the IHDR chunk.
  auto be32 = [&](size_t at) {
    return (uint32_t(uint8_t(png[at])) << 24) | (uint32_t(uint8_t(png[at + 1])) << 16) |
           (uint32_t(uint8_t(png[at + 2])) << 8) | uint32_t(uint8_t(png[at + 3]));
  };
  EXPECT_EQ(be32(16), 200u);
  EXPECT_EQ(be32(20), 150u);
  EXPECT_EQ(shell(exe + " render " + src + "/models/ear.ear -o " + (dir / "e.png").string() + " --view sideways"), 2);
  EXPECT_EQ(shell(exe + " render " + src + "/models/ear.ear -o " + (dir / "e.png").string() + " --size 9000x10"), 2);
  ASSERT_EQ(shell(exe + " build --quality preview " + src + "/models/ear.ear -o " + (dir / "e.glb").string()), 0);
  for (const char* view : {"lateral", "medial", "front", "top", "back"})
    EXPECT_EQ(shell(exe + " render " + (dir / "e.glb").string() + " -o " + (dir / "v.png").string() + " --size 64x64 --view " + view), 0) << view;
}

// A hollow is drawn darker than an open face turned the same way: a plate
// 40 mm across with a well 4 mm wide and 8 mm deep in its top, seen from
// above. Lamps alone light the well's floor and the plate's top alike (both
// face up); the share of the sky the floor sees is what darkens it.
TEST(Export, RenderDarkensAHollowThatSeesLittleOfTheSky) {
  std::string src = std::string(test::kDisc) +
                    "path up {\n start (0, 0, -10)\n line (0, 0, 0)\n}\n"
                    "path down {\n start (0, 0, 5)\n line (0, 0, -8)\n}\n"
                    "part plate = sweep up {\n samples 96\n between 2\n up (0, 1, 0)\n cap flat\n"
                    " key 0 disc(20)\n key 1 disc(20)\n}\n"
                    "part well = sweep down {\n samples 32\n between 8\n up (0, 1, 0)\n cap flat\n"
                    " key 0 disc(2)\n key 1 disc(2)\n}\n"
                    "export difference(plate, well)\n";
  Diagnostics d;
  Scene scene = test::evalString(src, d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  BuildOptions bo;
  bo.quality = Quality::Preview;
  std::vector<ExportNode> nodes = buildScene(scene, bo, d);
  ASSERT_EQ(nodes.size(), 1u) << d.formatBrief();
  RenderOptions o;
  o.view = View::Top;
  o.width = o.height = 200;
  Image img;
  std::string err;
  ASSERT_TRUE(renderImage(nodes[0].mesh, o, img, err)) << err;
  auto brightness = [&](int x, int y) {
    const unsigned char* p = &img.rgb[(static_cast<size_t>(y) * img.width + x) * 3];
    return (p[0] + p[1] + p[2]) / 3.0;
  };
  // The plate fills the picture but for its 8% margin: the centre is the
  // well's floor, a point halfway out is the plate's open top.
  double floor = brightness(100, 100), top = brightness(100, 50);
  EXPECT_LT(top, 240) << "the plate, not the background";
  EXPECT_LT(floor, 0.7 * top) << "floor " << floor << ", open top " << top;
  // The same picture on one thread as on two.
  for (int threads : {1, 2}) {
    o.threads = threads;
    Image again;
    ASSERT_TRUE(renderImage(nodes[0].mesh, o, again, err)) << err;
    EXPECT_EQ(again.rgb, img.rgb) << threads << " threads";
  }
}

// The spread (standard deviation) of brightness over the pixels the model
// covers: the ear's folds shade from light to dark; the inner face of the
// block of head is flat but for its rounded rim (default ear at preview:
// 22.5 for the right ear, 22.1 for the left from its side, 9.9 for the
// left's inner face).
double shadeSpread(const Mesh& mesh, View view, bool leftEar) {
  RenderOptions o;
  o.view = view;
  o.leftEar = leftEar;
  o.width = o.height = 160;
  Image img;
  std::string err;
  EXPECT_TRUE(renderImage(mesh, o, img, err)) << err;
  double sum = 0, sum2 = 0, n = 0;
  for (size_t i = 0; i + 2 < img.rgb.size(); i += 3) {
    double v = (img.rgb[i] + img.rgb[i + 1] + img.rgb[i + 2]) / 3.0;
    if (v > 240) continue;  // the background
    sum += v, sum2 += v * v, n += 1;
  }
  return n > 0 ? std::sqrt(std::max(sum2 / n - (sum / n) * (sum / n), 0.0)) : 0.0;
}

// The views are named for a right ear; a left ear (models/ear-left.ear, the
// right one mirrored) is drawn from its own side, so `--view lateral` shows
// its outside as it does a right ear's, not the inner face of the block of
// head behind it.
TEST(Export, RenderDrawsALeftEarFromItsOwnSide) {
  Mesh right = test::buildModel("ear.ear", Quality::Preview), left = test::buildModel("ear-left.ear", Quality::Preview);
  EarSide rs = earSide(right), ls = earSide(left);
  EXPECT_EQ(rs.kind, EarSide::BothSides);
  EXPECT_TRUE(rs.right);
  EXPECT_EQ(ls.kind, EarSide::BothSides);
  EXPECT_FALSE(ls.right);
  double ear = shadeSpread(right, View::Lateral, false);
  double own = shadeSpread(left, View::Lateral, true), inside = shadeSpread(left, View::Lateral, false);
  EXPECT_GT(own, 0.8 * ear) << "right " << ear << ", left " << own;
  EXPECT_LT(own, 1.25 * ear) << "right " << ear << ", left " << own;
  EXPECT_LT(inside, 0.6 * own) << "the inner face " << inside << ", the ear " << own;
  // A shape out on one side only is not taken for an ear on a block of head
  // (the CLI draws it from the side the view names).
  Mesh one;
  one.positions = {{0, 2, 0}, {1, 2, 0}, {0, 3, 0}, {0, 2, 1}};
  one.faceSizes = {3, 3, 3, 3};
  one.faceVerts = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  EXPECT_EQ(earSide(one).kind, EarSide::OneSide);
  EXPECT_FALSE(earSide(one).right);
}

}  // namespace
}  // namespace pinna
