// The CIPIC subject table: every human ear in tests/data/cipic_anthro.csv
// with all ten pinna measures (left ears from models/ear-left.ear, right
// ones from models/ear.ear) is built through the CLI at final quality with
// its ten measures asked for, as a user would, and the written .glb is
// measured on its own: lengths within 3%, angles within 2 degrees. A
// fitted ten-measure build takes about a minute, so this suite carries the
// ctest label "cipic" and runs on its own (`ctest -L cipic`, see README).
#include <array>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "../support/process.hpp"
#include "pinna/population.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

struct Ear {
  std::string name;            // "s003_right"
  std::string model;           // models/ear.ear or models/ear-left.ear
  std::array<double, kMeasureCount> asks{};  // mm and degrees, in kMeasureNames order
};

void PrintTo(const Ear& e, std::ostream* os) { *os << e.name; }

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// The complete human ears of the table: KEMAR (subjects 21 and 165) is a
// manikin, and an ear missing any of the ten is left out.
std::vector<Ear> ears() {
  std::ifstream in(std::string(PINNA_SOURCE_DIR) + "/tests/data/cipic_anthro.csv");
  std::string line;
  std::vector<Ear> out;
  if (!std::getline(in, line)) return out;
  std::vector<std::string> head = splitCsv(line);
  auto column = [&](const std::string& name) {
    for (size_t i = 0; i < head.size(); ++i)
      if (head[i] == name) return static_cast<int>(i);
    return -1;
  };
  const double kDeg = 180.0 / 3.14159265358979323846;
  while (std::getline(in, line)) {
    std::vector<std::string> row = splitCsv(line);
    if (row.empty() || row[0] == "21" || row[0] == "165") continue;
    for (const char* side : {"L", "R"}) {
      Ear e;
      char id[32];
      std::snprintf(id, sizeof id, "s%03d_%s", std::atoi(row[0].c_str()), side[0] == 'L' ? "left" : "right");
      e.name = id;
      e.model = side[0] == 'L' ? "models/ear-left.ear" : "models/ear.ear";
      bool complete = true;
      for (int i = 0; i < kMeasureCount && complete; ++i) {
        std::string m = kMeasureNames[static_cast<size_t>(i)];
        int c = column(std::string(side) + "_" + m + (i < 8 ? "_cm" : "_rad"));
        if (c < 0 || static_cast<size_t>(c) >= row.size() || row[static_cast<size_t>(c)].empty()) {
          complete = false;
          break;
        }
        double v = std::stod(row[static_cast<size_t>(c)]);
        e.asks[static_cast<size_t>(i)] = i < 8 ? v * 10 : v * kDeg;
      }
      if (complete) out.push_back(e);
    }
  }
  return out;
}

class CipicSubject : public ::testing::TestWithParam<Ear> {};

TEST_P(CipicSubject, TheBuiltEarMeasuresAsTheSubject) {
  const Ear& e = GetParam();
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / ("cipic-" + e.name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::string glb = (dir / "ear.glb").string();
  std::vector<std::string> args = {"build", std::string(PINNA_SOURCE_DIR) + "/" + e.model, "-o", glb};
  for (int i = 0; i < kMeasureCount; ++i) {
    args.push_back("-D");
    args.push_back(std::string(kMeasureNames[static_cast<size_t>(i)]) + "=" +
                   std::to_string(e.asks[static_cast<size_t>(i)]) + (i < 8 ? "mm" : "deg"));
  }
  test::ChildResult built = test::runChild(args, {}, 900);
  if (built.status != 0) std::printf("cipic: %s build failed\n", e.name.c_str());
  ASSERT_EQ(built.status, 0) << built.err;
  // One solid, read back from the file (no second shell, such as a hollow inside it).
  test::expectOneSolidFile(glb);
  test::ChildResult measured = test::runChild({"measure", glb, "--json"});
  ASSERT_EQ(measured.status, 0) << measured.err;
  nlohmann::json m = nlohmann::json::parse(measured.out);
  for (int i = 0; i < kMeasureCount; ++i) {
    const char* name = kMeasureNames[static_cast<size_t>(i)];
    double asked = e.asks[static_cast<size_t>(i)];
    SCOPED_TRACE(name);
    // One line per measure, for the README's table (scripts/cipic-table reads them).
    if (!m[name].is_number()) {
      std::printf("cipic: %s %s asked %.2f measured none\n", e.name.c_str(), name, asked);
      ADD_FAILURE() << name << " is not measured: " << measured.out;
      continue;
    }
    double got = m[name].get<double>();
    std::printf("cipic: %s %s asked %.2f measured %.2f\n", e.name.c_str(), name, asked, got);
    if (i >= 8) EXPECT_NEAR(got, asked, 2.0) << built.out;
    else EXPECT_NEAR(got, asked, 0.03 * asked) << built.out;
  }
}

INSTANTIATE_TEST_SUITE_P(Table, CipicSubject, ::testing::ValuesIn(ears()),
                         [](const auto& p) { return p.param.name; });

TEST(CipicTable, HoldsTheSeventyHumanEars) {
  // 35 subjects with both ears measured on all ten (the stats' n = 35 a side).
  std::vector<Ear> all = ears();
  size_t left = 0;
  for (const Ear& e : all) left += e.model == "models/ear-left.ear";
  EXPECT_EQ(all.size(), 70u);
  EXPECT_EQ(left, 35u);
}

}  // namespace
}  // namespace pinna
