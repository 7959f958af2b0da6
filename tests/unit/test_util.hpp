// Helpers shared by the unit tests.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pinna/build.hpp"
#include "pinna/eval.hpp"
#include "pinna/export.hpp"
#include "pinna/grammar.hpp"
#include "pinna/population.hpp"

namespace pinna::test {

// The largest dihedral angle, in degrees, of a built surface without creases
// (the default ear's and the control targets' tests ask it).
constexpr double kNoCrease = 25;

inline std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Evaluates `src` as "test.ear"; `files` serves imports from memory.
inline Scene evalString(const std::string& src, Diagnostics& diags,
                        const std::map<std::string, std::string>& files = {},
                        std::vector<Define> defines = {}) {
  EvalOptions opts;
  opts.defines = std::move(defines);
  opts.readFile = [files](const std::string& path, std::string& text, std::string& err) {
    auto it = files.find(path);
    if (it == files.end()) {
      err = "no such file or not readable";
      return false;
    }
    text = it->second;
    return true;
  };
  return evaluateSource("test.ear", src, opts, diags);
}

/// The brief diagnostics of evaluating `src`.
inline std::string diagnose(const std::string& src, const std::map<std::string, std::string>& files = {},
                            std::vector<Define> defines = {}) {
  Diagnostics diags;
  evalString(src, diags, files, std::move(defines));
  return diags.formatBrief();
}

/// Expects the first diagnostic of `src` to be an error at `loc` ("line:col")
/// whose message contains `text`.
inline void expectError(const std::string& src, const std::string& loc, const std::string& text) {
  Diagnostics diags;
  evalString(src, diags);
  ASSERT_TRUE(diags.hasErrors()) << "no error for:\n" << src;
  const Diagnostic& d = diags.all().front();
  std::string got = std::to_string(d.range.begin.line) + ":" + std::to_string(d.range.begin.col);
  EXPECT_EQ(got, loc) << diags.formatBrief();
  EXPECT_NE(d.message.find(text), std::string::npos) << diags.formatBrief();
}

/// `disc(r)`: a circle of radius r as four Bezier quarters.
inline const char* const kDisc =
    "rule disc(r) = section {\n start (r, 0)\n curve (r, 0.5523 * r), (0.5523 * r, r), (0, r)\n"
    " smooth (-r, 0.5523 * r), (-r, 0)\n smooth (-0.5523 * r, -r), (0, -r)\n smooth (r, -0.5523 * r), (r, 0)\n}\n";

/// A small valid scene prefix: a path `p` with 2 segments and a section `s`.
inline const char* kPrefix = R"(path p {
  start (0, 0, 0)
  curve (0, 0, 3), (0, 0, 6), (0, 0, 10)
  smooth (0, 0, 14), (0, 0, 20)
}
section s {
  start (1, 0)
  anchor a
  curve (1, 1), (-1, 1), (-1, 0)
  anchor b
  curve (-1, -1), (1, -1), (1, 0)
}
)";

/// Reads a written .glb or .gltf back and expects one solid: closed,
/// manifold, one component, positive volume.
inline void expectOneSolidFile(const std::string& path) {
  Mesh read;
  std::string why;
  ASSERT_TRUE(readGltf(path, read, why)) << why;
  MeshStats st = meshStats(read);
  EXPECT_TRUE(st.closed()) << path;
  EXPECT_TRUE(st.manifold()) << path;
  EXPECT_EQ(st.components, 1u) << path;
  EXPECT_GT(st.volume, 0) << path;
}

/// A shipped model (a path under models/) built through the library, with
/// `defines` set: its one exported mesh, or an empty one when it did not
/// build. What the build said is left in `said` when one is given.
inline Mesh buildModel(const std::string& name, Quality q = Quality::Final, const std::vector<Define>& defines = {},
                       Diagnostics* said = nullptr) {
  Diagnostics own;
  Diagnostics& d = said ? *said : own;
  EvalOptions eo;
  eo.defines = defines;
  Scene s = evaluateFile(std::string(PINNA_SOURCE_DIR) + "/models/" + name, eo, d);
  BuildOptions bo;
  bo.quality = q;
  std::vector<ExportNode> nodes = buildScene(s, bo, d);
  EXPECT_FALSE(d.hasErrors()) << name << "\n" << d.formatBrief();
  EXPECT_EQ(nodes.size(), 1u) << name;
  return nodes.size() == 1 ? nodes[0].mesh : Mesh{};
}

/// Evaluates every script under models/ (it must evaluate without error) and
/// calls check(path, scene, diags) for each; returns how many there were.
template <typename Check>
int forEachModel(Check check) {
  namespace fs = std::filesystem;
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(PINNA_SOURCE_DIR) / "models")) {
    if (e.path().extension() != ".ear") continue;
    Diagnostics d;
    EvalOptions opts;
    Scene s = evaluateFile(e.path().string(), opts, d);
    EXPECT_FALSE(d.hasErrors()) << e.path() << "\n" << d.formatBrief();
    if (d.hasErrors()) continue;
    check(e.path().string(), s, d);
    ++n;
  }
  return n;
}

/// A sweep bent tighter than its section (it crimps): part `tight`, whose
/// first key is on line 12.
inline const char* kTightBend = R"(path bend {
  start (0, 0, 0)
  curve (10, 0, 0), (10, 0, 0), (10, 10, 0)
}
section big {
  start (8, 0)
  curve (8, 4), (-8, 4), (-8, 0)
  curve (-8, -4), (8, -4), (8, 0)
}
part tight = sweep bend {
  up (0, 0, 1)
  key 0 big
  key 1 big
}
)";

/// An elliptic section `w` across and `h` high, centred on the origin, for
/// scripts that follow a preamble of their own: `oval(w, h)`.
inline const char* const kOval = R"(rule oval(w, h) = section {
  start (w / 2, 0)
  curve (w / 2, 0.276 * h), (0.276 * w, h / 2), (0, h / 2)
  smooth (-w / 2, 0.276 * h), (-w / 2, 0)
  smooth (-0.276 * w, -h / 2), (0, -h / 2)
  smooth (w / 2, -0.276 * h), (w / 2, 0)
}
)";

/// A plate d5 tall, centred on the origin (`d5` is its script's own value),
/// joined to a post across it at height `postZ` (an expression, which may
/// use d5): the union fails where the plate does not reach the post.
inline std::string plateAndPost(const std::string& d5, const std::string& postZ) {
  return "param d5 = " + d5 + "\n" + kOval + R"(path up {
  start (0, -6 mm, -d5 / 2)
  line (0, -6 mm, d5 / 2)
}
path across {
  start (-12 mm, -6 mm, )" + postZ + R"()
  line (12 mm, -6 mm, )" + postZ + R"()
}
part plate = sweep up {
  samples 16
  between 2
  up (0, 1, 0)
  cap flat
  key 0 oval(16 mm, 8 mm)
  key 1 oval(16 mm, 8 mm)
}
part post = sweep across {
  up (0, 0, 1)
  key 0 oval(3 mm, 3 mm)
  key 1 oval(3 mm, 3 mm)
}
export union(plate, post)
)";
}

// The CIPIC measures that `pinna measure --json` printed without a value:
// none for an ear that has every feature they are taken on.
inline std::vector<std::string> unmeasured(const std::string& json) {
  const nlohmann::json j = nlohmann::json::parse(json);
  std::vector<std::string> out;
  for (const char* k : kMeasureNames)
    if (!j.contains(k) || !j[k].is_number()) out.emplace_back(k);
  return out;
}

}  // namespace pinna::test
