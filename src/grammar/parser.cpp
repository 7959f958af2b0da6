// Recursive-descent parser. Each parse function is named after the rule of
// grammar/ear.ebnf that it implements.
#include <set>
#include <string>

#include "pinna/grammar.hpp"

namespace pinna {
namespace {

using TK = Token::Kind;

const std::set<std::string>& topKeywords() {
  static const std::set<std::string> k = {"import", "param", "path",     "section",
                                          "part",   "rule",  "landmark", "export"};
  return k;
}
const std::set<std::string>& curveKeywords() {
  static const std::set<std::string> k = {"start",     "curve",  "smooth", "line",  "anchor",
                                          "translate", "rotate", "scale",  "mirror"};
  return k;
}
const std::set<std::string>& sweepKeywords() {
  static const std::set<std::string> k = {"key", "samples", "between", "interpolate",
                                          "frame", "up", "cap"};
  return k;
}

const char* tokenName(const Token& t) {
  switch (t.kind) {
    case TK::Ident: return "name";
    case TK::Number: return "number";
    case TK::String: return "string";
    case TK::LParen: return "'('";
    case TK::RParen: return "')'";
    case TK::LBrace: return "'{'";
    case TK::RBrace: return "'}'";
    case TK::Comma: return "','";
    case TK::Colon: return "':'";
    case TK::Equals: return "'='";
    case TK::Plus: return "'+'";
    case TK::Minus: return "'-'";
    case TK::Star: return "'*'";
    case TK::Slash: return "'/'";
    case TK::Caret: return "'^'";
    case TK::End: return "end of file";
  }
  return "token";
}

std::string describe(const Token& t) {
  if (t.kind == TK::Ident) return "'" + t.text + "'";
  return tokenName(t);
}

SourceRange join(const SourceRange& a, const SourceRange& b) {
  SourceRange r = a;
  r.end = b.end;
  return r;
}

class Parser {
 public:
  Parser(std::vector<Token> toks, Diagnostics& diags) : t_(std::move(toks)), diags_(diags) {}

  // file = { statement } ;
  Program parseFile(const std::shared_ptr<const SourceFile>& file) {
    Program p;
    p.file = file;
    while (!at(TK::End) && !diags_.full()) {
      panic_ = false;
      size_t before = i_;
      Decl d;
      if (parseStatement(d)) p.decls.push_back(std::move(d));
      if (panic_ || i_ == before) syncTop(i_ == before);
    }
    return p;
  }

  ExprPtr parseWholeExpression() {
    ExprPtr e = parseExpr();
    if (!at(TK::End)) error(cur().range, "unexpected " + describe(cur()) + " after the value");
    return e;
  }

 private:
  // --- token helpers -------------------------------------------------------
  const Token& cur() const { return t_[i_]; }
  const Token& peek(size_t n = 1) const { return t_[std::min(i_ + n, t_.size() - 1)]; }
  bool at(TK k) const { return cur().kind == k; }
  bool atWord(const char* w) const { return at(TK::Ident) && cur().text == w; }
  const Token& advance() {
    const Token& t = t_[i_];
    if (i_ + 1 < t_.size()) ++i_;
    return t;
  }
  SourceRange prevRange() const { return t_[i_ > 0 ? i_ - 1 : 0].range; }

  void error(const SourceRange& r, std::string msg, std::string hint = {}) {
    if (panic_) return;
    diags_.error(r, std::move(msg), std::move(hint));
    panic_ = true;
  }

  bool expect(TK k, const char* what) {
    if (at(k)) {
      advance();
      return true;
    }
    error(cur().range, std::string("expected ") + what + ", found " + describe(cur()));
    return false;
  }

  bool expectIdent(std::string& name, SourceRange& r, const char* what) {
    if (!at(TK::Ident)) {
      error(cur().range, std::string("expected ") + what + ", found " + describe(cur()));
      return false;
    }
    name = cur().text;
    r = cur().range;
    advance();
    return true;
  }

  // A line that starts like a statement: a keyword, or a misspelt one
  // followed by a name and '=' or '{' (`prm width = 3`).
  bool atStatementStart() const {
    if (!cur().lineStart || !at(TK::Ident)) return false;
    if (topKeywords().count(cur().text)) return true;
    return peek().kind == TK::Ident && (peek(2).kind == TK::Equals || peek(2).kind == TK::LBrace);
  }

  // Skips to the next line that starts a statement. `force` skips at least
  // one token, for a statement that consumed none.
  void syncTop(bool force) {
    int depth = 0;
    if (force && !at(TK::End)) advance();
    while (!at(TK::End)) {
      if (depth == 0 && atStatementStart()) return;
      if (at(TK::LBrace)) ++depth;
      if (at(TK::RBrace)) {
        if (depth > 0) --depth;
        advance();
        continue;
      }
      advance();
    }
  }

  // Inside a body: skips to the next line that starts one of `keywords`, or to
  // the body's closing brace.
  void syncBody(const std::set<std::string>& keywords) {
    int depth = 0;
    while (!at(TK::End)) {
      if (at(TK::LBrace)) ++depth;
      if (at(TK::RBrace)) {
        if (depth == 0) return;
        --depth;
      }
      if (depth == 0 && cur().lineStart && at(TK::Ident) &&
          (keywords.count(cur().text) || topKeywords().count(cur().text)))
        return;
      advance();
    }
  }

  // --- statements ----------------------------------------------------------
  // statement = import | param | path_decl | section_decl | part | rule | landmark | export ;
  bool parseStatement(Decl& d) {
    const Token& kw = cur();
    if (!at(TK::Ident) || !topKeywords().count(kw.text)) {
      std::string hint;
      if (at(TK::Ident)) {
        std::string near = closestName(kw.text, {topKeywords().begin(), topKeywords().end()});
        if (!near.empty()) hint = "did you mean '" + near + "'?";
      }
      if (hint.empty())
        hint = "a statement starts with import, param, path, section, part, rule, landmark or export";
      error(kw.range, "expected a statement, found " + describe(kw), hint);
      return false;
    }
    std::string word = kw.text;
    SourceRange start = kw.range;
    advance();
    bool ok = false;
    if (word == "import") ok = parseImport(d);
    else if (word == "param") ok = parseNamedValue(d, Decl::Kind::Param);
    else if (word == "path") ok = parseCurveDecl(d, false);
    else if (word == "section") ok = parseCurveDecl(d, true);
    else if (word == "part") ok = parseNamedValue(d, Decl::Kind::Part);
    else if (word == "rule") ok = parseRule(d);
    else if (word == "landmark") ok = parseNamedValue(d, Decl::Kind::Landmark);
    else if (word == "export") {
      d.kind = Decl::Kind::Export;
      d.value = parseExpr();
      ok = !panic_;
    }
    d.range = join(start, prevRange());
    return ok && !panic_;
  }

  // import = "import" STRING [ "(" IDENT ":" expr { "," IDENT ":" expr } ")" ] ;
  // The settings are kept as a call named "import" whose arguments are all named.
  bool parseImport(Decl& d) {
    d.kind = Decl::Kind::Import;
    if (!at(TK::String)) {
      error(cur().range, "expected a file name in quotes after 'import', found " + describe(cur()));
      return false;
    }
    d.importPath = cur().text;
    d.nameRange = cur().range;
    advance();
    if (!at(TK::LParen)) return true;
    SourceRange open = cur().range;
    d.value = parseCall("import", open);
    if (panic_) return false;
    for (size_t i = 0; i < d.value->args.size(); ++i) {
      if (d.value->argNames[i].empty()) {
        error(d.value->argRanges[i], "an import setting needs the name of a param",
              "write NAME: VALUE, e.g. (d5: 70 mm)");
        return false;
      }
    }
    return true;
  }

  bool checkDeclName(const std::string& name, const SourceRange& r) {
    static const std::set<std::string> reserved = {"mm", "cm", "deg", "rad", "sweep"};
    if (reserved.count(name) || topKeywords().count(name)) {
      error(r, "'" + name + "' is a reserved word and cannot be declared");
      return false;
    }
    return true;
  }

  // param = "param" IDENT "=" expr ;  part = "part" IDENT "=" expr ;  landmark = ...
  bool parseNamedValue(Decl& d, Decl::Kind kind) {
    d.kind = kind;
    if (!expectIdent(d.name, d.nameRange, "a name")) return false;
    if (!checkDeclName(d.name, d.nameRange)) return false;
    if (!expect(TK::Equals, "'='")) return false;
    d.value = parseExpr();
    return true;
  }

  // path_decl = "path" IDENT ( curve_body | "=" expr ) ;  (section_decl alike)
  bool parseCurveDecl(Decl& d, bool section) {
    d.kind = section ? Decl::Kind::Section : Decl::Kind::Path;
    if (!expectIdent(d.name, d.nameRange, section ? "a section name" : "a path name")) return false;
    if (!checkDeclName(d.name, d.nameRange)) return false;
    if (at(TK::Equals)) {
      advance();
      d.value = parseExpr();
      return true;
    }
    if (!at(TK::LBrace)) {
      error(cur().range, "expected '{' or '=' after the " + std::string(section ? "section" : "path") +
                             " name, found " + describe(cur()));
      return false;
    }
    d.value = parseCurveLiteral(section, d.nameRange);
    return true;
  }

  // rule = "rule" IDENT "(" [ IDENT { "," IDENT } ] ")" "=" expr ;
  bool parseRule(Decl& d) {
    d.kind = Decl::Kind::Rule;
    if (!expectIdent(d.name, d.nameRange, "a rule name")) return false;
    if (!checkDeclName(d.name, d.nameRange)) return false;
    if (!expect(TK::LParen, "'(' after the rule name")) return false;
    if (!at(TK::RParen)) {
      while (true) {
        std::string p;
        SourceRange r;
        if (!expectIdent(p, r, "a parameter name")) return false;
        for (const std::string& q : d.params)
          if (q == p) error(r, "parameter '" + p + "' appears twice");
        d.params.push_back(p);
        d.paramRanges.push_back(r);
        if (at(TK::Comma)) {
          advance();
          continue;
        }
        break;
      }
    }
    if (!expect(TK::RParen, "')' or ','")) return false;
    if (!expect(TK::Equals, "'=' before the rule body")) return false;
    d.value = parseExpr();
    return true;
  }

  // "{" { item } "}": one item per statement, recovering at the next line that
  // starts one of `keywords`; a statement keyword at a line start ends an
  // unclosed body so the error names its '{'.
  template <typename Item>
  void parseBody(const std::set<std::string>& keywords, const char* closeHint, Item item) {
    SourceRange open = cur().range;
    if (!expect(TK::LBrace, "'{'")) return;
    while (!at(TK::RBrace) && !at(TK::End) && !diags_.full()) {
      panic_ = false;
      size_t before = i_;
      if (cur().lineStart && at(TK::Ident) && topKeywords().count(cur().text) && !keywords.count(cur().text))
        break;
      item();
      if (panic_ || i_ == before) {
        if (i_ == before) advance();
        syncBody(keywords);
      }
    }
    panic_ = false;
    if (!at(TK::RBrace)) {
      diags_.error(open, "this '{' is never closed", closeHint);
      panic_ = true;
    } else {
      advance();
    }
  }

  // At an item of a body: true if the current word is one of `keywords`, else
  // reports `expected` with a did-you-mean or the list of `what` the body holds.
  bool expectItem(const std::set<std::string>& keywords, const std::string& expected, const char* holds) {
    if (at(TK::Ident) && keywords.count(cur().text)) return true;
    std::string hint = holds;
    if (at(TK::Ident)) {
      std::string near = closestName(cur().text, {keywords.begin(), keywords.end()});
      if (!near.empty()) hint = "did you mean '" + near + "'?";
    }
    error(cur().range, "expected " + expected + ", found " + describe(cur()), hint);
    return false;
  }

  // curve_body = "{" { curve_cmd } "}" ;
  ExprPtr parseCurveLiteral(bool section, const SourceRange& startRange) {
    auto e = std::make_unique<Expr>();
    e->kind = Expr::Kind::Curve;
    e->curve = std::make_unique<CurveBody>();
    e->curve->isSection = section;
    CurveBody& body = *e->curve;
    parseBody(curveKeywords(), "add '}' at the end of the body", [&] { parseCurveCmd(body); });
    e->range = join(startRange, prevRange());
    e->curve->range = e->range;
    return e;
  }

  // curve_cmd = "start" expr | "curve" expr "," expr "," expr | "smooth" expr "," expr
  //           | "line" expr | "anchor" IDENT | transform ;
  void parseCurveCmd(CurveBody& body) {
    if (!expectItem(curveKeywords(), "a curve command",
                    "a body holds start, curve, smooth, line, anchor, translate, rotate, scale and mirror"))
      return;
    CurveCmd c;
    std::string w = cur().text;
    SourceRange start = cur().range;
    advance();
    auto points = [&](int n) {
      for (int k = 0; k < n && !panic_; ++k) {
        if (k > 0 && !expect(TK::Comma, "',' between points")) return;
        c.args.push_back(parseExpr());
      }
    };
    if (w == "start") c.kind = CurveCmd::Kind::Start, points(1);
    else if (w == "curve") c.kind = CurveCmd::Kind::Curve, points(3);
    else if (w == "smooth") c.kind = CurveCmd::Kind::Smooth, points(2);
    else if (w == "line") c.kind = CurveCmd::Kind::Line, points(1);
    else if (w == "translate") c.kind = CurveCmd::Kind::Translate, points(1);
    else if (w == "scale") c.kind = CurveCmd::Kind::Scale, points(1);
    else if (w == "mirror") c.kind = CurveCmd::Kind::Mirror, points(1);
    else if (w == "rotate") {
      c.kind = CurveCmd::Kind::Rotate;
      c.args.push_back(parseExpr());
      if (!panic_ && atWord("about")) {
        advance();
        c.args.push_back(parseExpr());
      }
    } else if (w == "anchor") {
      c.kind = CurveCmd::Kind::Anchor;
      SourceRange r;
      expectIdent(c.name, r, "an anchor name");
    }
    c.range = join(start, prevRange());
    if (!panic_) body.cmds.push_back(std::move(c));
  }

  // sweep = "sweep" expr "{" { sweep_item } "}" ;
  ExprPtr parseSweep(const SourceRange& kwRange) {
    auto e = std::make_unique<Expr>();
    e->kind = Expr::Kind::Sweep;
    e->sweep = std::make_unique<SweepBody>();
    e->sweep->path = parseExpr();
    if (panic_) return e;
    if (!at(TK::LBrace)) {
      error(cur().range, "expected '{' to open the sweep body, found " + describe(cur()));
      return e;
    }
    SweepBody& body = *e->sweep;
    parseBody(sweepKeywords(), "add '}' at the end of the sweep body", [&] { parseSweepItem(body); });
    e->range = join(kwRange, prevRange());
    return e;
  }

  // sweep_item = key | "samples" expr | "between" expr | "interpolate" IDENT
  //            | "frame" IDENT | "up" expr | "cap" [ "start" | "end" ] IDENT ;
  void parseSweepItem(SweepBody& body) {
    if (!expectItem(sweepKeywords(), "a sweep setting or key",
                    "a sweep holds key, samples, between, interpolate, frame, up and cap"))
      return;
    SweepItem it;
    std::string w = cur().text;
    SourceRange start = cur().range;
    advance();
    auto word = [&](const char* what) {
      SourceRange r;
      if (expectIdent(it.word, r, what)) it.wordRange = r;
    };
    if (w == "key") {
      // key = "key" expr expr { ("scale" | "twist" | "offset") expr } ;
      it.kind = SweepItem::Kind::Key;
      it.value = parseExpr();
      if (!panic_) it.section = parseExpr();
      while (!panic_ && at(TK::Ident) && !cur().lineStart) {
        const std::string& m = cur().text;
        ExprPtr* slot = m == "scale" ? &it.scale : m == "twist" ? &it.twist
                        : m == "offset" ? &it.offset : nullptr;
        if (!slot && sweepKeywords().count(m)) break;  // the next item, on the same line
        if (!slot) {
          error(cur().range, "unknown key modifier '" + m + "'",
                "a key takes scale, twist and offset");
          break;
        }
        if (*slot) {
          error(cur().range, "'" + m + "' is given twice for this key");
          break;
        }
        advance();
        *slot = parseExpr();
      }
    } else if (w == "samples") {
      it.kind = SweepItem::Kind::Samples;
      it.value = parseExpr();
    } else if (w == "between") {
      it.kind = SweepItem::Kind::Between;
      it.value = parseExpr();
    } else if (w == "up") {
      it.kind = SweepItem::Kind::Up;
      it.value = parseExpr();
    } else if (w == "interpolate") {
      it.kind = SweepItem::Kind::Interpolate;
      word("'linear' or 'marriott'");
    } else if (w == "frame") {
      it.kind = SweepItem::Kind::Frame;
      word("'rmf' or 'frenet'");
    } else if (w == "cap") {
      it.kind = SweepItem::Kind::Cap;
      if (atWord("start") || atWord("end")) {
        it.capEnd = cur().text == "start" ? SweepItem::CapEnd::Start : SweepItem::CapEnd::End;
        advance();
      }
      word("'flat', 'round' or 'none'");
      // `cap round R`: an optional rim radius on the same line.
      if (!panic_ && it.word == "round" && !cur().lineStart &&
          (at(TK::Number) || at(TK::LParen) || at(TK::Minus) || (at(TK::Ident) && !sweepKeywords().count(cur().text))))
        it.capRadius = parseExpr();
    }
    it.range = join(start, prevRange());
    if (!panic_) body.items.push_back(std::move(it));
  }

  // --- expressions ---------------------------------------------------------
  struct DepthGuard {
    Parser& p;
    bool ok;
    explicit DepthGuard(Parser& p) : p(p), ok(++p.depth_ <= kMaxExprDepth) {
      if (!ok)
        p.error(p.cur().range, "expression is nested too deeply (limit " +
                                   std::to_string(kMaxExprDepth) + " levels)",
                "split it into several params");
    }
    ~DepthGuard() { --p.depth_; }
  };

  ExprPtr errorExpr() {
    auto e = std::make_unique<Expr>();
    e->kind = Expr::Kind::Error;
    e->range = cur().range;
    return e;
  }

  static ExprPtr binary(char op, ExprPtr a, ExprPtr b) {
    auto e = std::make_unique<Expr>();
    e->kind = Expr::Kind::Binary;
    e->op = op;
    e->range = join(a->range, b->range);
    e->args.push_back(std::move(a));
    e->args.push_back(std::move(b));
    return e;
  }

  // expr = term { ( "+" | "-" ) term } ;
  ExprPtr parseExpr() {
    DepthGuard g(*this);
    if (!g.ok) return errorExpr();
    ExprPtr e = parseTerm();
    while (!panic_ && (at(TK::Plus) || at(TK::Minus))) {
      char op = at(TK::Plus) ? '+' : '-';
      advance();
      e = binary(op, std::move(e), parseTerm());
    }
    return e;
  }

  // term = unary { ( "*" | "/" ) unary } ;
  ExprPtr parseTerm() {
    ExprPtr e = parseUnary();
    while (!panic_ && (at(TK::Star) || at(TK::Slash))) {
      char op = at(TK::Star) ? '*' : '/';
      advance();
      e = binary(op, std::move(e), parseUnary());
    }
    return e;
  }

  // unary = "-" unary | power ;
  ExprPtr parseUnary() {
    if (at(TK::Minus)) {
      DepthGuard g(*this);
      if (!g.ok) return errorExpr();
      SourceRange r = cur().range;
      advance();
      auto e = std::make_unique<Expr>();
      e->kind = Expr::Kind::Unary;
      e->op = '-';
      ExprPtr x = parseUnary();
      e->range = join(r, x->range);
      e->args.push_back(std::move(x));
      return e;
    }
    return parsePower();
  }

  // power = primary [ "^" unary ] ;
  ExprPtr parsePower() {
    ExprPtr e = parsePrimary();
    if (!panic_ && at(TK::Caret)) {
      advance();
      e = binary('^', std::move(e), parseUnary());
    }
    return e;
  }

  // primary = NUMBER [ UNIT ] | IDENT [ call ] | "(" expr { "," expr } ")"
  //         | "sweep" sweep | "path" curve_body | "section" curve_body ;
  ExprPtr parsePrimary() {
    const Token& t = cur();
    if (at(TK::Number)) {
      auto e = std::make_unique<Expr>();
      e->kind = Expr::Kind::Number;
      e->number = t.number;
      e->range = t.range;
      advance();
      if (at(TK::Ident)) {
        const std::string& u = cur().text;
        Unit unit = u == "mm" ? Unit::Mm : u == "cm" ? Unit::Cm : u == "deg" ? Unit::Deg
                    : u == "rad" ? Unit::Rad : Unit::None;
        if (unit != Unit::None) {
          e->unit = unit;
          e->range = join(e->range, cur().range);
          advance();
        }
      }
      return e;
    }
    if (at(TK::Ident)) {
      std::string name = t.text;
      SourceRange r = t.range;
      if (name == "sweep" && peek().kind != TK::LParen) {
        advance();
        return parseSweep(r);
      }
      if ((name == "path" || name == "section") && peek().kind == TK::LBrace) {
        advance();
        return parseCurveLiteral(name == "section", r);
      }
      if (topKeywords().count(name)) {
        error(t.range, "expected a value, found '" + name + "'");
        return errorExpr();
      }
      advance();
      if (at(TK::LParen)) return parseCall(name, r);
      auto e = std::make_unique<Expr>();
      e->kind = Expr::Kind::Ident;
      e->name = name;
      e->range = r;
      return e;
    }
    if (at(TK::LParen)) {
      SourceRange open = t.range;
      advance();
      std::vector<ExprPtr> items;
      items.push_back(parseExpr());
      while (!panic_ && at(TK::Comma)) {
        advance();
        items.push_back(parseExpr());
      }
      if (panic_) return errorExpr();
      if (!at(TK::RParen)) {
        error(cur().range, "expected ')' or ',', found " + describe(cur()),
              "the '(' at " + std::to_string(open.begin.line) + ":" +
                  std::to_string(open.begin.col) + " is not closed");
        return errorExpr();
      }
      advance();
      SourceRange whole = join(open, prevRange());
      if (items.size() == 1) return std::move(items[0]);  // parentheses only group
      if (items.size() > 3) {
        error(whole, "a vector has 2 or 3 components, this one has " + std::to_string(items.size()));
        return errorExpr();
      }
      auto e = std::make_unique<Expr>();
      e->kind = Expr::Kind::Vector;
      e->range = whole;
      e->args = std::move(items);
      return e;
    }
    error(t.range, "expected a value, found " + describe(t));
    return errorExpr();
  }

  // call = IDENT "(" [ arg { "," arg } ] ")" ;  arg = [ IDENT ":" ] expr ;
  ExprPtr parseCall(const std::string& name, const SourceRange& r) {
    auto e = std::make_unique<Expr>();
    e->kind = Expr::Kind::Call;
    e->name = name;
    advance();  // '('
    if (!at(TK::RParen)) {
      while (true) {
        std::string argName;
        SourceRange argStart = cur().range;
        if (at(TK::Ident) && peek().kind == TK::Colon) {
          argName = cur().text;
          advance();
          advance();
        }
        ExprPtr a = parseExpr();
        if (panic_) return errorExpr();
        e->argRanges.push_back(join(argStart, a->range));
        e->argNames.push_back(argName);
        e->args.push_back(std::move(a));
        if (at(TK::Comma)) {
          advance();
          continue;
        }
        break;
      }
    }
    if (!at(TK::RParen)) {
      error(cur().range, "expected ')' or ',' in the call to '" + name + "', found " + describe(cur()));
      return errorExpr();
    }
    advance();
    e->range = join(r, prevRange());
    return e;
  }

  std::vector<Token> t_;
  size_t i_ = 0;
  Diagnostics& diags_;
  bool panic_ = false;
  int depth_ = 0;
};

}  // namespace

Program parse(const std::shared_ptr<const SourceFile>& file, Diagnostics& diags) {
  if (file->text().size() > kMaxSourceBytes) {
    SourceRange r;
    r.file = file;
    r.begin = {1, 1};
    r.end = {1, 2};
    diags.error(r, "file is larger than " + std::to_string(kMaxSourceBytes >> 20) + " MiB");
    Program p;
    p.file = file;
    return p;
  }
  Parser parser(lex(file, diags), diags);
  return parser.parseFile(file);
}

ExprPtr parseExpression(const std::shared_ptr<const SourceFile>& file, Diagnostics& diags) {
  Parser parser(lex(file, diags), diags);
  return parser.parseWholeExpression();
}

}  // namespace pinna
