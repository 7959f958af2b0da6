#include "test_util.hpp"

namespace pinna {
namespace {

Program parseString(const std::string& s, Diagnostics& d) {
  return parse(std::make_shared<SourceFile>("t.ear", s), d);
}

TEST(Parser, EveryStatementKind) {
  Diagnostics d;
  Program p = parseString(R"(import "x.ear"
param a = 1 mm
path q { start (0,0,0) line (1,0,0) }
path r = translate(q, (1, 0, 0))
section s { start (1,0) anchor t line (0,1) line (1,0) }
section s2 = scale(s, 2)
part k = sweep q { key 0 s key 1 s }
rule f(x, y) = x + y
landmark m = (0, 0, 0)
export k
)",
                          d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  ASSERT_EQ(p.decls.size(), 10u);
  using K = Decl::Kind;
  std::vector<K> kinds = {K::Import, K::Param, K::Path, K::Path, K::Section,
                          K::Section, K::Part, K::Rule, K::Landmark, K::Export};
  for (size_t i = 0; i < kinds.size(); ++i) EXPECT_EQ(p.decls[i].kind, kinds[i]) << i;
  EXPECT_EQ(p.decls[0].importPath, "x.ear");
  EXPECT_EQ(p.decls[7].params, (std::vector<std::string>{"x", "y"}));
  const CurveBody& sec = *p.decls[4].value->curve;
  EXPECT_TRUE(sec.isSection);
  ASSERT_EQ(sec.cmds.size(), 4u);
  EXPECT_EQ(sec.cmds[1].kind, CurveCmd::Kind::Anchor);
  EXPECT_EQ(sec.cmds[1].name, "t");
}

TEST(Parser, Precedence) {
  Diagnostics d;
  auto e = parseExpression(std::make_shared<SourceFile>("e", "1 + 2 * -3 ^ 2 - 4"), d);
  ASSERT_FALSE(d.hasErrors());
  // ((1 + (2 * -(3 ^ 2))) - 4)
  ASSERT_EQ(e->kind, Expr::Kind::Binary);
  EXPECT_EQ(e->op, '-');
  const Expr& plus = *e->args[0];
  EXPECT_EQ(plus.op, '+');
  const Expr& times = *plus.args[1];
  EXPECT_EQ(times.op, '*');
  const Expr& neg = *times.args[1];
  EXPECT_EQ(neg.kind, Expr::Kind::Unary);
  EXPECT_EQ(neg.args[0]->op, '^');
}

TEST(Parser, PowerIsRightAssociative) {
  Diagnostics d;
  auto e = parseExpression(std::make_shared<SourceFile>("e", "2 ^ 3 ^ 2"), d);
  ASSERT_FALSE(d.hasErrors());
  EXPECT_EQ(e->op, '^');
  EXPECT_EQ(e->args[0]->kind, Expr::Kind::Number);
  EXPECT_EQ(e->args[1]->op, '^');
}

TEST(Parser, SweepBody) {
  Diagnostics d;
  Program p = parseString(R"(part k = sweep q {
  samples 32
  between 4
  interpolate linear
  frame frenet
  up (0, 0, 1)
  cap start flat
  cap end none
  key 0 s scale (1, 2) twist 5 deg offset (1, 0)
  key 1 s
})",
                          d);
  ASSERT_FALSE(d.hasErrors()) << d.formatBrief();
  const SweepBody& b = *p.decls[0].value->sweep;
  ASSERT_EQ(b.items.size(), 9u);
  EXPECT_EQ(b.items[5].capEnd, SweepItem::CapEnd::Start);
  EXPECT_EQ(b.items[6].word, "none");
  EXPECT_TRUE(b.items[7].scale && b.items[7].twist && b.items[7].offset);
  EXPECT_FALSE(b.items[8].scale);
}

TEST(Parser, NamedArguments) {
  Diagnostics d;
  auto e = parseExpression(std::make_shared<SourceFile>("e", "blend(a, b, radius: 2 mm)"), d);
  ASSERT_FALSE(d.hasErrors());
  ASSERT_EQ(e->kind, Expr::Kind::Call);
  EXPECT_EQ(e->argNames, (std::vector<std::string>{"", "", "radius"}));
}

TEST(Parser, RecoversAndReportsEveryError) {
  Diagnostics d;
  parseString(R"(param a = 1 +
param b = (2, 3
part c = sweep p { key 0 s
  sampels 3
}
param ok = 4
prm d = 5
)",
              d);
  EXPECT_EQ(d.formatBrief(),
            "2:1: error: expected a value, found 'param'\n"
            "3:1: error: expected ')' or ',', found 'part'\n"
            "  hint: the '(' at 2:11 is not closed\n"
            "4:3: error: expected a sweep setting or key, found 'sampels'\n"
            "  hint: did you mean 'samples'?\n"
            "7:1: error: expected a statement, found 'prm'\n"
            "  hint: did you mean 'param'?\n");
}

TEST(Parser, DeepNestingDoesNotOverflow) {
  Diagnostics d;
  std::string deep = "param x = " + std::string(100000, '(') + "1" + std::string(100000, ')');
  parseString(deep, d);
  ASSERT_EQ(d.errorCount(), 1u);
  EXPECT_EQ(d.all()[0].message, "expression is nested too deeply (limit 200 levels)");
  Diagnostics d2;
  parseString("param x = " + std::string(100000, '-') + "1", d2);
  EXPECT_EQ(d2.errorCount(), 1u);
}

TEST(Parser, ErrorCapStopsEarly) {
  Diagnostics d;
  std::string junk;
  for (int i = 0; i < 1000; ++i) junk += "@ x\n";
  parseString(junk, d);
  EXPECT_EQ(d.all().size(), 50u);
  EXPECT_TRUE(d.full());
}

}  // namespace
}  // namespace pinna
