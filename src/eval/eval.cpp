// Evaluator: Program -> Scene. Units resolve to mm and radians; rules expand
// with a call stack (recursion and expansion limits); imports load depth first.
#include "pinna/eval.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <new>
#include <set>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>

#include "pinna/fault.hpp"
#include "pinna/grammar.hpp"

namespace pinna {
namespace {

struct Dim {
  int len = 0, ang = 0;
  bool operator==(const Dim& o) const { return len == o.len && ang == o.ang; }
  bool operator!=(const Dim& o) const { return !(*this == o); }
  bool plain() const { return len == 0 && ang == 0; }
};
constexpr Dim kPlain{0, 0}, kLength{1, 0}, kAngle{0, 1};

std::string dimName(Dim d) {
  if (d == kPlain) return "a plain number";
  if (d == kLength) return "a length (mm)";
  if (d == kAngle) return "an angle";
  if (d == Dim{2, 0}) return "an area (mm^2)";
  std::string s = "a value in ";
  if (d.len) s += "mm^" + std::to_string(d.len);
  if (d.len && d.ang) s += " ";
  if (d.ang) s += "rad^" + std::to_string(d.ang);
  return s;
}

struct Value {
  enum class Kind { Error, Number, Vec2, Vec3, Path, Section, Solid };
  Kind kind = Kind::Error;
  Vec3 v{0};
  Dim dim;
  int index = -1;  // Path / Section / Solid
  double num() const { return v.x; }
  bool ok() const { return kind != Kind::Error; }
  static Value number(double x, Dim d) {
    Value r;
    r.kind = Kind::Number;
    r.v = Vec3(x, 0, 0);
    r.dim = d;
    return r;
  }
};

std::string kindName(const Value& v) {
  switch (v.kind) {
    case Value::Kind::Error: return "an invalid value";
    case Value::Kind::Number: return dimName(v.dim);
    case Value::Kind::Vec2: return "a 2D vector";
    case Value::Kind::Vec3: return "a 3D vector";
    case Value::Kind::Path: return "a path";
    case Value::Kind::Section: return "a section";
    case Value::Kind::Solid: return "a part";
  }
  return "a value";
}

std::string fmt(double x) {
  std::ostringstream os;
  os.precision(6);
  os << x;
  return os.str();
}

const std::set<std::string>& builtinNames() {
  static const std::set<std::string> b = {
      "min", "max", "clamp", "abs", "sqrt", "sin", "cos", "tan", "atan2", "lerp", "x", "y",
      "z", "translate", "rotate", "scale", "mirror", "union", "blend", "difference", "smooth", "at", "on"};
  return b;
}

bool defaultRead(const std::string& path, std::string& text, std::string& error) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    error = "it is a directory";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "no such file or not readable";
    return false;
  }
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  if (size > static_cast<std::streamoff>(kMaxSourceBytes)) {
    error = "it is larger than " + std::to_string(kMaxSourceBytes >> 20) + " MiB";
    return false;
  }
  in.seekg(0);
  text.assign(static_cast<size_t>(size > 0 ? size : 0), '\0');
  in.read(text.data(), size);
  if (!in && size > 0) {
    error = "read failed";
    return false;
  }
  return true;
}

class Evaluator {
 public:
  Evaluator(const EvalOptions& opts, Diagnostics& diags) : opts_(opts), diags_(diags) {
    for (const Define& d : opts.defines) defines_[d.name] = DefineState{d, false};
  }

  Scene run(const std::string& path, const std::string* text) {
    std::string contents;
    if (text) {
      contents = *text;
    } else if (!read(path, contents, SourceRange{})) {
      return std::move(scene_);
    }
    std::string key = std::filesystem::path(path).lexically_normal().string();
    loadAndEvaluate(key, path, std::move(contents), true);
    checkUnusedDefines();
    return std::move(scene_);
  }

 private:
  struct Binding {
    Value value;
    SourceRange range;
  };
  struct DefineState {
    Define define;
    bool used = false;
  };
  // One `import "FILE" (name: value, ...)` setting, evaluated in the importing file.
  struct Setting {
    Value value;
    SourceRange range;  // the whole `name: value`
    bool used = false;
  };

  // --- files and imports ------------------------------------------------------
  // Reads `path`; a failure is reported as "cannot read 'shown'".
  bool read(const std::string& path, std::string& out, const SourceRange& at,
            const std::string& shown = {}) {
    std::string err;
    auto reader = opts_.readFile ? opts_.readFile : defaultRead;
    if (!reader(path, out, err)) {
      diags_.error(at, "cannot read '" + (shown.empty() ? path : shown) + "': " + err);
      return false;
    }
    return true;
  }

  void loadAndEvaluate(const std::string& key, const std::string& shownPath, std::string text,
                       bool isMain) {
    auto file = std::make_shared<SourceFile>(shownPath, std::move(text));
    programs_.push_back(std::make_unique<Program>(parse(file, diags_)));
    const Program& prog = *programs_.back();
    if (diags_.hasErrors()) return;  // do not evaluate a script that did not parse
    if (isMain && prog.decls.empty()) {
      SourceRange r{file, {1, 1}, {1, 1}};
      diags_.error(r, "the script is empty", "declare a part with 'part NAME = sweep PATH { ... }'");
      return;
    }
    importStack_.push_back(key);
    for (const Decl& d : prog.decls) declared_[d.name].push_back(&d);
    for (const Decl& d : prog.decls)
      if (d.kind == Decl::Kind::Rule) declareRule(d);
    for (const Decl& d : prog.decls) {
      if (diags_.full() || outOfMemory_) break;
      evalDecl(d, isMain);
    }
    importStack_.pop_back();
  }

  void evalImport(const Decl& d) {
    std::filesystem::path base = std::filesystem::path(d.range.file->path()).parent_path();
    std::filesystem::path target = std::filesystem::path(d.importPath);
    if (target.is_relative()) target = base / target;
    std::string key = target.lexically_normal().string();
    for (size_t i = 0; i < importStack_.size(); ++i) {
      if (importStack_[i] == key) {
        std::string chain;
        for (size_t j = i; j < importStack_.size(); ++j)
          chain += std::filesystem::path(importStack_[j]).filename().string() + " -> ";
        chain += std::filesystem::path(key).filename().string();
        diags_.error(d.nameRange, "import cycle: " + chain,
                     "a file cannot import itself, directly or through others");
        return;
      }
    }
    if (imported_.count(key)) {  // already loaded through another import
      if (d.value && !d.value->args.empty())
        diags_.error(d.nameRange, "'" + d.importPath + "' is already imported, so its params cannot be set here",
                     "set them at the file's first import");
      return;
    }
    if (static_cast<int>(importStack_.size()) >= kMaxImportDepth) {
      diags_.error(d.nameRange, "imports are nested more than " + std::to_string(kMaxImportDepth) +
                                    " deep");
      return;
    }
    imported_.insert(key);
    std::map<std::string, Setting> settings;
    if (d.value) {
      const Expr& call = *d.value;
      for (size_t i = 0; i < call.args.size(); ++i) {
        const std::string& name = call.argNames[i];
        if (settings.count(name)) {
          diags_.error(call.argRanges[i], "param '" + name + "' is set twice");
          return;
        }
        Value v = eval(*call.args[i]);
        if (!v.ok()) return;
        settings[name] = Setting{v, call.argRanges[i], false};
      }
    }
    std::string text;
    if (!read(target.lexically_normal().string(), text, d.nameRange, d.importPath)) return;
    size_t firstParam = scene_.params.size();
    settings_.push_back(std::move(settings));
    Diagnostic note{Diagnostic::Severity::Note, d.nameRange, "in the file imported here", {}, {}};
    diags_.pushContext(note);
    loadAndEvaluate(key, target.lexically_normal().string(), std::move(text), false);
    diags_.popContext();
    std::map<std::string, Setting> done = std::move(settings_.back());
    settings_.pop_back();
    if (diags_.hasErrors()) return;
    std::vector<std::string> names;
    for (size_t i = firstParam; i < scene_.params.size(); ++i) names.push_back(scene_.params[i].name);
    for (const auto& [name, st] : done) {
      if (st.used) continue;
      std::string near = closestName(name, names);
      diags_.error(st.range, "'" + d.importPath + "' has no param '" + name + "'",
                   near.empty() ? "" : "did you mean '" + near + "'?");
    }
  }

  // The value an import setting gives param `d`, checked against its declared kind and
  // unit; the outermost import's setting wins. Returns false after an error.
  bool applySetting(const Decl& d, Value& v) {
    Setting* win = nullptr;
    for (auto& level : settings_) {  // an inner file's setting is used, though overruled
      auto it = level.find(d.name);
      if (it == level.end()) continue;
      it->second.used = true;
      if (!win) win = &it->second;
    }
    if (win) {
      Setting& st = *win;
      if (st.value.kind != v.kind) {
        diags_.error(st.range, "param '" + d.name + "' is " + kindName(v) + ", found " + kindName(st.value));
        return false;
      }
      if (st.value.dim != v.dim) {
        diags_.error(st.range, "param '" + d.name + "' is " + dimName(v.dim) + ", found " + dimName(st.value.dim),
                     v.dim == kLength ? "give the unit, e.g. 5 mm" : v.dim == kAngle ? "give the unit, e.g. 30 deg" : "");
        return false;
      }
      v = st.value;
      return true;
    }
    return true;
  }

  // --- names -------------------------------------------------------------------
  bool claimName(const std::string& name, const SourceRange& r) {
    auto it = globals_.find(name);
    const SourceRange* first = nullptr;
    if (it != globals_.end()) first = &it->second.range;
    auto rit = rules_.find(name);
    if (!first && rit != rules_.end()) first = &rit->second->nameRange;
    if (first) {
      Diagnostic& e = diags_.error(r, "'" + name + "' is already declared");
      e.notes.push_back({Diagnostic::Severity::Note, *first, "first declared here", {}, {}});
      return false;
    }
    return true;
  }

  void declareRule(const Decl& d) {
    if (builtinNames().count(d.name)) {
      diags_.error(d.nameRange, "'" + d.name + "' is a built-in function and cannot be a rule name");
      return;
    }
    auto it = rules_.find(d.name);
    if (it != rules_.end() || globals_.count(d.name)) {
      Diagnostic& e = diags_.error(d.nameRange, "'" + d.name + "' is already declared");
      SourceRange first = it != rules_.end() ? it->second->nameRange : globals_[d.name].range;
      e.notes.push_back({Diagnostic::Severity::Note, first, "first declared here", {}, {}});
      return;
    }
    rules_[d.name] = &d;
  }

  std::vector<std::string> visibleNames() const {
    std::vector<std::string> names;
    for (const auto& [n, b] : globals_) names.push_back(n);
    for (const auto& [n, r] : rules_) names.push_back(n);
    if (!locals_.empty())
      for (const auto& [n, v] : locals_.back()) names.push_back(n);
    return names;
  }

  Value lookup(const Expr& e) {
    if (!locals_.empty()) {
      auto it = locals_.back().find(e.name);
      if (it != locals_.back().end()) return it->second;
    }
    auto it = globals_.find(e.name);
    if (it != globals_.end()) return it->second.value;
    if (rules_.count(e.name)) {
      diags_.error(e.range, "'" + e.name + "' is a rule; call it with arguments",
                   "write " + e.name + "(...)");
      return {};
    }
    if (builtinNames().count(e.name)) {
      diags_.error(e.range, "'" + e.name + "' is a built-in function; call it with arguments");
      return {};
    }
    if (failed_.count(e.name)) return {};  // its own error was reported already
    auto dit = declared_.find(e.name);
    if (dit != declared_.end() && !dit->second.empty()) {
      Diagnostic& err = diags_.error(e.range, "'" + e.name + "' is used before it is declared",
                                     "move its declaration above this line");
      err.notes.push_back(
          {Diagnostic::Severity::Note, dit->second.front()->nameRange, "declared here", {}, {}});
      return {};
    }
    std::string near = closestName(e.name, visibleNames());
    diags_.error(e.range, "unknown name '" + e.name + "'",
                 near.empty() ? "" : "did you mean '" + near + "'?");
    return {};
  }

  // --- declarations -------------------------------------------------------------
  void evalDecl(const Decl& d, bool isMain) {
    try {
      injectAllocFault("evaluate");
      evalDeclBody(d, isMain);
    } catch (const std::bad_alloc&) {
      // Stop here: what is left of memory goes to reporting.
      outOfMemory_ = true;
      diags_.internalError(d.range, "out of memory in the evaluate stage, at this statement");
      return;
    }
    // A named declaration that bound nothing failed (its error, or the one it
    // depends on, was reported): later uses stay silent.
    if (!d.name.empty() && d.kind != Decl::Kind::Rule && !globals_.count(d.name)) failed_.insert(d.name);
  }

  void evalDeclBody(const Decl& d, bool isMain) {
    switch (d.kind) {
      case Decl::Kind::Import: evalImport(d); return;
      case Decl::Kind::Rule: return;  // declared up front
      case Decl::Kind::Param: evalParam(d); return;
      case Decl::Kind::Path:
      case Decl::Kind::Section: {
        naming_.push_back(d.name);
        Value v = eval(*d.value);
        naming_.pop_back();
        Value::Kind want = d.kind == Decl::Kind::Path ? Value::Kind::Path : Value::Kind::Section;
        if (v.ok() && v.kind != want) {
          diags_.error(d.value->range, std::string("expected ") +
                                           (want == Value::Kind::Path ? "a path" : "a section") +
                                           ", found " + kindName(v));
          return;
        }
        if (!v.ok() || !claimName(d.name, d.nameRange)) return;
        if (want == Value::Kind::Path && scene_.paths[v.index].name.empty())
          scene_.paths[v.index].name = d.name;
        if (want == Value::Kind::Section && scene_.sections[v.index].name.empty())
          scene_.sections[v.index].name = d.name;
        globals_[d.name] = {v, d.nameRange};
        return;
      }
      case Decl::Kind::Part: {
        size_t before = scene_.solids.size();
        naming_.push_back(d.name);
        Value v = eval(*d.value);
        naming_.pop_back();
        if (v.ok() && v.kind != Value::Kind::Solid) {
          diags_.error(d.value->range, "expected a part, found " + kindName(v),
                       "a part is made by sweep, a join, a transform or a rule that makes one");
          return;
        }
        if (!v.ok() || !claimName(d.name, d.nameRange)) return;
        if (static_cast<size_t>(v.index) >= before) {
          scene_.solids[v.index].name = d.name;
          scene_.solids[v.index].range = d.range;
        }
        globals_[d.name] = {v, d.nameRange};
        if (std::find(scene_.parts.begin(), scene_.parts.end(), v.index) == scene_.parts.end())
          scene_.parts.push_back(v.index);
        return;
      }
      case Decl::Kind::Landmark: evalLandmark(d); return;
      case Decl::Kind::Export: {
        Value v = eval(*d.value);
        if (!v.ok()) return;
        if (v.kind != Value::Kind::Solid) {
          diags_.error(d.value->range, "export takes a part, found " + kindName(v));
          return;
        }
        if (isMain) scene_.exports.push_back({v.index, d.range});
        return;
      }
    }
  }

  void evalParam(const Decl& d) {
    Value v = eval(*d.value);
    if (!v.ok()) return;
    if (v.kind != Value::Kind::Number && v.kind != Value::Kind::Vec2 && v.kind != Value::Kind::Vec3) {
      diags_.error(d.value->range, "a param holds a number or a vector, found " + kindName(v),
                   "use 'path', 'section' or 'part' to name geometry");
      return;
    }
    if (!applySetting(d, v)) return;
    bool overridden = false;
    auto it = defines_.find(d.name);
    if (it != defines_.end()) {
      it->second.used = true;
      Value o = evalDefine(it->second.define, v);
      if (!o.ok()) return;
      v = o;
      overridden = true;
    }
    if (!claimName(d.name, d.nameRange)) return;
    globals_[d.name] = {v, d.nameRange};
    ParamInfo p;
    p.name = d.name;
    p.range = d.nameRange;
    p.components = v.kind == Value::Kind::Number ? 1 : v.kind == Value::Kind::Vec2 ? 2 : 3;
    p.value = v.v;
    p.lengthDim = v.dim.len;
    p.angleDim = v.dim.ang;
    p.overridden = overridden;
    scene_.params.push_back(p);
  }

  Value evalDefine(const Define& def, const Value& declared) {
    auto file = std::make_shared<SourceFile>("-D " + def.name, def.value);
    ExprPtr e = parseExpression(file, diags_);
    if (diags_.hasErrors()) return {};
    std::vector<std::map<std::string, Value>> saved;
    saved.swap(locals_);
    Value v = eval(*e);
    saved.swap(locals_);
    if (!v.ok()) return {};
    if (v.kind != declared.kind) {
      diags_.error(e->range, "-D " + def.name + " must be " + kindName(declared) + ", found " +
                                 kindName(v));
      return {};
    }
    if (v.dim != declared.dim) {
      if (v.dim.plain() && declared.dim == kLength) {
        v.dim = kLength;  // a plain number where a length is expected is mm
      } else {
        std::string hint;
        if (declared.dim == kAngle) hint = "give the unit, e.g. -D " + def.name + "=30deg";
        if (declared.dim == kLength) hint = "give the unit, e.g. -D " + def.name + "=5mm";
        diags_.error(e->range, "-D " + def.name + " must be " + dimName(declared.dim) + ", found " +
                                   dimName(v.dim), hint);
        return {};
      }
    }
    return v;
  }

  void checkUnusedDefines() {
    if (diags_.hasErrors()) return;
    std::vector<std::string> params;
    for (const ParamInfo& p : scene_.params) params.push_back(p.name);
    for (const auto& [name, st] : defines_) {
      if (st.used) continue;
      auto file = std::make_shared<SourceFile>("-D " + name, st.define.value);
      std::string near = closestName(name, params);
      diags_.error(SourceRange{file, {}, {}}, "-D " + name + ": the script has no param of that name",
                   near.empty() ? "" : "did you mean '" + near + "'?");
    }
  }

  void evalLandmark(const Decl& d) {
    Landmark lm;
    lm.name = d.name;
    lm.range = d.range;
    const Expr& e = *d.value;
    if (e.kind == Expr::Kind::Call && e.name == "on") {
      if (!checkArity(e, 3, 3)) return;
      Value part = eval(*e.args[0]);
      if (!part.ok()) return;
      if (part.kind != Value::Kind::Solid || scene_.solids[part.index].kind != Solid::Kind::Sweep) {
        diags_.error(e.args[0]->range, "on() takes a swept part, found " +
                                           (part.kind == Value::Kind::Solid ? std::string("a joined part")
                                                                            : kindName(part)));
        return;
      }
      double pos = 0;
      if (!number(*e.args[1], kPlain, "the path position", pos)) return;
      if (e.args[2]->kind != Expr::Kind::Ident) {
        diags_.error(e.args[2]->range, "the third argument of on() is the name of a section anchor");
        return;
      }
      const Solid& s = scene_.solids[part.index];
      if (pos < s.keys.front().position || pos > s.keys.back().position) {
        diags_.error(e.args[1]->range, "position " + fmt(pos) + " is outside the part, which runs from " +
                                           fmt(s.keys.front().position) + " to " +
                                           fmt(s.keys.back().position));
        return;
      }
      const std::string& anchor = e.args[2]->name;
      for (const Key& k : s.keys) {
        const Section& sec = scene_.sections[k.section];
        bool found = false;
        for (const Anchor& a : sec.anchors) found = found || a.name == anchor;
        if (!found) {
          std::vector<std::string> names;
          for (const Anchor& a : sec.anchors) names.push_back(a.name);
          std::string near = closestName(anchor, names);
          diags_.error(e.args[2]->range, "section '" + sec.name + "' has no anchor '" + anchor + "'",
                       near.empty() ? "" : "did you mean '" + near + "'?");
          return;
        }
      }
      lm.kind = Landmark::Kind::OnPart;
      lm.solid = part.index;
      lm.position = pos;
      lm.anchor = anchor;
    } else {
      Value v = eval(e);
      if (!v.ok()) return;
      if (!point3(v, e.range, lm.point)) return;
    }
    if (!claimName(d.name, d.nameRange)) return;
    Value marker = Value::number(0, kPlain);
    marker.kind = Value::Kind::Vec3;
    marker.v = lm.point;
    marker.dim = kLength;
    globals_[d.name] = {marker, d.nameRange};
    scene_.landmarks.push_back(lm);
  }

  // --- checked conversions --------------------------------------------------------
  bool number(const Expr& e, Dim want, const char* what, double& out) {
    Value v = eval(e);
    return number(v, e.range, want, what, out);
  }
  bool number(const Value& v, const SourceRange& r, Dim want, const char* what, double& out) {
    if (!v.ok()) return false;
    if (v.kind != Value::Kind::Number) {
      diags_.error(r, std::string(what) + " must be " + dimName(want) + ", found " + kindName(v));
      return false;
    }
    if (v.dim != want) {
      bool plainOk = v.dim.plain() && (want == kLength || (want == kAngle && v.num() == 0));
      if (!plainOk) {
        std::string hint;
        if (want == kAngle && v.dim.plain()) hint = "write the unit: " + fmt(v.num()) + " deg or " +
                                                    fmt(v.num()) + " rad";
        if (want.plain() && v.dim == kLength) hint = "this value takes no unit";
        diags_.error(r, std::string(what) + " must be " + dimName(want) + ", found " + dimName(v.dim),
                     hint);
        return false;
      }
    }
    out = v.num();
    return true;
  }
  bool wholeNumber(const Expr& e, const char* what, int lo, int hi, int& out) {
    double x;
    if (!number(e, kPlain, what, x)) return false;
    if (x != std::floor(x)) {
      diags_.error(e.range, std::string(what) + " must be a whole number, found " + fmt(x));
      return false;
    }
    if (x < lo || x > hi) {
      diags_.error(e.range, std::string(what) + " must be between " + std::to_string(lo) + " and " +
                                std::to_string(hi) + ", found " + fmt(x),
                   x > hi ? "this limit keeps a build within memory and time" : "");
      return false;
    }
    out = static_cast<int>(x);
    return true;
  }
  bool point3(const Value& v, const SourceRange& r, Vec3& out) {
    if (!v.ok()) return false;
    if (v.kind != Value::Kind::Vec3 || !(v.dim == kLength || v.dim.plain())) {
      diags_.error(r, "expected a 3D point in mm, found " +
                          (v.kind == Value::Kind::Vec3 ? "a 3D vector of " + dimName(v.dim) : kindName(v)),
                   v.kind == Value::Kind::Vec2 ? "a path point has three coordinates (x, y, z)" : "");
      return false;
    }
    out = v.v;
    return true;
  }
  bool point2(const Value& v, const SourceRange& r, Vec2& out) {
    if (!v.ok()) return false;
    if (v.kind != Value::Kind::Vec2 || !(v.dim == kLength || v.dim.plain())) {
      diags_.error(r, "expected a 2D point in mm, found " +
                          (v.kind == Value::Kind::Vec2 ? "a 2D vector of " + dimName(v.dim) : kindName(v)),
                   v.kind == Value::Kind::Vec3 ? "a section point has two coordinates (x, y)" : "");
      return false;
    }
    out = Vec2(v.v);
    return true;
  }
  bool direction3(const Value& v, const SourceRange& r, Vec3& out) {
    if (!v.ok()) return false;
    if (v.kind != Value::Kind::Vec3) {
      diags_.error(r, "expected a 3D direction (x, y, z), found " + kindName(v));
      return false;
    }
    if (glm::length(v.v) < 1e-12) {
      diags_.error(r, "direction must not be zero");
      return false;
    }
    out = glm::normalize(v.v);
    return true;
  }
  bool direction2(const Value& v, const SourceRange& r, Vec2& out) {
    if (!v.ok()) return false;
    if (v.kind != Value::Kind::Vec2) {
      diags_.error(r, "expected a 2D direction (x, y), found " + kindName(v));
      return false;
    }
    if (glm::length(Vec2(v.v)) < 1e-12) {
      diags_.error(r, "direction must not be zero");
      return false;
    }
    out = glm::normalize(Vec2(v.v));
    return true;
  }
  Value finite(Value v, const SourceRange& r) {
    if (v.ok() && !(std::isfinite(v.v.x) && std::isfinite(v.v.y) && std::isfinite(v.v.z))) {
      diags_.error(r, "result is not a finite number", "check for overflow or a huge exponent");
      return {};
    }
    return v;
  }

  // --- expressions -------------------------------------------------------------------
  struct DepthGuard {
    Evaluator& ev;
    bool ok;
    DepthGuard(Evaluator& ev, const SourceRange& r) : ev(ev), ok(++ev.depth_ <= kMaxEvalDepth) {
      if (!ok && !ev.depthReported_) {
        ev.depthReported_ = true;
        ev.diags_.error(r, "evaluation is nested too deeply (limit " + std::to_string(kMaxEvalDepth) +
                               ")", "rules calling rules calling rules: flatten the chain");
      }
    }
    ~DepthGuard() { --ev.depth_; }
  };
  static constexpr int kMaxEvalDepth = 2000;

  Value eval(const Expr& e) {
    DepthGuard g(*this, e.range);
    if (!g.ok) return {};
    switch (e.kind) {
      case Expr::Kind::Error: return {};
      case Expr::Kind::Number: {
        switch (e.unit) {
          case Unit::None: return Value::number(e.number, kPlain);
          case Unit::Mm: return finite(Value::number(e.number, kLength), e.range);
          case Unit::Cm: return finite(Value::number(e.number * 10.0, kLength), e.range);
          case Unit::Deg: return Value::number(e.number * kPi / 180.0, kAngle);
          case Unit::Rad: return Value::number(e.number, kAngle);
        }
        return {};
      }
      case Expr::Kind::Ident: return lookup(e);
      case Expr::Kind::Vector: return evalVector(e);
      case Expr::Kind::Unary: {
        Value v = eval(*e.args[0]);
        if (!v.ok()) return v;
        if (v.kind != Value::Kind::Number && v.kind != Value::Kind::Vec2 && v.kind != Value::Kind::Vec3) {
          diags_.error(e.range, "cannot negate " + kindName(v));
          return {};
        }
        v.v = -v.v;
        return v;
      }
      case Expr::Kind::Binary: return evalBinary(e);
      case Expr::Kind::Call: return evalCall(e);
      case Expr::Kind::Sweep: return evalSweep(e);
      case Expr::Kind::Curve: return e.curve->isSection ? evalSection(e) : evalPath(e);
    }
    return {};
  }

  Value evalVector(const Expr& e) {
    Value out;
    out.kind = e.args.size() == 2 ? Value::Kind::Vec2 : Value::Kind::Vec3;
    bool haveDim = false;
    for (size_t i = 0; i < e.args.size(); ++i) {
      Value c = eval(*e.args[i]);
      if (!c.ok()) return {};
      if (c.kind != Value::Kind::Number) {
        diags_.error(e.args[i]->range, "a vector component must be a number, found " + kindName(c));
        return {};
      }
      out.v[static_cast<int>(i)] = c.num();
      if (c.dim.plain()) continue;  // plain components take the vector's unit
      if (haveDim && c.dim != out.dim) {
        diags_.error(e.args[i]->range, "vector components mix " + dimName(out.dim) + " and " +
                                           dimName(c.dim));
        return {};
      }
      out.dim = c.dim;
      haveDim = true;
    }
    return out;
  }

  // A plain number is in the model unit (mm) where it meets a length.
  static void unify(Dim& a, Dim& b) {
    if (a.plain() && b == kLength) a = kLength;
    if (b.plain() && a == kLength) b = kLength;
  }

  static bool isNumeric(const Value& v) {
    return v.kind == Value::Kind::Number || v.kind == Value::Kind::Vec2 || v.kind == Value::Kind::Vec3;
  }

  Value evalBinary(const Expr& e) {
    Value a = eval(*e.args[0]);
    if (!a.ok()) return a;
    Value b = eval(*e.args[1]);
    if (!b.ok()) return b;
    const char op = e.op;
    if (!isNumeric(a) || !isNumeric(b)) {
      diags_.error(e.range, std::string("operator '") + op + "' cannot combine " + kindName(a) +
                                " and " + kindName(b));
      return {};
    }
    bool aNum = a.kind == Value::Kind::Number, bNum = b.kind == Value::Kind::Number;
    Value r;
    if (op == '+' || op == '-') {
      if (a.kind != b.kind) {
        diags_.error(e.range, std::string("cannot ") + (op == '+' ? "add " : "subtract ") + kindName(b) +
                                  (op == '+' ? " to " : " from ") + kindName(a));
        return {};
      }
      unify(a.dim, b.dim);
      if (a.dim != b.dim) {
        std::string hint;
        if (a.dim.plain() || b.dim.plain())
          hint = "a plain number next to an angle is ambiguous: write 1 deg or 1 rad";
        diags_.error(e.range, std::string("unit mismatch: cannot ") + (op == '+' ? "add " : "subtract ") +
                                  dimName(a.dim) + " and " + dimName(b.dim),
                     hint);
        return {};
      }
      r = a;
      r.v = op == '+' ? a.v + b.v : a.v - b.v;
      return finite(r, e.range);
    }
    if (op == '*') {
      if (!aNum && !bNum) {
        diags_.error(e.range, "cannot multiply two vectors", "scale a vector by a number");
        return {};
      }
      r = aNum ? b : a;
      r.v = aNum ? a.num() * b.v : a.v * b.num();
      r.dim = Dim{a.dim.len + b.dim.len, a.dim.ang + b.dim.ang};
      return finite(r, e.range);
    }
    if (op == '/') {
      if (!bNum) {
        diags_.error(e.args[1]->range, "cannot divide by " + kindName(b));
        return {};
      }
      if (b.num() == 0) {
        diags_.error(e.args[1]->range, "division by zero");
        return {};
      }
      r = a;
      r.v = a.v / b.num();
      r.dim = Dim{a.dim.len - b.dim.len, a.dim.ang - b.dim.ang};
      return finite(r, e.range);
    }
    // '^'
    if (!aNum || !bNum) {
      diags_.error(e.range, "'^' takes numbers, found " + kindName(aNum ? b : a));
      return {};
    }
    if (!b.dim.plain()) {
      diags_.error(e.args[1]->range, "an exponent must be a plain number, found " + dimName(b.dim));
      return {};
    }
    double p = b.num();
    if (!a.dim.plain()) {
      if (p != std::floor(p) || std::fabs(p) > 8) {
        diags_.error(e.args[1]->range, "a value with a unit can only be raised to a whole power "
                                       "from -8 to 8, found " + fmt(p));
        return {};
      }
    }
    if (a.num() < 0 && p != std::floor(p)) {
      diags_.error(e.range, "negative number raised to a fractional power");
      return {};
    }
    if (a.num() == 0 && p < 0) {
      diags_.error(e.range, "division by zero (zero to a negative power)");
      return {};
    }
    r = Value::number(std::pow(a.num(), p), Dim{a.dim.len * static_cast<int>(p), a.dim.ang * static_cast<int>(p)});
    return finite(r, e.range);
  }

  bool checkArity(const Expr& e, size_t lo, size_t hi, const std::vector<std::string>& named = {}) {
    size_t positional = 0;
    for (size_t i = 0; i < e.args.size(); ++i) {
      if (e.argNames[i].empty()) {
        ++positional;
        continue;
      }
      if (std::find(named.begin(), named.end(), e.argNames[i]) == named.end()) {
        std::string near = closestName(e.argNames[i], named);
        diags_.error(e.argRanges[i], "'" + e.name + "' has no argument named '" + e.argNames[i] + "'",
                     near.empty() ? "" : "did you mean '" + near + "'?");
        return false;
      }
    }
    if (positional < lo || positional > hi) {
      std::string want = lo == hi ? std::to_string(lo)
                         : hi == SIZE_MAX ? "at least " + std::to_string(lo)
                                          : std::to_string(lo) + " to " + std::to_string(hi);
      diags_.error(e.range, "'" + e.name + "' takes " + want + " argument" + (hi == 1 && lo == 1 ? "" : "s") +
                                ", " + std::to_string(positional) + " given");
      return false;
    }
    return true;
  }

  const Expr* namedArg(const Expr& e, const char* name) {
    for (size_t i = 0; i < e.args.size(); ++i)
      if (e.argNames[i] == name) return e.args[i].get();
    return nullptr;
  }

  Value evalCall(const Expr& e) {
    auto rit = rules_.find(e.name);
    if (rit != rules_.end()) return callRule(e, *rit->second);
    const std::string& f = e.name;
    if (!builtinNames().count(f)) {
      std::vector<std::string> names(builtinNames().begin(), builtinNames().end());
      for (const auto& [n, r] : rules_) names.push_back(n);
      std::string near = closestName(f, names);
      if (globals_.count(f) || (!locals_.empty() && locals_.back().count(f)))
        diags_.error(e.range, "'" + f + "' is not a rule or function and cannot be called");
      else
        diags_.error(e.range, "unknown rule or function '" + f + "'",
                     near.empty() ? "" : "did you mean '" + near + "'?");
      return {};
    }
    if (f == "union") return evalUnion(e);
    if (f == "blend") return evalBlend(e);
    if (f == "difference") return evalDifference(e);
    if (f == "smooth") return evalSmooth(e);
    if (f == "translate" || f == "rotate" || f == "scale" || f == "mirror") return evalTransform(e);
    if (f == "at") return evalAt(e);
    if (f == "on") {
      diags_.error(e.range, "on() names a point on a part's surface and may only stand alone in a landmark");
      return {};
    }
    return evalMath(e);
  }

  Value evalMath(const Expr& e) {
    const std::string& f = e.name;
    std::vector<Value> a;
    auto take = [&](size_t lo, size_t hi) {
      if (!checkArity(e, lo, hi)) return false;
      for (const ExprPtr& x : e.args) {
        a.push_back(eval(*x));
        if (!a.back().ok()) return false;
      }
      return true;
    };
    auto needNumber = [&](size_t i) {
      if (a[i].kind != Value::Kind::Number) {
        diags_.error(e.args[i]->range, "'" + f + "' takes numbers, found " + kindName(a[i]));
        return false;
      }
      return true;
    };
    auto sameDim = [&](size_t i, size_t j) {
      unify(a[i].dim, a[j].dim);
      if (a[i].dim != a[j].dim && !(a[j].dim.plain() && a[j].num() == 0)) {
        diags_.error(e.args[j]->range, "unit mismatch in '" + f + "': " + dimName(a[i].dim) + " and " +
                                           dimName(a[j].dim));
        return false;
      }
      return true;
    };
    if (f == "min" || f == "max") {
      if (!take(2, SIZE_MAX)) return {};
      Value r = a[0];
      if (!needNumber(0)) return {};
      for (size_t i = 1; i < a.size(); ++i) {
        if (!needNumber(i) || !sameDim(0, i)) return {};
        if (f == "min" ? a[i].num() < r.num() : a[i].num() > r.num()) r.v.x = a[i].num();
      }
      return r;
    }
    if (f == "clamp") {
      if (!take(3, 3) || !needNumber(0) || !needNumber(1) || !needNumber(2) || !sameDim(0, 1) ||
          !sameDim(0, 2))
        return {};
      if (a[1].num() > a[2].num()) {
        diags_.error(e.range, "clamp's lower bound " + fmt(a[1].num()) + " is above its upper bound " +
                                  fmt(a[2].num()));
        return {};
      }
      Value r = a[0];
      r.v.x = std::min(std::max(a[0].num(), a[1].num()), a[2].num());
      return r;
    }
    if (f == "abs") {
      if (!take(1, 1) || !needNumber(0)) return {};
      Value r = a[0];
      r.v.x = std::fabs(r.num());
      return r;
    }
    if (f == "sqrt") {
      if (!take(1, 1) || !needNumber(0)) return {};
      if (a[0].num() < 0) {
        diags_.error(e.args[0]->range, "square root of a negative number (" + fmt(a[0].num()) + ")");
        return {};
      }
      if (a[0].dim.len % 2 || a[0].dim.ang % 2) {
        diags_.error(e.args[0]->range, "square root of " + dimName(a[0].dim) + " has no unit");
        return {};
      }
      return Value::number(std::sqrt(a[0].num()), Dim{a[0].dim.len / 2, a[0].dim.ang / 2});
    }
    if (f == "sin" || f == "cos" || f == "tan") {
      if (!take(1, 1)) return {};
      double x;
      if (!number(a[0], e.args[0]->range, kAngle, ("the argument of " + f).c_str(), x)) return {};
      double r = f == "sin" ? std::sin(x) : f == "cos" ? std::cos(x) : std::tan(x);
      return finite(Value::number(r, kPlain), e.range);
    }
    if (f == "atan2") {
      if (!take(2, 2) || !needNumber(0) || !needNumber(1) || !sameDim(0, 1)) return {};
      return Value::number(std::atan2(a[0].num(), a[1].num()), kAngle);
    }
    if (f == "lerp") {
      if (!take(3, 3)) return {};
      if (!isNumeric(a[0]) || a[0].kind != a[1].kind) {
        diags_.error(e.range, "lerp blends two values of one kind, found " + kindName(a[0]) + " and " +
                                  kindName(a[1]));
        return {};
      }
      unify(a[0].dim, a[1].dim);
      if (a[0].dim != a[1].dim) {
        diags_.error(e.args[1]->range, "unit mismatch in 'lerp': " + dimName(a[0].dim) + " and " +
                                           dimName(a[1].dim));
        return {};
      }
      double t;
      if (!number(a[2], e.args[2]->range, kPlain, "lerp's weight", t)) return {};
      Value r = a[0];
      r.v = a[0].v + t * (a[1].v - a[0].v);
      return finite(r, e.range);
    }
    // x, y, z: components of a vector
    if (!take(1, 1)) return {};
    int idx = f == "x" ? 0 : f == "y" ? 1 : 2;
    if (a[0].kind != Value::Kind::Vec2 && a[0].kind != Value::Kind::Vec3) {
      diags_.error(e.args[0]->range, "'" + f + "' takes a vector, found " + kindName(a[0]));
      return {};
    }
    if (idx == 2 && a[0].kind == Value::Kind::Vec2) {
      diags_.error(e.args[0]->range, "a 2D vector has no z component");
      return {};
    }
    return Value::number(a[0].v[idx], a[0].dim);
  }

  Value evalAt(const Expr& e) {
    if (!checkArity(e, 2, 2)) return {};
    Value p = eval(*e.args[0]);
    if (!p.ok()) return {};
    if (p.kind != Value::Kind::Path) {
      diags_.error(e.args[0]->range, "at() takes a path, found " + kindName(p));
      return {};
    }
    double pos;
    if (!number(*e.args[1], kPlain, "the path position", pos)) return {};
    const Path& path = scene_.paths[p.index];
    int n = path.curve.segments();
    if (pos < 0 || pos > n) {
      diags_.error(e.args[1]->range, "position " + fmt(pos) + " is outside the path, which has " +
                                         std::to_string(n) + " segment" + (n == 1 ? "" : "s") +
                                         " (positions 0 to " + std::to_string(n) + ")");
      return {};
    }
    int seg;
    double u;
    splitPosition(pos, n, seg, u);
    Value r;
    r.kind = Value::Kind::Vec3;
    r.dim = kLength;
    r.v = path.curve.eval(seg, u);
    return r;
  }

  Value evalTransform(const Expr& e) {
    const std::string& f = e.name;
    size_t hi = f == "rotate" ? 3 : 2;
    if (!checkArity(e, 2, hi)) return {};
    Value x = eval(*e.args[0]);
    if (!x.ok()) return {};
    if (!isTransformable(x)) {
      diags_.error(e.args[0]->range, "'" + f + "' moves a part, path, section or point, found " + kindName(x));
      return {};
    }
    bool twoD = x.kind == Value::Kind::Section || x.kind == Value::Kind::Vec2;
    std::vector<const Expr*> operands;
    for (size_t i = 1; i < e.args.size(); ++i) operands.push_back(e.args[i].get());
    Mat4 m;
    if (!transformMatrix(f, twoD, operands, e.range, m)) return {};
    return applyTransform(x, m, e.range);
  }

  static bool isTransformable(const Value& x) {
    return x.kind == Value::Kind::Vec2 || x.kind == Value::Kind::Vec3 || x.kind == Value::Kind::Path ||
           x.kind == Value::Kind::Section || x.kind == Value::Kind::Solid;
  }

  // The matrix of `translate v`, `rotate angle [axis]`, `scale s` or `mirror n`,
  // in 3D, or in the section plane when `twoD`.
  bool transformMatrix(const std::string& f, bool twoD, const std::vector<const Expr*>& args,
                       const SourceRange& r, Mat4& m) {
    m = Mat4(1.0);
    if (args.empty()) {
      diags_.error(r, "'" + f + "' needs an operand");
      return false;
    }
    const Expr& a = *args[0];
    if (f == "translate") {
      Value v = eval(a);
      if (twoD) {
        Vec2 p;
        if (!point2(v, a.range, p)) return false;
        m = glm::translate(Mat4(1.0), Vec3(p, 0));
      } else {
        Vec3 p;
        if (!point3(v, a.range, p)) return false;
        m = glm::translate(Mat4(1.0), p);
      }
    } else if (f == "rotate") {
      double angle;
      if (!number(a, kAngle, "the rotation angle", angle)) return false;
      Vec3 axis(0, 0, 1);
      if (args.size() > 1) {
        if (twoD) {
          diags_.error(args[1]->range, "a 2D rotation takes no axis");
          return false;
        }
        if (!direction3(eval(*args[1]), args[1]->range, axis)) return false;
      }
      m = glm::rotate(Mat4(1.0), angle, axis);
    } else if (f == "scale") {
      Value v = eval(a);
      if (!v.ok()) return false;
      Vec3 s(1);
      if (v.kind == Value::Kind::Number && v.dim.plain()) {
        s = Vec3(v.num(), v.num(), twoD ? 1.0 : v.num());
      } else if (v.kind == (twoD ? Value::Kind::Vec2 : Value::Kind::Vec3) && v.dim.plain()) {
        s = twoD ? Vec3(v.v.x, v.v.y, 1) : v.v;
      } else {
        diags_.error(a.range, std::string("a scale is a plain number or a plain ") + (twoD ? "2D" : "3D") +
                                  " vector, found " + kindName(v) +
                                  (isNumeric(v) && !v.dim.plain() ? " of " + dimName(v.dim) : ""));
        return false;
      }
      if (s.x == 0 || s.y == 0 || s.z == 0) {
        diags_.error(a.range, "a scale factor of zero flattens the shape");
        return false;
      }
      m = glm::scale(Mat4(1.0), s);
    } else {  // mirror
      Vec3 n;
      if (twoD) {
        Vec2 n2;
        if (!direction2(eval(a), a.range, n2)) return false;
        n = Vec3(n2, 0);
      } else if (!direction3(eval(a), a.range, n)) {
        return false;
      }
      // Reflection in the plane (line, in 2D) through the origin with normal n: I - 2 n n^T.
      for (int c = 0; c < 3; ++c)
        for (int row = 0; row < 3; ++row) m[c][row] = (c == row ? 1.0 : 0.0) - 2.0 * n[row] * n[c];
    }
    return true;
  }

  Value applyTransform(const Value& x, const Mat4& m, const SourceRange& range) {
    Value r = x;
    switch (x.kind) {
      case Value::Kind::Vec3:
        r.v = Vec3(m * glm::dvec4(x.v, 1.0));
        return r;
      case Value::Kind::Vec2:
        r.v = Vec3(Vec2(m * glm::dvec4(x.v.x, x.v.y, 0.0, 1.0)), 0);
        return r;
      case Value::Kind::Path: {
        Path p = scene_.paths[x.index];
        for (Vec3& q : p.curve.points) q = Vec3(m * glm::dvec4(q, 1.0));
        p.range = range;
        scene_.paths.push_back(std::move(p));
        r.index = static_cast<int>(scene_.paths.size()) - 1;
        return r;
      }
      case Value::Kind::Section: {
        Section s = scene_.sections[x.index];
        for (Vec2& q : s.curve.points) q = Vec2(m * glm::dvec4(q, 0.0, 1.0));
        s.range = range;
        scene_.sections.push_back(std::move(s));
        r.index = static_cast<int>(scene_.sections.size()) - 1;
        return r;
      }
      case Value::Kind::Solid: {
        Solid s;
        s.kind = Solid::Kind::Transform;
        s.inputs = {x.index};
        s.matrix = m;
        return addSolid(std::move(s), range);
      }
      default: return {};
    }
  }

  Value addSolid(Solid s, const SourceRange& r) {
    s.range = r;
    for (const std::string& n : naming_) s.name += (s.name.empty() ? "" : "/") + n;
    for (auto it = ruleTrace_.rbegin(); it != ruleTrace_.rend(); ++it) s.trace.push_back(*it);
    scene_.solids.push_back(std::move(s));
    Value v;
    v.kind = Value::Kind::Solid;
    v.index = static_cast<int>(scene_.solids.size()) - 1;
    return v;
  }

  bool solidArg(const Expr& x, int& out) {
    Value v = eval(x);
    if (!v.ok()) return false;
    if (v.kind != Value::Kind::Solid) {
      diags_.error(x.range, "expected a part, found " + kindName(v));
      return false;
    }
    out = v.index;
    return true;
  }

  // `crease: S`, the sharpness a union or cut keeps along its seam when smoothed.
  bool creaseArg(const Expr& e, Solid& s) {
    const Expr* c = namedArg(e, "crease");
    if (!c) return true;
    if (!number(*c, kPlain, "the crease sharpness", s.crease)) return false;
    if (s.crease < 0 || s.crease > kMaxCrease) {
      diags_.error(c->range, "the crease sharpness must be from 0 (smooth) to 10 (sharp), found " + fmt(s.crease));
      return false;
    }
    return true;
  }

  // The positional arguments of a join: its input parts, in order.
  bool solidInputs(const Expr& e, Solid& s) {
    for (size_t i = 0; i < e.args.size(); ++i) {
      if (!e.argNames[i].empty()) continue;
      int idx;
      if (!solidArg(*e.args[i], idx)) return false;
      s.inputs.push_back(idx);
    }
    return true;
  }

  Value evalUnion(const Expr& e) {
    if (!checkArity(e, 2, SIZE_MAX, {"crease"})) return {};
    Solid s;
    s.kind = Solid::Kind::Union;
    if (!solidInputs(e, s)) return {};
    if (!creaseArg(e, s)) return {};
    return addSolid(std::move(s), e.range);
  }

  Value evalBlend(const Expr& e) {
    if (!checkArity(e, 2, SIZE_MAX, {"radius"})) return {};
    const Expr* r = namedArg(e, "radius");
    if (!r) {
      diags_.error(e.range, "blend needs a radius", "write blend(a, b, radius: 2 mm)");
      return {};
    }
    Solid s;
    s.kind = Solid::Kind::Blend;
    if (!solidInputs(e, s)) return {};
    if (!number(*r, kLength, "the blend radius", s.radius)) return {};
    if (s.radius <= 0) {
      diags_.error(r->range, "the blend radius must be positive, found " + fmt(s.radius) + " mm");
      return {};
    }
    return addSolid(std::move(s), e.range);
  }

  Value evalDifference(const Expr& e) {
    if (!checkArity(e, 2, SIZE_MAX, {"radius", "crease"})) return {};
    Solid s;
    s.kind = Solid::Kind::Difference;
    if (!solidInputs(e, s)) return {};
    if (const Expr* r = namedArg(e, "radius")) {
      if (!number(*r, kLength, "the rounding radius", s.radius)) return {};
      if (s.radius <= 0) {
        diags_.error(r->range, "the rounding radius must be positive, found " + fmt(s.radius) + " mm");
        return {};
      }
    }
    if (!creaseArg(e, s)) return {};
    if (s.radius > 0 && s.crease > 0) {
      diags_.error(namedArg(e, "crease")->range, "a cut cannot be both rounded and creased",
                   "drop 'radius' to keep its rim sharp, or 'crease' to round it");
      return {};
    }
    return addSolid(std::move(s), e.range);
  }

  Value evalSmooth(const Expr& e) {
    if (!checkArity(e, 1, 1, {"level"})) return {};
    Solid s;
    s.kind = Solid::Kind::Smooth;
    int idx = -1;
    for (size_t i = 0; i < e.args.size(); ++i)
      if (e.argNames[i].empty() && !solidArg(*e.args[i], idx)) return {};
    s.inputs = {idx};
    s.level = 2;
    if (const Expr* l = namedArg(e, "level"))
      if (!wholeNumber(*l, "the smoothing level", 0, kMaxSmoothLevel, s.level)) return {};
    return addSolid(std::move(s), e.range);
  }

  // --- rules -------------------------------------------------------------------
  Value callRule(const Expr& e, const Decl& rule) {
    for (size_t i = 0; i < ruleStack_.size(); ++i) {
      if (ruleStack_[i] != rule.name) continue;
      std::string chain;
      for (size_t j = i; j < ruleStack_.size(); ++j) chain += ruleStack_[j] + " -> ";
      chain += rule.name;
      diags_.error(e.range, "rule recursion: " + chain,
                   "rules cannot call themselves, directly or through other rules");
      return {};
    }
    if (static_cast<int>(ruleStack_.size()) >= kMaxRuleDepth) {
      diags_.error(e.range, "rules are nested more than " + std::to_string(kMaxRuleDepth) + " deep");
      return {};
    }
    if (++expansions_ > kMaxRuleExpansions) {
      if (!expansionReported_)
        diags_.error(e.range, "more than " + std::to_string(kMaxRuleExpansions) +
                                  " rule expansions in one script",
                     "a rule that calls another rule several times grows exponentially");
      expansionReported_ = true;
      return {};
    }
    // Bind arguments: positional in order, then by name.
    std::map<std::string, Value> scope;
    size_t positional = 0;
    for (size_t i = 0; i < e.args.size(); ++i) {
      std::string pname;
      if (e.argNames[i].empty()) {
        if (positional >= rule.params.size()) {
          diags_.error(e.range, "rule '" + rule.name + "' takes " + std::to_string(rule.params.size()) +
                                    " argument" + (rule.params.size() == 1 ? "" : "s") + ", " +
                                    std::to_string(e.args.size()) + " given");
          return {};
        }
        pname = rule.params[positional++];
      } else {
        pname = e.argNames[i];
        if (std::find(rule.params.begin(), rule.params.end(), pname) == rule.params.end()) {
          std::string near = closestName(pname, rule.params);
          diags_.error(e.argRanges[i], "rule '" + rule.name + "' has no parameter '" + pname + "'",
                       near.empty() ? "" : "did you mean '" + near + "'?");
          return {};
        }
      }
      if (scope.count(pname)) {
        diags_.error(e.argRanges[i], "parameter '" + pname + "' is given twice");
        return {};
      }
      Value v = eval(*e.args[i]);
      if (!v.ok()) return {};
      scope[pname] = v;
    }
    if (scope.size() != rule.params.size()) {
      std::string missing;
      for (const std::string& p : rule.params)
        if (!scope.count(p)) missing += (missing.empty() ? "'" : ", '") + p + "'";
      diags_.error(e.range, "rule '" + rule.name + "' takes " + std::to_string(rule.params.size()) +
                                " argument" + (rule.params.size() == 1 ? "" : "s") + ", " +
                                std::to_string(scope.size()) + " given",
                   "missing " + missing);
      return {};
    }
    Diagnostic note{Diagnostic::Severity::Note, e.range, "in rule '" + rule.name + "' called here", {}, {}};
    diags_.pushContext(note);
    ruleTrace_.push_back(note);
    ruleStack_.push_back(rule.name);
    naming_.push_back(rule.name);
    locals_.push_back(std::move(scope));
    Value v = eval(*rule.value);
    locals_.pop_back();
    naming_.pop_back();
    ruleStack_.pop_back();
    ruleTrace_.pop_back();
    diags_.popContext();
    return v;
  }

  // --- curves --------------------------------------------------------------------
  template <typename V>
  static void transformPoints(std::vector<V>& pts, const Mat4& m) {
    for (V& p : pts) {
      glm::dvec4 q(0, 0, 0, 1);
      for (int i = 0; i < V::length(); ++i) q[i] = p[i];
      q = m * q;
      for (int i = 0; i < V::length(); ++i) p[i] = q[i];
    }
  }

  // Evaluates a curve body into 3D points (sections use z = 0).
  bool curvePoints(const CurveBody& body, std::vector<Vec3>& pts, std::vector<int>& smoothJoints,
                   std::vector<const CurveCmd*>& smoothCmds, std::vector<Anchor>& anchors) {
    bool twoD = body.isSection;
    const char* what = twoD ? "a section" : "a path";
    auto getPoint = [&](const ExprPtr& x, Vec3& out) {
      Value v = eval(*x);
      if (twoD) {
        Vec2 p;
        if (!point2(v, x->range, p)) return false;
        out = Vec3(p, 0);
        return true;
      }
      return point3(v, x->range, out);
    };
    for (const CurveCmd& c : body.cmds) {
      if (diags_.full()) return false;
      if (c.kind != CurveCmd::Kind::Start && pts.empty() &&
          (c.kind == CurveCmd::Kind::Curve || c.kind == CurveCmd::Kind::Smooth ||
           c.kind == CurveCmd::Kind::Line || c.kind == CurveCmd::Kind::Anchor)) {
        diags_.error(c.range, std::string(what) + " must begin with 'start'",
                     "write 'start (x, y" + std::string(twoD ? ")" : ", z)") + "' first");
        return false;
      }
      switch (c.kind) {
        case CurveCmd::Kind::Start: {
          if (!pts.empty()) {
            diags_.error(c.range, "'start' may appear only once, at the top of " + std::string(what));
            return false;
          }
          Vec3 p;
          if (!getPoint(c.args[0], p)) return false;
          pts.push_back(p);
          break;
        }
        case CurveCmd::Kind::Curve: {
          Vec3 p[3];
          for (int i = 0; i < 3; ++i)
            if (!getPoint(c.args[i], p[i])) return false;
          pts.insert(pts.end(), {p[0], p[1], p[2]});
          break;
        }
        case CurveCmd::Kind::Smooth: {
          if (pts.size() < 4) {
            diags_.error(c.range, "'smooth' continues a segment, but there is none before it",
                         "begin with 'curve' and use 'smooth' for the segments after it");
            return false;
          }
          Vec3 p[2];
          for (int i = 0; i < 2; ++i)
            if (!getPoint(c.args[i], p[i])) return false;
          Vec3 last = pts.back(), prev = pts[pts.size() - 2];
          smoothJoints.push_back(static_cast<int>((pts.size() - 1) / 3));
          smoothCmds.push_back(&c);
          pts.insert(pts.end(), {2.0 * last - prev, p[0], p[1]});
          break;
        }
        case CurveCmd::Kind::Line: {
          Vec3 p;
          if (!getPoint(c.args[0], p)) return false;
          Vec3 a = pts.back();
          pts.insert(pts.end(), {a + (p - a) / 3.0, a + 2.0 * (p - a) / 3.0, p});
          break;
        }
        case CurveCmd::Kind::Anchor: {
          if (!twoD) {
            diags_.error(c.range, "anchors belong to sections, not paths",
                         "mark a point on a path with a landmark: landmark NAME = at(PATH, POSITION)");
            return false;
          }
          for (const Anchor& a : anchors)
            if (a.name == c.name) {
              Diagnostic& err = diags_.error(c.range, "anchor '" + c.name + "' appears twice in this section");
              err.notes.push_back({Diagnostic::Severity::Note, a.range, "first placed here", {}, {}});
              return false;
            }
          anchors.push_back({c.name, static_cast<int>((pts.size() - 1) / 3), c.range});
          break;
        }
        case CurveCmd::Kind::Translate:
        case CurveCmd::Kind::Rotate:
        case CurveCmd::Kind::Scale:
        case CurveCmd::Kind::Mirror: {
          Mat4 m;
          if (!curveTransform(c, twoD, m)) return false;
          transformPoints(pts, m);
          break;
        }
      }
    }
    return true;
  }

  bool curveTransform(const CurveCmd& c, bool twoD, Mat4& m) {
    const char* f = c.kind == CurveCmd::Kind::Translate ? "translate"
                    : c.kind == CurveCmd::Kind::Rotate  ? "rotate"
                    : c.kind == CurveCmd::Kind::Scale   ? "scale"
                                                        : "mirror";
    std::vector<const Expr*> operands;
    for (const ExprPtr& a : c.args) operands.push_back(a.get());
    return transformMatrix(f, twoD, operands, c.range, m);
  }

  Value evalPath(const Expr& e) {
    std::vector<Vec3> pts;
    std::vector<int> joints;
    std::vector<const CurveCmd*> smoothCmds;
    std::vector<Anchor> anchors;
    if (!curvePoints(*e.curve, pts, joints, smoothCmds, anchors)) return {};
    if (pts.size() < 4) {
      diags_.error(e.range, "a path needs at least one segment",
                   "add 'curve c1, c2, end' or 'line end' after 'start'");
      return {};
    }
    Path p;
    p.range = e.range;
    p.curve.points = std::move(pts);
    p.smoothJoints = joints;
    // A `smooth` joint must stay G1 after the transforms that followed it.
    for (size_t i = 0; i < joints.size(); ++i) {
      const auto& q = p.curve.points;
      size_t j = 3 * static_cast<size_t>(joints[i]);
      Vec3 tin = q[j] - q[j - 1], tout = q[j + 1] - q[j];
      double li = glm::length(tin), lo = glm::length(tout);
      bool g1 = li > 1e-9 && lo > 1e-9 && glm::dot(tin, tout) / (li * lo) > 1 - 1e-9;
      if (!g1)
        diags_.warning(smoothCmds[i]->range, "this 'smooth' join is not tangent-continuous",
                       li <= 1e-9 ? "the segment before it ends with a zero-length tangent: move its "
                                    "second control point off its end point"
                                  : "");
    }
    scene_.paths.push_back(std::move(p));
    Value v;
    v.kind = Value::Kind::Path;
    v.index = static_cast<int>(scene_.paths.size()) - 1;
    return v;
  }

  Value evalSection(const Expr& e) {
    std::vector<Vec3> pts;
    std::vector<int> joints;
    std::vector<const CurveCmd*> smoothCmds;
    std::vector<Anchor> anchors;
    if (!curvePoints(*e.curve, pts, joints, smoothCmds, anchors)) return {};
    int segs = pts.size() < 4 ? 0 : static_cast<int>((pts.size() - 1) / 3);
    if (segs < 2) {
      diags_.error(e.range, "a section needs at least 2 segments, this one has " + std::to_string(segs),
                   "a closed outline needs two or more curves");
      return {};
    }
    double extent = 0;
    for (const Vec3& q : pts) extent = std::max(extent, glm::length(q - pts[0]));
    if (glm::length(pts.back() - pts.front()) > 1e-9 * std::max(1.0, extent)) {
      diags_.error(e.range, "section is not closed: it starts at (" + fmt(pts.front().x) + ", " +
                                fmt(pts.front().y) + ") and ends at (" + fmt(pts.back().x) + ", " +
                                fmt(pts.back().y) + ")",
                   "end the last curve at the start point");
      return {};
    }
    Section s;
    s.range = e.range;
    for (const Vec3& q : pts) s.curve.points.emplace_back(q.x, q.y);
    s.curve.points.back() = s.curve.points.front();
    for (Anchor& a : anchors) a.segment %= segs;
    s.anchors = std::move(anchors);
    scene_.sections.push_back(std::move(s));
    Value v;
    v.kind = Value::Kind::Section;
    v.index = static_cast<int>(scene_.sections.size()) - 1;
    return v;
  }

  // --- sweeps -----------------------------------------------------------------------
  Value evalSweep(const Expr& e) {
    const SweepBody& body = *e.sweep;
    Value pv = eval(*body.path);
    if (!pv.ok()) return {};
    if (pv.kind != Value::Kind::Path) {
      diags_.error(body.path->range, "sweep follows a path, found " + kindName(pv));
      return {};
    }
    Solid s;
    s.kind = Solid::Kind::Sweep;
    s.path = pv.index;
    int nseg = scene_.paths[pv.index].curve.segments();
    std::map<std::string, SourceRange> seen;
    bool ok = true;
    for (const SweepItem& it : body.items) {
      if (diags_.full()) return {};
      if (it.kind != SweepItem::Kind::Key) {
        std::string w = it.kind == SweepItem::Kind::Samples     ? "samples"
                        : it.kind == SweepItem::Kind::Between     ? "between"
                        : it.kind == SweepItem::Kind::Interpolate ? "interpolate"
                        : it.kind == SweepItem::Kind::Frame       ? "frame"
                        : it.kind == SweepItem::Kind::Up          ? "up"
                        : it.capEnd == SweepItem::CapEnd::Start   ? "cap start"
                        : it.capEnd == SweepItem::CapEnd::End     ? "cap end"
                                                                  : "cap";
        auto prev = seen.find(w);
        if (prev != seen.end()) {
          Diagnostic& err = diags_.error(it.range, "'" + w + "' is set twice in this sweep");
          err.notes.push_back({Diagnostic::Severity::Note, prev->second, "first set here", {}, {}});
          ok = false;
          continue;
        }
        seen[w] = it.range;
      }
      switch (it.kind) {
        case SweepItem::Kind::Samples:
          ok &= wholeNumber(*it.value, "samples", kMinSamples, kMaxSamples, s.settings.samples);
          break;
        case SweepItem::Kind::Between:
          ok &= wholeNumber(*it.value, "between", 0, kMaxBetween, s.settings.between);
          break;
        case SweepItem::Kind::Up: {
          Value v = eval(*it.value);
          if (!direction3(v, it.value->range, s.settings.up)) ok = false;
          s.settings.hasUp = true;
          break;
        }
        case SweepItem::Kind::Interpolate:
          if (it.word == "linear") s.settings.interpolation = Interpolation::Linear;
          else if (it.word == "marriott") s.settings.interpolation = Interpolation::Marriott;
          else ok = badWord(it, "interpolation", {"linear", "marriott"});
          break;
        case SweepItem::Kind::Frame:
          if (it.word == "rmf") s.settings.frame = FrameMethod::Rmf;
          else if (it.word == "frenet") s.settings.frame = FrameMethod::Frenet;
          else ok = badWord(it, "frame method", {"rmf", "frenet"});
          break;
        case SweepItem::Kind::Cap: {
          CapStyle c;
          if (it.word == "flat") c = CapStyle::Flat;
          else if (it.word == "round") c = CapStyle::Round;
          else if (it.word == "none") c = CapStyle::None;
          else {
            ok = badWord(it, "cap", {"flat", "round", "none"});
            break;
          }
          double radius = 0;
          if (it.capRadius) {
            if (!number(*it.capRadius, kLength, "a cap's rim radius", radius)) {
              ok = false;
              break;
            }
            if (radius <= 0) {
              diags_.error(it.capRadius->range, "a cap's rim radius must be positive");
              ok = false;
              break;
            }
          }
          if (it.capEnd != SweepItem::CapEnd::End) s.settings.capStart = c, s.settings.capStartRadius = radius;
          if (it.capEnd != SweepItem::CapEnd::Start) s.settings.capEnd = c, s.settings.capEndRadius = radius;
          break;
        }
        case SweepItem::Kind::Key: {
          Key k;
          if (!evalKey(it, nseg, k)) {
            ok = false;
            break;
          }
          if (!s.keys.empty() && k.position <= s.keys.back().position) {
            Diagnostic& err = diags_.error(it.value->range, "key positions must increase: " +
                                                                fmt(k.position) + " comes after " +
                                                                fmt(s.keys.back().position));
            err.notes.push_back({Diagnostic::Severity::Note, s.keys.back().range, "previous key", {}, {}});
            ok = false;
            break;
          }
          s.keys.push_back(k);
          break;
        }
      }
    }
    if (!ok) return {};
    if (s.keys.size() < 2) {
      diags_.error(e.range, "a sweep needs at least two keys, this one has " + std::to_string(s.keys.size()),
                   "add 'key POSITION SECTION' lines: the part runs from the first key to the last");
      return {};
    }
    return addSolid(std::move(s), e.range);
  }

  bool badWord(const SweepItem& it, const char* what, const std::vector<std::string>& choices) {
    std::string list;
    for (size_t i = 0; i < choices.size(); ++i)
      list += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + ("'" + choices[i] + "'");
    std::string near = closestName(it.word, choices);
    diags_.error(it.wordRange, "unknown " + std::string(what) + " '" + it.word + "'; expected " + list,
                 near.empty() ? "" : "did you mean '" + near + "'?");
    return false;
  }

  bool evalKey(const SweepItem& it, int nseg, Key& k) {
    k.range = it.range;
    if (!number(*it.value, kPlain, "a key position", k.position)) return false;
    if (k.position < 0 || k.position > nseg) {
      diags_.error(it.value->range, "key position " + fmt(k.position) + " is outside the path, which has " +
                                        std::to_string(nseg) + " segment" + (nseg == 1 ? "" : "s") +
                                        " (positions 0 to " + std::to_string(nseg) + ")");
      return false;
    }
    splitPosition(k.position, nseg, k.segment, k.u);
    Value sec = eval(*it.section);
    if (!sec.ok()) return false;
    if (sec.kind != Value::Kind::Section) {
      diags_.error(it.section->range, "a key needs a section, found " + kindName(sec));
      return false;
    }
    k.section = sec.index;
    if (it.scale) {
      Value v = eval(*it.scale);
      if (!v.ok()) return false;
      if (v.kind == Value::Kind::Number && v.dim.plain()) {
        k.scale = Vec2(v.num());
      } else if (v.kind == Value::Kind::Vec2 && v.dim.plain()) {
        k.scale = Vec2(v.v);
      } else {
        diags_.error(it.scale->range, "a key's scale is a plain number or a plain (sx, sy), found " +
                                          kindName(v) + (isNumeric(v) && !v.dim.plain() ? " of " + dimName(v.dim) : ""));
        return false;
      }
      if (k.scale.x <= 0 || k.scale.y <= 0) {
        diags_.error(it.scale->range, "a key's scale must be positive");
        return false;
      }
    }
    if (it.twist && !number(*it.twist, kAngle, "a key's twist", k.twist)) return false;
    if (it.offset) {
      Value v = eval(*it.offset);
      if (!point2(v, it.offset->range, k.offset)) return false;
    }
    return true;
  }

  const EvalOptions& opts_;
  Diagnostics& diags_;
  Scene scene_;
  std::map<std::string, Binding> globals_;
  std::map<std::string, const Decl*> rules_;
  std::map<std::string, std::vector<const Decl*>> declared_;
  std::map<std::string, DefineState> defines_;
  std::vector<std::map<std::string, Setting>> settings_;  // one level per import being read
  std::vector<std::unique_ptr<Program>> programs_;
  std::vector<std::string> importStack_;
  std::set<std::string> imported_;
  std::set<std::string> failed_;
  bool outOfMemory_ = false;  // a statement ran out of memory: evaluate no more
  std::vector<std::map<std::string, Value>> locals_;
  std::vector<std::string> ruleStack_;
  std::vector<Diagnostic> ruleTrace_;
  std::vector<std::string> naming_;
  int expansions_ = 0;
  bool expansionReported_ = false;
  int depth_ = 0;
  bool depthReported_ = false;
};

}  // namespace

bool parseDefine(const std::string& arg, Define& out) {
  size_t eq = arg.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  out.name = arg.substr(0, eq);
  out.value = arg.substr(eq + 1);
  return true;
}

Scene evaluateFile(const std::string& path, const EvalOptions& opts, Diagnostics& diags) {
  return Evaluator(opts, diags).run(path, nullptr);
}

Scene evaluateSource(const std::string& path, const std::string& text, const EvalOptions& opts,
                     Diagnostics& diags) {
  return Evaluator(opts, diags).run(path, &text);
}

namespace {

// The product of the transforms that wrap an export's part.
Mat4 exportPlacement(const Scene& scene, const Export& e) {
  Mat4 m(1.0);
  int i = e.solid;
  while (i >= 0 && static_cast<size_t>(i) < scene.solids.size()) {
    const Solid& s = scene.solids[static_cast<size_t>(i)];
    if (s.kind == Solid::Kind::Transform) m = m * s.matrix;
    else if (s.kind != Solid::Kind::Smooth) break;
    i = s.inputs.empty() ? -1 : s.inputs.front();
  }
  return m;
}

}  // namespace

std::map<std::string, Vec3> placedLandmarks(const Scene& scene) {
  Mat4 place = scene.exports.empty() ? Mat4(1.0) : exportPlacement(scene, scene.exports.front());
  std::map<std::string, Vec3> out;
  for (const Landmark& l : scene.landmarks)
    if (l.kind == Landmark::Kind::Point) out[l.name] = Vec3(place * glm::dvec4(l.point, 1.0));
  return out;
}

}  // namespace pinna
