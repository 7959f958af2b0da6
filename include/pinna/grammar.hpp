// pinna — lexer and parser for `.ear` scripts (grammar/ear.ebnf).
//
// Consumes source text; produces a Program (ast.hpp). Never throws on bad
// input: every problem becomes a diagnostic, the parser recovers at the next
// statement and goes on, so one run reports every syntax error (up to the
// Diagnostics cap). Cost is linear in the input size.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pinna/ast.hpp"
#include "pinna/diagnostics.hpp"

namespace pinna {

/// Limits that keep hostile input from exhausting stack or memory.
constexpr int kMaxExprDepth = 200;          // nesting of parentheses and operators
constexpr size_t kMaxNumberLength = 64;     // characters in one number literal
constexpr size_t kMaxIdentifierLength = 128;
constexpr size_t kMaxSourceBytes = 16u << 20;  // 16 MiB per file

struct Token {
  enum class Kind {
    Ident, Number, String, LParen, RParen, LBrace, RBrace, Comma, Colon, Equals,
    Plus, Minus, Star, Slash, Caret, End
  };
  Kind kind = Kind::End;
  SourceRange range;
  std::string text;    // identifier, or string contents
  double number = 0;
  bool lineStart = false;  // first token on its line
};

/// Splits a file into tokens; bad characters and literals become diagnostics.
std::vector<Token> lex(const std::shared_ptr<const SourceFile>& file, Diagnostics& diags);

/// Parses a whole file.
Program parse(const std::shared_ptr<const SourceFile>& file, Diagnostics& diags);

/// Parses one expression that must fill the whole file (used for `-D name=value`).
ExprPtr parseExpression(const std::shared_ptr<const SourceFile>& file, Diagnostics& diags);

}  // namespace pinna
