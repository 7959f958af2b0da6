#include "pinna/diagnostics.hpp"

#include <algorithm>
#include <sstream>

namespace pinna {

SourceFile::SourceFile(std::string path, std::string text)
    : path_(std::move(path)), text_(std::move(text)) {
  lineStarts_.push_back(0);
  for (size_t i = 0; i < text_.size(); ++i)
    if (text_[i] == '\n') lineStarts_.push_back(i + 1);
}

void SourceFile::lineCol(size_t offset, uint32_t& line, uint32_t& col) const {
  auto it = std::upper_bound(lineStarts_.begin(), lineStarts_.end(), offset);
  size_t idx = static_cast<size_t>(it - lineStarts_.begin()) - 1;
  line = static_cast<uint32_t>(idx + 1);
  col = static_cast<uint32_t>(offset - lineStarts_[idx] + 1);
}

std::string_view SourceFile::line(uint32_t line) const {
  if (line == 0 || line > lineStarts_.size()) return {};
  size_t b = lineStarts_[line - 1];
  size_t e = line < lineStarts_.size() ? lineStarts_[line] - 1 : text_.size();
  if (e > b && text_[e - 1] == '\r') --e;
  return std::string_view(text_).substr(b, e - b);
}

void Diagnostics::add(Diagnostic d) {
  if (d.severity == Diagnostic::Severity::Warning && warningsAsErrors_)
    d.severity = Diagnostic::Severity::Error;
  if (d.severity == Diagnostic::Severity::Error) {
    if (errors_ >= maxErrors_) {
      ++errors_;
      return;
    }
    ++errors_;
  } else if (d.severity == Diagnostic::Severity::Warning) {
    ++warnings_;
  }
  for (auto it = context_.rbegin(); it != context_.rend(); ++it) d.notes.push_back(*it);
  list_.push_back(std::move(d));
}

Diagnostic& Diagnostics::error(const SourceRange& r, std::string message, std::string hint) {
  size_t before = list_.size();
  add(Diagnostic{Diagnostic::Severity::Error, r, std::move(message), std::move(hint), {}});
  if (list_.size() == before) return dropped_ = Diagnostic{};
  return list_.back();
}

Diagnostic& Diagnostics::internalError(const SourceRange& r, std::string message, std::string hint) {
  ++internal_;
  return error(r, std::move(message), std::move(hint));
}

void Diagnostics::append(const Diagnostics& other) {
  size_t listed = 0;
  for (const Diagnostic& d : other.list_) {
    listed += d.severity == Diagnostic::Severity::Error;
    if (d.severity == Diagnostic::Severity::Error && errors_ >= maxErrors_) {
      ++errors_;
      continue;
    }
    errors_ += d.severity == Diagnostic::Severity::Error;
    warnings_ += d.severity == Diagnostic::Severity::Warning;
    list_.push_back(d);
  }
  errors_ += other.errors_ - listed;  // the errors it counted but dropped
  internal_ += other.internal_;
}

Diagnostic& Diagnostics::warning(const SourceRange& r, std::string message, std::string hint) {
  size_t before = list_.size();
  add(Diagnostic{Diagnostic::Severity::Warning, r, std::move(message), std::move(hint), {}});
  if (list_.size() == before) return dropped_ = Diagnostic{};
  return list_.back();
}

namespace {

const char* severityName(Diagnostic::Severity s) {
  switch (s) {
    case Diagnostic::Severity::Error: return "error";
    case Diagnostic::Severity::Warning: return "warning";
    case Diagnostic::Severity::Note: return "note";
  }
  return "error";
}

// Printable form of a source line: control bytes become '?', long lines are cut.
std::string printable(std::string_view s, size_t maxLen) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < maxLen; ++i) {
    unsigned char c = static_cast<unsigned char>(s[i]);
    out.push_back(c == '\t' ? ' ' : (c < 0x20 || c == 0x7f ? '?' : static_cast<char>(c)));
  }
  return out;
}

void formatOne(std::ostringstream& os, const Diagnostic& d, bool withSource, bool brief) {
  const SourceRange& r = d.range;
  if (!brief && r.file) os << r.file->path() << ':';
  if (r.known()) os << r.begin.line << ':' << r.begin.col << ": ";
  else if (!brief && r.file) os << ' ';
  os << severityName(d.severity) << ": " << d.message << '\n';
  if (brief) {
    if (!d.hint.empty()) os << "  hint: " << d.hint << '\n';
    for (const Diagnostic& n : d.notes) formatOne(os, n, false, true);
    return;
  }
  if (withSource && r.known()) {
    constexpr size_t kMaxShown = 160;
    std::string_view text = r.file->line(r.begin.line);
    os << "  " << printable(text, kMaxShown) << '\n';
    size_t col = r.begin.col - 1;
    if (col <= kMaxShown) {
      size_t endCol = (r.end.line == r.begin.line && r.end.col > r.begin.col)
                          ? r.end.col - 1
                          : std::max(col + 1, std::min<size_t>(text.size(), col + 1));
      endCol = std::min(endCol, kMaxShown);
      os << "  " << std::string(col, ' ') << '^';
      if (endCol > col + 1) os << std::string(endCol - col - 1, '~');
      os << '\n';
    }
  }
  if (!d.hint.empty()) os << "  hint: " << d.hint << '\n';
  for (const Diagnostic& n : d.notes) formatOne(os, n, withSource, false);
}

}  // namespace

std::string Diagnostics::format(bool withSourceLines) const {
  std::ostringstream os;
  for (const Diagnostic& d : list_) formatOne(os, d, withSourceLines, false);
  if (errors_ > maxErrors_)
    os << "error: too many errors (" << errors_ << "); only the first " << maxErrors_
       << " are shown\n";
  return os.str();
}

std::string Diagnostics::formatBrief() const {
  std::ostringstream os;
  for (const Diagnostic& d : list_) formatOne(os, d, false, true);
  return os.str();
}

std::string closestName(std::string_view name, const std::vector<std::string>& candidates) {
  auto distance = [](std::string_view a, std::string_view b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
      cur[0] = i;
      for (size_t j = 1; j <= b.size(); ++j)
        cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
      std::swap(prev, cur);
    }
    return prev[b.size()];
  };
  if (name.size() > 64) return {};
  std::string best;
  size_t bestD = SIZE_MAX;
  for (const std::string& c : candidates) {
    if (c.size() > 64) continue;
    size_t d = distance(name, c);
    if (d < bestD || (d == bestD && c < best)) bestD = d, best = c;
  }
  // Two edits are a plausible typo when the first letter is right ("prm").
  size_t allowed = std::max<size_t>(!best.empty() && !name.empty() && best[0] == name[0] ? 2 : 1,
                                    name.size() / 3);
  return bestD <= allowed && bestD < std::max(name.size(), best.size()) ? best : std::string{};
}

}  // namespace pinna
