// Replays, through the fuzz target's own code, every input the fuzzer found
// (tests/fuzz/regressions/) and every seed it starts from, so a fixed crash
// stays fixed in every build, sanitized or not.
#include <filesystem>

#include "../fuzz/frontend_input.hpp"
#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

TEST(Fuzz, EveryKeptFindingAndSeedRunsCleanly) {
  int inputs = 0;
  for (const char* dir : {"tests/fuzz/regressions", "tests/bad", "models"}) {
    for (const auto& e : fs::recursive_directory_iterator(fs::path(PINNA_SOURCE_DIR) / dir)) {
      if (!e.is_regular_file()) continue;
      SCOPED_TRACE(e.path().string());
      std::string bytes = test::readText(e.path().string());
      fuzz::runFrontEnd(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
      ++inputs;
    }
  }
  EXPECT_GE(inputs, 40);
}

}  // namespace
}  // namespace pinna
