// The bad-script corpus: every tests/bad/NAME.ear is paired with NAME.diag,
// the exact brief diagnostics `pinna check --brief` prints for it.
// Regenerate with scripts/regen-diags after a deliberate message change.
#include <algorithm>
#include <filesystem>

#include "test_util.hpp"

namespace pinna {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> corpus() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(PINNA_SOURCE_DIR) / "tests/bad"))
    if (e.path().extension() == ".ear") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

class BadScript : public ::testing::TestWithParam<std::string> {};

TEST_P(BadScript, GivesItsDiagnostic) {
  fs::path dir = fs::path(PINNA_SOURCE_DIR) / "tests/bad";
  std::string expected = test::readText((dir / (GetParam() + ".diag")).string());
  ASSERT_FALSE(expected.empty()) << "missing " << GetParam() << ".diag";
  Diagnostics diags;
  EvalOptions opts;
  evaluateFile((dir / (GetParam() + ".ear")).string(), opts, diags);
  EXPECT_TRUE(diags.hasErrors());
  EXPECT_EQ(diags.formatBrief(), expected);
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadScript, ::testing::ValuesIn(corpus()),
                         [](const auto& param) { return param.param; });

TEST(BadScripts, CorpusIsLargeEnough) { EXPECT_GE(corpus().size(), 30u); }

// Inputs too big to keep as files are made here.
TEST(BadScripts, HundredThousandNestedParentheses) {
  std::string src = "param x = " + std::string(100000, '(') + "1" + std::string(100000, ')') + "\n";
  EXPECT_EQ(test::diagnose(src),
            "1:211: error: expression is nested too deeply (limit 200 levels)\n"
            "  hint: split it into several params\n");
}

TEST(BadScripts, TenThousandDigitNumber) {
  std::string src = "param x = " + std::string(10000, '7') + " mm\n";
  EXPECT_EQ(test::diagnose(src), "1:11: error: number literal is longer than 64 characters\n");
}

}  // namespace
}  // namespace pinna
