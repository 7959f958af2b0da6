// Every ```ear block of grammar/README.md must evaluate without error or
// warning, and every ```ear-error block must fail, so the reference cannot
// drift from the language.
#include "test_util.hpp"

namespace pinna {
namespace {

struct Block {
  std::string lang, text;
  int line = 0;
};

std::vector<Block> blocks(const std::string& md) {
  std::vector<Block> out;
  std::istringstream in(md);
  std::string line;
  int n = 0;
  Block* cur = nullptr;
  while (std::getline(in, line)) {
    ++n;
    if (!cur && line.rfind("```ear", 0) == 0) {
      out.push_back({line.substr(3), "", n + 1});
      cur = &out.back();
    } else if (cur && line == "```") {
      cur = nullptr;
    } else if (cur) {
      cur->text += line + "\n";
    }
  }
  return out;
}

TEST(Docs, ReferenceExamplesEvaluate) {
  std::string md = test::readText(std::string(PINNA_SOURCE_DIR) + "/grammar/README.md");
  std::vector<Block> bs = blocks(md);
  ASSERT_GE(bs.size(), 10u);
  std::map<std::string, std::string> files;
  int good = 0, bad = 0;
  for (const Block& b : bs) {
    const std::string tag = "# file: ";
    if (b.text.rfind(tag, 0) == 0) {
      std::string name = b.text.substr(tag.size(), b.text.find('\n') - tag.size());
      files[name] = b.text;
    }
    Diagnostics d;
    test::evalString(b.text, d, files);
    if (b.lang == "ear") {
      EXPECT_EQ(d.formatBrief(), "") << "grammar/README.md block at line " << b.line;
      ++good;
    } else {
      EXPECT_TRUE(d.hasErrors()) << "grammar/README.md error block at line " << b.line;
      ++bad;
    }
  }
  EXPECT_GE(good, 10);
  EXPECT_GE(bad, 1);
}

}  // namespace
}  // namespace pinna
