// The population sampler: the draw itself, and `pinna sample` end to end.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "../support/process.hpp"
#include "../support/solid_check.hpp"
#include "pinna/population.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

TEST(Population, DrawsMatchTheCipicStatisticsInsideTheirRange) {
  const Population& pop = cipicPopulation();
  const int n = 20000;
  std::vector<Measures> ears;
  for (int i = 0; i < n; ++i) ears.push_back(drawEar(pop, 42, static_cast<uint64_t>(i)));
  for (int k = 0; k < kMeasureCount; ++k) {
    SCOPED_TRACE(kMeasureNames[static_cast<size_t>(k)]);
    double sum = 0, sq = 0;
    for (const Measures& m : ears) {
      double v = m[static_cast<size_t>(k)];
      ASSERT_GE(v, pop.min[static_cast<size_t>(k)]);
      ASSERT_LE(v, pop.max[static_cast<size_t>(k)]);
      sum += v;
      sq += v * v;
    }
    double mean = sum / n, sd = std::sqrt(sq / n - mean * mean);
    // Keeping draws inside the observed range trims the tails a little.
    EXPECT_NEAR(mean, pop.mean[static_cast<size_t>(k)], 0.1 * pop.sd[static_cast<size_t>(k)]);
    EXPECT_NEAR(sd, pop.sd[static_cast<size_t>(k)], 0.2 * pop.sd[static_cast<size_t>(k)]);
  }
  // Correlations survive, within what keeping draws in range shifts them:
  // d4 with d5 (0.694), d3 with d7 (0.625), d1 with d2 (-0.028).
  auto corr = [&](int a, int b) {
    double ma = 0, mb = 0;
    for (const Measures& m : ears) ma += m[static_cast<size_t>(a)], mb += m[static_cast<size_t>(b)];
    ma /= n, mb /= n;
    double sab = 0, saa = 0, sbb = 0;
    for (const Measures& m : ears) {
      double x = m[static_cast<size_t>(a)] - ma, y = m[static_cast<size_t>(b)] - mb;
      sab += x * y, saa += x * x, sbb += y * y;
    }
    return sab / std::sqrt(saa * sbb);
  };
  EXPECT_NEAR(corr(3, 4), 0.694, 0.08);
  EXPECT_NEAR(corr(2, 6), 0.625, 0.08);
  EXPECT_NEAR(corr(0, 1), -0.028, 0.08);  // the range trims d1 and d2 together: about -0.09
  EXPECT_NEAR(corr(8, 9), 0.0, 0.05);
}

TEST(Population, AnEarDependsOnlyOnSeedAndIndex) {
  const Population& pop = cipicPopulation();
  EXPECT_EQ(drawEar(pop, 7, 3), drawEar(pop, 7, 3));
  EXPECT_NE(drawEar(pop, 7, 3), drawEar(pop, 7, 4));
  EXPECT_NE(drawEar(pop, 7, 3), drawEar(pop, 8, 3));
}

std::map<std::string, std::string> folderBytes(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) files[e.path().filename().string()] = test::readText(e.path().string());
  return files;
}

TEST(Sample, TheSameSeedGivesTheSameEarsOnAnyThreadCount) {
  fs::path base = fs::path(PINNA_BUILD_DIR) / "test-out" / "sample";
  fs::remove_all(base);
  std::string model = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  std::map<std::string, std::string> first;
  for (const char* threads : {"2", "1"}) {
    fs::path dir = base / threads;
    test::ChildResult r = test::runChild(
        {"sample", "--count", "3", "--seed", "11", "-o", dir.string(), "--model", model, "--quality", "preview",
         "--threads", threads, "--no-fit"},
        {}, test::kSanitized ? 900 : 120);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("sample: 3/3 ears, 0 failed"), std::string::npos) << r.err;
    std::map<std::string, std::string> files = folderBytes(dir);
    ASSERT_EQ(files.size(), 6u);
    if (first.empty()) first = files;
    EXPECT_TRUE(files == first) << "threads " << threads;
  }
  for (int i = 1; i <= 3; ++i) {
    std::string name = "ear-000" + std::to_string(i);
    // The JSON records the ear that was drawn and the measures applied to the script.
    nlohmann::json j = nlohmann::json::parse(first[name + ".json"]);
    Measures want = drawEar(cipicPopulation(), 11, static_cast<uint64_t>(i - 1));
    EXPECT_EQ(j["seed"], 11);
    EXPECT_NEAR(j["requested"]["d5"].get<double>(), want[4], 1e-3);
    EXPECT_NEAR(j["requested"]["theta2"].get<double>(), want[9], 1e-3);
    EXPECT_NE(std::find(j["applied"].begin(), j["applied"].end(), "d5"), j["applied"].end());
    // Each ear is a proper solid, checked on its bytes.
    test::Soup soup;
    std::string why;
    ASSERT_TRUE(test::readGlbSoup(first[name + ".glb"], soup, why)) << why;
    test::SolidReport rep = test::checkSoup(soup);
    EXPECT_TRUE(rep.ok()) << name << ": " << rep.problem;
  }
  // Different ears: the drawn sizes differ.
  EXPECT_NE(first["ear-0001.glb"], first["ear-0002.glb"]);
  // --no-fit set the drawn values as params, without fitting builds.
  nlohmann::json j = nlohmann::json::parse(first["ear-0001.json"]);
  EXPECT_EQ(j["fit"]["builds"], 0);
}

TEST(Sample, FittedFinalEarsAreTheSameOnAnyThreadCount) {
  // The default sample: each ear fitted at final quality, through a dozen
  // builds whose joins must not depend on what else the process is doing.
  // Fitted ears once varied (a tie between rounded vertices, resolved in
  // the order CGAL's corefinement happened to leave them); this compares
  // two ears built side by side with the same two built one at a time.
  if (test::kSanitized) GTEST_SKIP() << "fitted final ears take minutes under the sanitizers";
  fs::path base = fs::path(PINNA_BUILD_DIR) / "test-out" / "sample-final";
  fs::remove_all(base);
  std::map<std::string, std::string> first;
  for (const char* threads : {"2", "1"}) {
    fs::path dir = base / threads;
    test::ChildResult r = test::runChild({"sample", "--count", "2", "--seed", "5", "-o", dir.string(), "--model",
                                          std::string(PINNA_SOURCE_DIR) + "/models/ear.ear", "--threads", threads},
                                         {}, 600);
    ASSERT_EQ(r.status, 0) << r.err;
    std::map<std::string, std::string> files = folderBytes(dir);
    ASSERT_EQ(files.size(), 4u);
    nlohmann::json j = nlohmann::json::parse(files["ear-0001.json"]);
    EXPECT_GE(j["fit"]["final_builds"].get<int>(), 1);
    if (first.empty()) first = files;
    for (const auto& [name, bytes] : files) EXPECT_TRUE(bytes == first[name]) << name << ", threads " << threads;
  }
}

TEST(Sample, EachEarIsFittedToItsDrawnMeasures) {
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / "sample-fit";
  fs::remove_all(dir);
  test::ChildResult r = test::runChild({"sample", "--count", "1", "--seed", "11", "-o", dir.string(), "--model",
                                        std::string(PINNA_SOURCE_DIR) + "/models/ear.ear", "--quality", "preview"},
                                       {}, test::kSanitized ? 900 : 120);
  ASSERT_EQ(r.status, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(test::readText((dir / "ear-0001.json").string()));
  EXPECT_GE(j["fit"]["builds"].get<int>(), 2);
  EXPECT_EQ(j["params"].size(), 10u);  // every measure is a param of the default ear
  for (const char* m : kMeasureNames) EXPECT_TRUE(j["measured"][m].is_number()) << m;
  // Unfitted, this ear would measure d5 about 3.5% short and theta1 about 2 degrees off.
  double d5 = j["requested"]["d5"], t1 = j["requested"]["theta1"];
  EXPECT_NEAR(j["measured"]["d5"].get<double>(), d5, 0.03 * d5);
  EXPECT_NEAR(j["measured"]["theta1"].get<double>(), t1, 2.0);
}

TEST(Sample, AnEarWhoseDrawnValuesDoNotBuildSaysHowFarItsFitWentHome) {
  // A plate d5 tall and a post whose height rises twice as fast: they meet
  // only while d5 <= 23 mm, so no drawn pinna height (54 mm and more) builds,
  // nor halfway back to the script's own 20 mm; the script's own value does.
  const std::string src = test::plateAndPost("20 mm", "d5 - 10 mm");
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / "sample-home";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::path script = dir / "plate.ear";
  std::ofstream(script) << src;
  test::ChildResult r = test::runChild(
      {"sample", "--count", "1", "--seed", "3", "-o", (dir / "out").string(), "--model", script.string(), "--quality",
       "preview"},
      {}, test::kSanitized ? 900 : 120);
  ASSERT_EQ(r.status, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(test::readText((dir / "out" / "ear-0001.json").string()));
  EXPECT_GE(j["requested"]["d5"].get<double>(), 54.0);
  EXPECT_EQ(j["fit"]["homeward"].get<double>(), 1.0);
  EXPECT_FALSE(j["fit"]["converged"].get<bool>());
  EXPECT_LE(std::stod(j["params"]["d5"].get<std::string>()), 23.0);
  EXPECT_TRUE(fs::exists(dir / "out" / "ear-0001.glb"));
}

TEST(Sample, AnEarThatFailsIsNamedAndTheOthersAreKept) {
  fs::path dir = fs::path(PINNA_BUILD_DIR) / "test-out" / "sample-fail";
  fs::remove_all(dir);
  std::string model = std::string(PINNA_SOURCE_DIR) + "/models/ear.ear";
  test::ChildResult r = test::runChild({"sample", "--count", "3", "-o", dir.string(), "--model", model, "--quality",
                                        "preview", "--no-fit"},
                                       {"PINNA_FAULT=sample:ear-0002"}, test::kSanitized ? 900 : 120);
  EXPECT_EQ(r.status, 3) << r.err;
  EXPECT_NE(r.err.find("ear-0002: not built"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("wrote 2 of 3 ears"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("failed: ear-0002"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir / "ear-0001.glb"));
  EXPECT_TRUE(fs::exists(dir / "ear-0003.glb"));
  EXPECT_FALSE(fs::exists(dir / "ear-0002.glb"));
  EXPECT_FALSE(fs::exists(dir / "ear-0002.json"));
  // A script that fails for every ear is refused before any is drawn.
  test::ChildResult bad = test::runChild({"sample", "--count", "2", "-o", (dir / "none").string(), "--model",
                                          std::string(PINNA_SOURCE_DIR) + "/tests/bad/unknown_name.ear"});
  EXPECT_EQ(bad.status, 1) << bad.err;
  EXPECT_NE(bad.err.find("unknown name"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace pinna
