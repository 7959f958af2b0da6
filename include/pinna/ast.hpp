// pinna — the syntax tree of a `.ear` script.
//
// Produced by parse() (grammar.hpp), consumed by evaluate() (eval.hpp). Nodes
// are immutable once built, carry the SourceRange they came from, and are
// owned by unique_ptr. Parser limits (kMaxExprDepth) bound their depth, so the
// default recursive destruction is safe.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pinna/diagnostics.hpp"

namespace pinna {

enum class Unit { None, Mm, Cm, Deg, Rad };

struct Expr;
using ExprPtr = std::unique_ptr<Expr>;

/// One statement of a `path { ... }` or `section { ... }` body.
struct CurveCmd {
  enum class Kind { Start, Curve, Smooth, Line, Anchor, Translate, Rotate, Scale, Mirror };
  Kind kind = Kind::Start;
  SourceRange range;          // the whole statement
  std::vector<ExprPtr> args;  // points, or transform operands (rotate: angle, axis)
  std::string name;           // anchor name
};

struct CurveBody {
  bool isSection = false;
  SourceRange range;
  std::vector<CurveCmd> cmds;
};

/// One statement of a `sweep PATH { ... }` body.
struct SweepItem {
  enum class Kind { Key, Samples, Between, Interpolate, Frame, Up, Cap };
  enum class CapEnd { Both, Start, End };
  Kind kind = Kind::Key;
  SourceRange range;
  ExprPtr value;    // key position; samples/between count; up vector
  ExprPtr section;  // key section
  ExprPtr scale, twist, offset;  // key modifiers (may be null)
  std::string word;              // interpolate / frame / cap method
  SourceRange wordRange;
  ExprPtr capRadius;             // `cap round R`: the rim radius (may be null)
  CapEnd capEnd = CapEnd::Both;
};

struct SweepBody {
  ExprPtr path;
  std::vector<SweepItem> items;
};

struct Expr {
  enum class Kind { Number, Ident, Vector, Unary, Binary, Call, Sweep, Curve, Error };
  Kind kind = Kind::Error;
  SourceRange range;
  double number = 0;  // Number: the literal as written
  Unit unit = Unit::None;
  std::string name;   // Ident; Call: callee
  char op = 0;        // Unary '-'; Binary + - * / ^
  std::vector<ExprPtr> args;            // Vector components, operands, call arguments
  std::vector<std::string> argNames;    // Call: "" for positional arguments
  std::vector<SourceRange> argRanges;   // Call: range of each argument (name included)
  std::unique_ptr<CurveBody> curve;     // Curve: an inline path or section
  std::unique_ptr<SweepBody> sweep;     // Sweep
};

struct Decl {
  enum class Kind { Import, Param, Path, Section, Part, Rule, Landmark, Export };
  Kind kind = Kind::Param;
  SourceRange range;      // keyword to end of statement
  std::string name;       // declared name (not for import/export)
  SourceRange nameRange;
  std::vector<std::string> params;      // rule parameters
  std::vector<SourceRange> paramRanges;
  ExprPtr value;
  std::string importPath;  // as written, relative to the importing file
};

struct Program {
  std::shared_ptr<const SourceFile> file;
  std::vector<Decl> decls;
};

const char* unitName(Unit u);

}  // namespace pinna
