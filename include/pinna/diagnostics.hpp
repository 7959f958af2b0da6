// pinna — source text and diagnostics shared by every stage.
//
// Consumes: file contents. Produces: SourceRange values that every later stage
// carries, and Diagnostic values collected in a Diagnostics sink, printed for
// people as `file:line:col: error: message`, the source line and a caret.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace pinna {

/// One loaded source file. Immutable once made; shared by every range into it.
class SourceFile {
 public:
  SourceFile(std::string path, std::string text);
  const std::string& path() const { return path_; }
  const std::string& text() const { return text_; }
  /// 1-based line and column (in bytes) of a byte offset.
  void lineCol(size_t offset, uint32_t& line, uint32_t& col) const;
  /// The text of 1-based line `line`, without its newline.
  std::string_view line(uint32_t line) const;

 private:
  std::string path_;
  std::string text_;
  std::vector<size_t> lineStarts_;
};

struct SourceLoc {
  uint32_t line = 0, col = 0;  // 1-based; 0 = unknown
};

/// A half-open range [begin, end) in one file.
struct SourceRange {
  std::shared_ptr<const SourceFile> file;
  SourceLoc begin, end;
  bool known() const { return file && begin.line != 0; }
};

struct Diagnostic {
  enum class Severity { Error, Warning, Note };
  Severity severity = Severity::Error;
  SourceRange range;
  std::string message;            // lower case, no final period
  std::string hint;               // optional "did you mean ..." or advice
  std::vector<Diagnostic> notes;  // e.g. "in rule 'crus' expanded here"
};

/// Collects diagnostics. Errors beyond `maxErrors` are counted but dropped;
/// `full()` tells a stage it may stop early.
class Diagnostics {
 public:
  explicit Diagnostics(size_t maxErrors = 50) : maxErrors_(maxErrors) {}

  void add(Diagnostic d);
  Diagnostic& error(const SourceRange& r, std::string message, std::string hint = {});
  Diagnostic& warning(const SourceRange& r, std::string message, std::string hint = {});
  /// An error that is pinna's fault, not the script's (a library threw, memory
  /// ran out): reported like any error, and the command exits with status 3.
  Diagnostic& internalError(const SourceRange& r, std::string message, std::string hint = {});
  /// Appends everything `other` collected, in its order.
  void append(const Diagnostics& other);

  /// Context notes (rule expansions, imports) appended to every later diagnostic.
  void pushContext(Diagnostic note) { context_.push_back(std::move(note)); }
  void popContext() { context_.pop_back(); }

  /// Turns every warning added from now on into an error (`--strict`).
  void setWarningsAsErrors(bool on) { warningsAsErrors_ = on; }

  size_t errorCount() const { return errors_; }
  size_t warningCount() const { return warnings_; }
  bool hasErrors() const { return errors_ > 0; }
  bool hasInternalErrors() const { return internal_ > 0; }
  bool full() const { return errors_ >= maxErrors_; }
  const std::vector<Diagnostic>& all() const { return list_; }

  /// Writes every diagnostic for people: location, severity, message, the
  /// source line with a caret under the range, hint and notes.
  std::string format(bool withSourceLines = true) const;
  /// One line per diagnostic and note: `LINE:COL: severity: message`, no file
  /// name and no source lines. The form the golden tests compare.
  std::string formatBrief() const;

 private:
  std::vector<Diagnostic> list_;
  std::vector<Diagnostic> context_;
  size_t errors_ = 0, warnings_ = 0, internal_ = 0, maxErrors_;
  bool warningsAsErrors_ = false;
  Diagnostic dropped_;  // returned when the cap is reached
};

/// "did you mean 'x'?" support: the closest of `candidates` to `name` by edit
/// distance, or empty if none is close enough to be a plausible typo.
std::string closestName(std::string_view name, const std::vector<std::string>& candidates);

}  // namespace pinna
