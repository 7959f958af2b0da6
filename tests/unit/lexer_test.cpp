#include "test_util.hpp"

namespace pinna {
namespace {

std::vector<Token> lexString(const std::string& s, Diagnostics& d) {
  return lex(std::make_shared<SourceFile>("t.ear", s), d);
}

TEST(Lexer, TokensAndPositions) {
  Diagnostics d;
  auto t = lexString("param w = 2.5e1 mm\n  x(1,2)", d);
  ASSERT_FALSE(d.hasErrors());
  ASSERT_EQ(t.size(), 12u);
  EXPECT_EQ(t[0].kind, Token::Kind::Ident);
  EXPECT_EQ(t[0].text, "param");
  EXPECT_TRUE(t[0].lineStart);
  EXPECT_EQ(t[3].kind, Token::Kind::Number);
  EXPECT_DOUBLE_EQ(t[3].number, 25.0);
  EXPECT_EQ(t[4].text, "mm");
  EXPECT_FALSE(t[4].lineStart);
  EXPECT_EQ(t[5].text, "x");
  EXPECT_TRUE(t[5].lineStart);
  EXPECT_EQ(t[5].range.begin.line, 2u);
  EXPECT_EQ(t[5].range.begin.col, 3u);
  EXPECT_EQ(t[11].kind, Token::Kind::End);
}

TEST(Lexer, CommentsAreSkippedAndCountLines) {
  Diagnostics d;
  auto t = lexString("# one\n/* two\nthree */ a // b\nc", d);
  // '//' is not a comment: it is two slashes.
  ASSERT_FALSE(d.hasErrors());
  ASSERT_GE(t.size(), 4u);
  EXPECT_EQ(t[0].text, "a");
  EXPECT_EQ(t[0].range.begin.line, 3u);
  EXPECT_TRUE(t[0].lineStart);
  EXPECT_EQ(t[1].kind, Token::Kind::Slash);
  EXPECT_EQ(t[4].text, "c");
}

TEST(Lexer, NumberForms) {
  Diagnostics d;
  auto t = lexString(".5 7 3. 1e-3 2e", d);
  ASSERT_FALSE(d.hasErrors());
  EXPECT_DOUBLE_EQ(t[0].number, 0.5);
  EXPECT_DOUBLE_EQ(t[1].number, 7);
  EXPECT_DOUBLE_EQ(t[2].number, 3);
  EXPECT_DOUBLE_EQ(t[3].number, 1e-3);
  EXPECT_DOUBLE_EQ(t[4].number, 2);
  EXPECT_EQ(t[5].text, "e");
}

TEST(Lexer, BadInputBecomesDiagnostics) {
  Diagnostics d;
  lexString("a @ b\n\"open\n/* never closed", d);
  EXPECT_EQ(d.formatBrief(),
            "1:3: error: unexpected character '@'\n"
            "2:1: error: unterminated string\n"
            "  hint: close it with '\"' on the same line\n"
            "3:1: error: unterminated comment\n"
            "  hint: a comment that starts with '/*' must end with '*/'\n");
}

TEST(Lexer, HugeNumbersAreRejected) {
  Diagnostics d;
  lexString("1e999 " + std::string(100, '9'), d);
  ASSERT_EQ(d.all().size(), 2u);
  EXPECT_EQ(d.all()[0].message, "number 1e999 is out of range");
  EXPECT_EQ(d.all()[1].message, "number literal is longer than 64 characters");
}

TEST(Lexer, StringEscapes) {
  Diagnostics d;
  auto t = lexString(R"("a\"b\\c")", d);
  ASSERT_FALSE(d.hasErrors());
  EXPECT_EQ(t[0].text, "a\"b\\c");
}

}  // namespace
}  // namespace pinna
