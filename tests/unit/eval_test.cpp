#include <cmath>

#include "test_util.hpp"

namespace pinna {
namespace {

using test::diagnose;
using test::evalString;
using test::expectError;
using test::kPrefix;

const ParamInfo& param(const Scene& s, const std::string& name) {
  for (const ParamInfo& p : s.params)
    if (p.name == name) return p;
  static ParamInfo none;
  ADD_FAILURE() << "no param " << name;
  return none;
}

TEST(Eval, UnitsResolveToMillimetresAndRadians) {
  Diagnostics d;
  Scene s = evalString(R"(param a = 1.5 cm
param b = 90 deg
param c = 2 rad
param e = a * a
param f = sqrt(e)
param g = a / (3 mm)
param h = (1, 2 cm, 3)
)",
                       d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_DOUBLE_EQ(param(s, "a").value.x, 15);
  EXPECT_EQ(param(s, "a").lengthDim, 1);
  EXPECT_DOUBLE_EQ(param(s, "b").value.x, kPi / 2);
  EXPECT_EQ(param(s, "b").angleDim, 1);
  EXPECT_DOUBLE_EQ(param(s, "c").value.x, 2);
  EXPECT_EQ(param(s, "e").lengthDim, 2);
  EXPECT_DOUBLE_EQ(param(s, "f").value.x, 15);
  EXPECT_EQ(param(s, "f").lengthDim, 1);
  EXPECT_EQ(param(s, "g").lengthDim, 0);
  EXPECT_DOUBLE_EQ(param(s, "g").value.x, 5);
  EXPECT_EQ(param(s, "h").components, 3);
  EXPECT_EQ(param(s, "h").value, Vec3(1, 20, 3));
}

TEST(Eval, ExpressionsAndFunctions) {
  Diagnostics d;
  Scene s = evalString(R"(param a = -2 ^ 2
param b = 2 ^ 3 ^ 2
param c = min(3 mm, 1 mm, 2 mm) + max(1, 4)
param e = clamp(7, 0, 5) + abs(-2)
param f = sin(30 deg) + cos(0 deg) + tan(45 deg)
param g = atan2(1 mm, 1 mm)
param h = lerp((0, 0, 0), (2, 4, 6), 0.25)
param i = x(h) + y(h) + z(h)
param j = (1 + 2) * 3 - 4 / 2
)",
                       d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_DOUBLE_EQ(param(s, "a").value.x, -4);
  EXPECT_DOUBLE_EQ(param(s, "b").value.x, 512);
  EXPECT_DOUBLE_EQ(param(s, "c").value.x, 5);
  EXPECT_DOUBLE_EQ(param(s, "e").value.x, 7);
  EXPECT_NEAR(param(s, "f").value.x, 2.5, 1e-12);
  EXPECT_NEAR(param(s, "g").value.x, kPi / 4, 1e-12);
  EXPECT_EQ(param(s, "h").value, Vec3(0.5, 1, 1.5));
  EXPECT_DOUBLE_EQ(param(s, "i").value.x, 3);
  EXPECT_DOUBLE_EQ(param(s, "j").value.x, 7);
}

TEST(Eval, UnitErrors) {
  expectError("param a = 3 mm + 20 deg", "1:11", "unit mismatch: cannot add a length (mm) and an angle");
  expectError("param a = 3 + 20 deg", "1:11", "unit mismatch");
  expectError("param a = sin(30)", "1:15", "must be an angle");
  expectError("param a = sqrt(2 mm)", "1:16", "has no unit");
  expectError("param a = (1 mm) ^ 0.5", "1:20", "whole power");
  expectError("param a = (1 mm, 2 deg)", "1:18", "vector components mix");
}

TEST(Eval, NumericErrors) {
  expectError("param a = 1 / 0", "1:15", "division by zero");
  expectError("param a = 0 / 0", "1:15", "division by zero");
  expectError("param a = 1e300 * 1e300", "1:11", "not a finite number");
  expectError("param a = sqrt(-1)", "1:16", "negative");
  expectError("param a = 10 ^ 400", "1:11", "not a finite number");
}

TEST(Eval, OverridesReplaceParamsWithChecks) {
  const char* src = "param w = 5 mm\nparam t = 10 deg\nparam twice = 2 * w\n";
  Diagnostics d;
  Scene s = evalString(src, d, {}, {{"w", "7mm"}, {"t", "0.5 rad"}});
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_DOUBLE_EQ(param(s, "w").value.x, 7);
  EXPECT_TRUE(param(s, "w").overridden);
  EXPECT_DOUBLE_EQ(param(s, "twice").value.x, 14);
  EXPECT_DOUBLE_EQ(param(s, "t").value.x, 0.5);
  Diagnostics d2;
  Scene s2 = evalString(src, d2, {}, {{"w", "7"}});  // plain number = mm
  EXPECT_FALSE(d2.hasErrors());
  EXPECT_DOUBLE_EQ(param(s2, "w").value.x, 7);
  EXPECT_EQ(diagnose(src, {}, {{"t", "30"}}),
            "1:1: error: -D t must be an angle, found a plain number\n"
            "  hint: give the unit, e.g. -D t=30deg\n");
  EXPECT_EQ(diagnose(src, {}, {{"ww", "3"}}),
            "error: -D ww: the script has no param of that name\n  hint: did you mean 'w'?\n");
  EXPECT_EQ(diagnose(src, {}, {{"w", "(1, 2)"}}),
            "1:1: error: -D w must be a length (mm), found a 2D vector\n");
  EXPECT_EQ(diagnose(src, {}, {{"w", "3 +"}}), "1:4: error: expected a value, found end of file\n");
}

TEST(Eval, PathsSectionsAndKeys) {
  Diagnostics d;
  Scene s = evalString(std::string(kPrefix) + R"(part k = sweep p {
  samples 20
  between 3
  interpolate linear
  frame frenet
  up (0, 2, 0)
  cap start flat
  cap end none
  key 0 s
  key 1.35 s scale (2, 3) twist 90 deg offset (1, 2)
  key 2 s scale 0.5
}
)",
                       d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(s.paths.size(), 1u);
  EXPECT_EQ(s.paths[0].name, "p");
  EXPECT_EQ(s.paths[0].curve.segments(), 2);
  // `smooth` mirrors the previous control point.
  EXPECT_EQ(s.paths[0].curve.points[4], Vec3(0, 0, 14));
  EXPECT_EQ(s.paths[0].smoothJoints, std::vector<int>{1});
  ASSERT_EQ(s.sections.size(), 1u);
  ASSERT_EQ(s.sections[0].anchors.size(), 2u);
  EXPECT_EQ(s.sections[0].anchors[0].segment, 0);
  EXPECT_EQ(s.sections[0].anchors[1].segment, 1);
  ASSERT_EQ(s.solids.size(), 1u);
  const Solid& k = s.solids[0];
  EXPECT_EQ(k.name, "k");
  EXPECT_EQ(k.settings.samples, 20);
  EXPECT_EQ(k.settings.between, 3);
  EXPECT_EQ(k.settings.interpolation, Interpolation::Linear);
  EXPECT_EQ(k.settings.frame, FrameMethod::Frenet);
  EXPECT_TRUE(k.settings.hasUp);
  EXPECT_EQ(k.settings.up, Vec3(0, 1, 0));
  EXPECT_EQ(k.settings.capStart, CapStyle::Flat);
  EXPECT_EQ(k.settings.capEnd, CapStyle::None);
  ASSERT_EQ(k.keys.size(), 3u);
  EXPECT_EQ(k.keys[1].segment, 1);
  EXPECT_NEAR(k.keys[1].u, 0.35, 1e-12);
  EXPECT_EQ(k.keys[1].scale, Vec2(2, 3));
  EXPECT_DOUBLE_EQ(k.keys[1].twist, kPi / 2);
  EXPECT_EQ(k.keys[1].offset, Vec2(1, 2));
  EXPECT_EQ(k.keys[2].segment, 1);
  EXPECT_DOUBLE_EQ(k.keys[2].u, 1);
  EXPECT_EQ(k.keys[2].range.begin.line, 23u);
}

TEST(Eval, SweepDefaults) {
  Diagnostics d;
  Scene s = evalString(std::string(kPrefix) + "part k = sweep p {\n key 0 s\n key 2 s\n}\n", d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  const SweepSettings& st = s.solids[0].settings;
  EXPECT_EQ(st.samples, 64);
  EXPECT_EQ(st.between, 8);
  EXPECT_EQ(st.interpolation, Interpolation::Marriott);
  EXPECT_EQ(st.frame, FrameMethod::Rmf);
  EXPECT_FALSE(st.hasUp);
  EXPECT_EQ(st.capStart, CapStyle::Round);
}

TEST(Eval, SweepErrors) {
  std::string pre = kPrefix;
  expectError(pre + "part k = sweep p {\n key 0 s\n key 2.5 s\n}", "15:6", "outside the path");
  expectError(pre + "part k = sweep p {\n key 1 s\n key 0.5 s\n}", "15:6", "must increase");
  expectError(pre + "part k = sweep p {\n key 1 s\n}", "13:10", "at least two keys");
  expectError(pre + "part k = sweep p {\n samples 5000\n key 0 s\n key 1 s\n}", "14:10",
              "samples must be between 3 and 4096");
  expectError(pre + "part k = sweep p {\n between 2.5\n key 0 s\n key 1 s\n}", "14:10",
              "whole number");
  expectError(pre + "part k = sweep p {\n key 0 s twist 4\n key 1 s\n}", "14:16", "must be an angle");
  expectError(pre + "part k = sweep p {\n key 0 s scale 0\n key 1 s\n}", "14:16", "positive");
  expectError(pre + "part k = sweep p {\n key 0 p\n key 1 s\n}", "14:8", "needs a section, found a path");
  expectError(pre + "part k = sweep s {\n key 0 s\n key 1 s\n}", "13:16", "follows a path");
  expectError(pre + "part k = sweep p {\n frame fernet\n key 0 s\n key 1 s\n}", "14:8",
              "unknown frame method 'fernet'");
  expectError(pre + "part k = sweep p {\n up (0, 0, 0)\n key 0 s\n key 1 s\n}", "14:5", "not be zero");
  expectError(pre + "part k = sweep p {\n samples 8\n samples 9\n key 0 s\n key 1 s\n}", "15:2",
              "set twice");
}

TEST(Eval, SectionAndPathErrors) {
  expectError("section s {\n start (0, 0)\n line (1, 0)\n line (1, 1)\n}", "1:9", "not closed");
  expectError("section s {\n start (0, 0)\n curve (1, 0), (1, 1), (0, 0)\n}", "1:9", "at least 2 segments");
  expectError("path p {\n line (1, 0, 0)\n}", "2:2", "must begin with 'start'");
  expectError("path p {\n start (0, 0, 0)\n}", "1:6", "at least one segment");
  expectError("path p {\n start (0, 0)\n line (1, 0, 0)\n}", "2:8", "expected a 3D point");
  expectError("path p {\n start (0, 0, 0)\n smooth (1, 0, 0), (2, 0, 0)\n}", "3:2", "none before it");
  expectError("path p {\n start (0, 0, 0)\n line (1, 0, 0)\n anchor a\n}", "4:2", "anchors belong to sections");
  expectError("section s {\n start (1, 0)\n anchor a\n line (0, 1)\n anchor a\n line (1, 0)\n}", "5:2",
              "appears twice");
}

TEST(Eval, SmoothJoinWarnsWhenNotTangentContinuous) {
  // The first segment ends with a zero-length tangent, so mirroring gives none.
  Diagnostics d;
  evalString("path p {\n start (0, 0, 0)\n curve (1, 0, 0), (2, 0, 0), (2, 0, 0)\n"
             " smooth (3, 0, 1), (4, 0, 0)\n}\n",
             d);
  EXPECT_FALSE(d.hasErrors());
  EXPECT_EQ(d.formatBrief(),
            "4:2: warning: this 'smooth' join is not tangent-continuous\n"
            "  hint: the segment before it ends with a zero-length tangent: move its second "
            "control point off its end point\n");
  // Affine transforms keep a proper smooth join G1: no warning.
  Diagnostics d2;
  evalString("path p {\n start (0, 0, 0)\n curve (1, 0, 0), (2, 1, 0), (3, 1, 0)\n"
             " smooth (4, 2, 1), (5, 0, 0)\n scale (1, 3, 0.5)\n mirror (1, 1, 0)\n}\n",
             d2);
  EXPECT_EQ(d2.formatBrief(), "");
}

TEST(Eval, TransformsOnPathsPointsAndParts) {
  Diagnostics d;
  Scene s = evalString(std::string(kPrefix) + R"(path q = rotate(translate(p, (1, 0, 0)), 90 deg, (0, 0, 1))
param v = mirror((1, 2, 3), (0, 1, 0))
param w = scale((1, 2, 3), (2, 1, 0.5))
part k = sweep p { key 0 s
 key 1 s }
part m = mirror(k, (0, 1, 0))
section s2 = rotate(scale(s, (2, 1)), 90 deg)
)",
                       d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(s.paths.size(), 3u);  // p, the translated p, and q
  EXPECT_NEAR(s.paths[2].curve.points[0].x, 0, 1e-12);
  EXPECT_NEAR(s.paths[2].curve.points[0].y, 1, 1e-12);
  EXPECT_EQ(param(s, "v").value, Vec3(1, -2, 3));
  EXPECT_EQ(param(s, "w").value, Vec3(2, 2, 1.5));
  const Solid& m = s.solids[1];
  EXPECT_EQ(m.kind, Solid::Kind::Transform);
  EXPECT_EQ(m.inputs, std::vector<int>{0});
  EXPECT_DOUBLE_EQ(m.matrix[1][1], -1);
  ASSERT_EQ(s.sections.size(), 3u);
  EXPECT_NEAR(s.sections[2].curve.points[0].x, 0, 1e-12);
  EXPECT_NEAR(s.sections[2].curve.points[0].y, 2, 1e-12);
}

TEST(Eval, RulesExpandWithArgumentsAndTrace) {
  Diagnostics d;
  Scene s = evalString(std::string(kPrefix) + R"(rule r(pa, width) = sweep pa {
  key 0 s scale width
  key 1 s
}
rule twice(x) = 2 * x
part a = union(r(p, 2), r(pa: p, width: twice(1.5)))
)",
                       d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(s.solids.size(), 3u);
  EXPECT_EQ(s.solids[0].name, "a/r");
  EXPECT_EQ(s.solids[0].keys[0].scale, Vec2(2));
  EXPECT_EQ(s.solids[1].keys[0].scale, Vec2(3));
  ASSERT_EQ(s.solids[0].trace.size(), 1u);
  EXPECT_EQ(s.solids[0].trace[0].message, "in rule 'r' called here");
  EXPECT_EQ(s.solids[2].kind, Solid::Kind::Union);
  EXPECT_EQ(s.solids[2].name, "a");
  EXPECT_EQ(s.solids[2].inputs, (std::vector<int>{0, 1}));
  EXPECT_EQ(s.parts, std::vector<int>{2});
}

TEST(Eval, RuleErrorsCarryTheCallChain) {
  EXPECT_EQ(diagnose("rule f(x) = x + 1 deg\nrule g(y) = f(y)\nparam a = g(2 mm)\n"),
            "1:13: error: unit mismatch: cannot add a length (mm) and an angle\n"
            "2:13: note: in rule 'f' called here\n"
            "3:11: note: in rule 'g' called here\n");
  EXPECT_EQ(diagnose("rule f(x) = g(x)\nrule g(x) = f(x)\nparam a = f(1)\n"),
            "2:13: error: rule recursion: f -> g -> f\n"
            "  hint: rules cannot call themselves, directly or through other rules\n"
            "1:13: note: in rule 'g' called here\n"
            "3:11: note: in rule 'f' called here\n");
  expectError("rule f(x, y) = x\nparam a = f(1)", "2:11", "takes 2 arguments, 1 given");
  expectError("rule f(x) = x\nparam a = f(z: 1)", "2:13", "has no parameter 'z'");
  expectError("rule min(x) = x", "1:6", "built-in function");
}

TEST(Eval, ExponentialExpansionIsStopped) {
  std::string src = "rule r0(x) = x + 1\n";
  for (int i = 1; i <= 20; ++i)
    src += "rule r" + std::to_string(i) + "(x) = r" + std::to_string(i - 1) + "(x) + r" +
           std::to_string(i - 1) + "(x)\n";
  src += "param a = r20(1)\n";
  Diagnostics d;
  evalString(src, d);
  ASSERT_TRUE(d.hasErrors());
  EXPECT_EQ(d.all()[0].message, "more than 10000 rule expansions in one script");
}

TEST(Eval, NamesAndHints) {
  EXPECT_EQ(diagnose("param width = 1\nparam b = widht\n"),
            "2:11: error: unknown name 'widht'\n  hint: did you mean 'width'?\n");
  EXPECT_EQ(diagnose("param a = 1\nparam a = 2\n"),
            "2:7: error: 'a' is already declared\n1:7: note: first declared here\n");
  EXPECT_EQ(diagnose("param a = b\nparam b = 2\n"),
            "1:11: error: 'b' is used before it is declared\n"
            "  hint: move its declaration above this line\n"
            "2:7: note: declared here\n");
  expectError("rule f(x) = x\nparam a = f", "2:11", "is a rule");
  expectError("rule f(x) = x param f = 1", "1:21", "'f' is already declared");
  expectError("param a = lenght(1)", "1:11", "unknown rule or function 'lenght'");
}

TEST(Eval, JoinsFormADag) {
  Diagnostics d;
  Scene s = evalString(std::string(kPrefix) + R"(part a = sweep p { key 0 s
 key 1 s }
part b = sweep p { key 1 s
 key 2 s }
part c = blend(a, b, radius: 1.5 mm)
export smooth(c, level: 3)
export a
)",
                       d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(s.solids.size(), 4u);
  EXPECT_EQ(s.solids[2].kind, Solid::Kind::Blend);
  EXPECT_DOUBLE_EQ(s.solids[2].radius, 1.5);
  EXPECT_EQ(s.solids[3].kind, Solid::Kind::Smooth);
  EXPECT_EQ(s.solids[3].level, 3);
  EXPECT_EQ(s.solids[3].inputs, std::vector<int>{2});
  ASSERT_EQ(s.exports.size(), 2u);
  EXPECT_EQ(s.exports[0].solid, 3);
  EXPECT_EQ(s.exports[1].solid, 0);
  expectError(std::string(kPrefix) + "part a = sweep p { key 0 s\n key 1 s }\npart c = blend(a, a)", "15:10",
              "needs a radius");
  expectError(std::string(kPrefix) + "part a = sweep p { key 0 s\n key 1 s }\npart c = smooth(a, level: 9)",
              "15:27", "between 0 and 4");
  expectError(std::string(kPrefix) + "part c = union(p, s)", "13:16", "expected a part, found a path");
  expectError("param a = 1\nexport a", "2:8", "export takes a part");
}

TEST(Eval, Landmarks) {
  Diagnostics d;
  Scene s = evalString(std::string(kPrefix) + R"(part a = sweep p { key 0 s
 key 2 s }
landmark l1 = at(p, 1)
landmark l2 = on(a, 0.5, b)
landmark l3 = l1 + (1, 0, 0)
)",
                       d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(s.landmarks.size(), 3u);
  EXPECT_EQ(s.landmarks[0].point, Vec3(0, 0, 10));
  EXPECT_EQ(s.landmarks[1].kind, Landmark::Kind::OnPart);
  EXPECT_EQ(s.landmarks[1].anchor, "b");
  EXPECT_EQ(s.landmarks[2].point, Vec3(1, 0, 10));
  expectError(std::string(kPrefix) + "part a = sweep p { key 0 s\n key 2 s }\nlandmark l = on(a, 1, c)",
              "15:23", "has no anchor 'c'");
  expectError(std::string(kPrefix) + "landmark l = at(p, 3)", "13:20", "outside the path");
}

TEST(Eval, ImportsResolveRelativeAndDetectCycles) {
  std::map<std::string, std::string> files = {
      {"lib/a.ear", "import \"b.ear\"\nparam a = b + 1 mm\n"},
      {"lib/b.ear", "param b = 2 mm\n"},
      {"c1.ear", "import \"c2.ear\"\n"},
      {"c2.ear", "import \"c1.ear\"\n"},
  };
  Diagnostics d;
  Scene s = evalString("import \"lib/a.ear\"\nimport \"lib/b.ear\"\nparam c = a\n", d, files);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_DOUBLE_EQ(param(s, "c").value.x, 3);
  EXPECT_EQ(diagnose("import \"c1.ear\"\n", files),
            "1:8: error: import cycle: c1.ear -> c2.ear -> c1.ear\n"
            "  hint: a file cannot import itself, directly or through others\n"
            "1:8: note: in the file imported here\n"
            "1:8: note: in the file imported here\n");
  EXPECT_EQ(diagnose("import \"test.ear\"\n"),
            "1:8: error: import cycle: test.ear -> test.ear\n"
            "  hint: a file cannot import itself, directly or through others\n");
  EXPECT_EQ(diagnose("import \"nope.ear\"\n"),
            "1:8: error: cannot read 'nope.ear': no such file or not readable\n");
}

TEST(Eval, ImportSettingsSetTheImportedParams) {
  std::map<std::string, std::string> files = {
      {"lib.ear", "param w = 5 mm\nparam t = 10 deg\nparam twice = 2 * w\n"},
      {"two.ear", "import \"lib.ear\" (w: 1 mm)\nparam u = w\n"},
  };
  Diagnostics d;
  Scene s = evalString("param k = 3\nimport \"lib.ear\" (w: k * 2 mm, t: 0.5 rad)\nparam c = twice\n", d, files);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  EXPECT_DOUBLE_EQ(param(s, "w").value.x, 6);
  EXPECT_DOUBLE_EQ(param(s, "c").value.x, 12);  // later params of the file see the setting
  EXPECT_DOUBLE_EQ(param(s, "t").value.x, 0.5);
  EXPECT_FALSE(param(s, "w").overridden);  // a setting is a value, not a measurement target

  // -D wins over a setting; the outermost file's setting wins over an inner one.
  Diagnostics d2;
  Scene s2 = evalString("import \"lib.ear\" (w: 2 mm)\n", d2, files, {{"w", "9"}});
  ASSERT_FALSE(d2.hasErrors()) << d2.formatBrief();
  EXPECT_DOUBLE_EQ(param(s2, "w").value.x, 9);
  Diagnostics d3;
  Scene s3 = evalString("import \"two.ear\" (w: 4 mm)\n", d3, files);
  ASSERT_FALSE(d3.hasErrors()) << d3.formatBrief();
  EXPECT_DOUBLE_EQ(param(s3, "u").value.x, 4);

  EXPECT_EQ(diagnose("import \"lib.ear\" (ww: 1 mm)\n", files),
            "1:19: error: 'lib.ear' has no param 'ww'\n  hint: did you mean 'w'?\n");
  EXPECT_EQ(diagnose("import \"lib.ear\" (t: 30)\n", files),
            "1:19: error: param 't' is an angle, found a plain number\n  hint: give the unit, e.g. 30 deg\n"
            "1:8: note: in the file imported here\n");
  EXPECT_EQ(diagnose("import \"lib.ear\" (w: 1 mm, w: 2 mm)\n", files),
            "1:28: error: param 'w' is set twice\n");
  EXPECT_EQ(diagnose("import \"lib.ear\" (3 mm)\n", files),
            "1:19: error: an import setting needs the name of a param\n"
            "  hint: write NAME: VALUE, e.g. (d5: 70 mm)\n");
  EXPECT_EQ(diagnose("import \"lib.ear\"\nimport \"lib.ear\" (w: 1 mm)\n", files),
            "2:8: error: 'lib.ear' is already imported, so its params cannot be set here\n"
            "  hint: set them at the file's first import\n");
}

TEST(Eval, ExportsOfImportedFilesAreIgnored) {
  std::string lib = std::string(kPrefix) + "part a = sweep p { key 0 s\n key 1 s }\nexport a\n";
  Diagnostics d;
  Scene s = evalString("import \"lib.ear\"\nexport mirror(a, (0, 1, 0))\n", d, {{"lib.ear", lib}});
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(s.exports.size(), 1u);
  EXPECT_EQ(s.solids[s.exports[0].solid].kind, Solid::Kind::Transform);
}

TEST(Eval, DefaultEarChecksClean) {
  Diagnostics d;
  EvalOptions opts;
  Scene s = evaluateFile(std::string(PINNA_SOURCE_DIR) + "/models/ear.ear", opts, d);
  EXPECT_EQ(d.formatBrief(), "");
  EXPECT_GE(s.parts.size(), 4u);
  std::vector<std::string> names;
  for (int i : s.parts) names.push_back(s.solids[i].name);
  for (const char* want : {"helix", "antihelix", "tragus", "lobe"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  // The CIPIC means are the defaults.
  EXPECT_DOUBLE_EQ(param(s, "d5").value.x, 64.2);
  EXPECT_DOUBLE_EQ(param(s, "d6").value.x, 29.1);
  EXPECT_EQ(s.exports.size(), 1u);
}

}  // namespace
}  // namespace pinna
