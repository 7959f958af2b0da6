// Lexer: rule `token` of grammar/ear.ebnf.
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <string>

#include "pinna/grammar.hpp"

namespace pinna {

const char* unitName(Unit u) {
  switch (u) {
    case Unit::None: return "";
    case Unit::Mm: return "mm";
    case Unit::Cm: return "cm";
    case Unit::Deg: return "deg";
    case Unit::Rad: return "rad";
  }
  return "";
}

namespace {

bool isIdentStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool isIdentChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
bool isDigit(char c) { return c >= '0' && c <= '9'; }

class Lexer {
 public:
  Lexer(const std::shared_ptr<const SourceFile>& file, Diagnostics& diags)
      : file_(file), text_(file->text()), diags_(diags) {}

  std::vector<Token> run() {
    std::vector<Token> out;
    bool lineStart = true;
    while (true) {
      lineStart = skipSpace(lineStart);
      if (diags_.full()) pos_ = text_.size();
      size_t begin = pos_;
      Token t;
      t.lineStart = lineStart;
      lineStart = false;
      if (pos_ >= text_.size()) {
        t.kind = Token::Kind::End;
        t.range = range(begin, begin);
        out.push_back(std::move(t));
        return out;
      }
      char c = text_[pos_];
      if (isIdentStart(c)) {
        while (pos_ < text_.size() && isIdentChar(text_[pos_])) ++pos_;
        t.kind = Token::Kind::Ident;
        t.text = text_.substr(begin, pos_ - begin);
        t.range = range(begin, pos_);
        if (t.text.size() > kMaxIdentifierLength) {
          diags_.error(t.range, "identifier is longer than " +
                                    std::to_string(kMaxIdentifierLength) + " characters");
          t.text.resize(kMaxIdentifierLength);
        }
      } else if (isDigit(c) || (c == '.' && pos_ + 1 < text_.size() && isDigit(text_[pos_ + 1]))) {
        lexNumber(t, begin);
      } else if (c == '"') {
        lexString(t, begin);
      } else {
        ++pos_;
        t.range = range(begin, pos_);
        switch (c) {
          case '(': t.kind = Token::Kind::LParen; break;
          case ')': t.kind = Token::Kind::RParen; break;
          case '{': t.kind = Token::Kind::LBrace; break;
          case '}': t.kind = Token::Kind::RBrace; break;
          case ',': t.kind = Token::Kind::Comma; break;
          case ':': t.kind = Token::Kind::Colon; break;
          case '=': t.kind = Token::Kind::Equals; break;
          case '+': t.kind = Token::Kind::Plus; break;
          case '-': t.kind = Token::Kind::Minus; break;
          case '*': t.kind = Token::Kind::Star; break;
          case '/': t.kind = Token::Kind::Slash; break;
          case '^': t.kind = Token::Kind::Caret; break;
          default: {
            unsigned char u = static_cast<unsigned char>(c);
            std::string shown;
            if (u >= 0x21 && u < 0x7f) {
              shown = std::string("'") + c + "'";
            } else {
              static const char* hex = "0123456789abcdef";
              shown = std::string("byte 0x") + hex[u >> 4] + hex[u & 15];
            }
            diags_.error(t.range, "unexpected character " + shown);
            // Skip the rest of a run of junk so binary input gives few errors.
            while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_])) &&
                   !isIdentStart(text_[pos_]) && !isDigit(text_[pos_]) &&
                   std::string("(){},:=+-*/^\"#").find(text_[pos_]) == std::string::npos)
              ++pos_;
            continue;
          }
        }
      }
      out.push_back(std::move(t));
    }
  }

 private:
  SourceRange range(size_t b, size_t e) const {
    SourceRange r;
    r.file = file_;
    file_->lineCol(b, r.begin.line, r.begin.col);
    file_->lineCol(e, r.end.line, r.end.col);
    return r;
  }

  // Skips blanks and comments; returns whether a newline was crossed.
  bool skipSpace(bool lineStart) {
    while (pos_ < text_.size()) {
      char c = text_[pos_];
      if (c == '\n') {
        lineStart = true;
        ++pos_;
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++pos_;
      } else if (c == '#') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      } else if (c == '/' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '*') {
        size_t begin = pos_;
        size_t close = text_.find("*/", pos_ + 2);
        if (close == std::string::npos) {
          diags_.error(range(begin, begin + 2), "unterminated comment",
                       "a comment that starts with '/*' must end with '*/'");
          pos_ = text_.size();
        } else {
          for (size_t i = pos_; i < close; ++i)
            if (text_[i] == '\n') lineStart = true;
          pos_ = close + 2;
        }
      } else {
        break;
      }
    }
    return lineStart;
  }

  void lexNumber(Token& t, size_t begin) {
    while (pos_ < text_.size() && isDigit(text_[pos_])) ++pos_;
    if (pos_ < text_.size() && text_[pos_] == '.') {
      ++pos_;
      while (pos_ < text_.size() && isDigit(text_[pos_])) ++pos_;
    }
    if (pos_ < text_.size() && (text_[pos_] == 'e' || text_[pos_] == 'E')) {
      size_t save = pos_;
      ++pos_;
      if (pos_ < text_.size() && (text_[pos_] == '+' || text_[pos_] == '-')) ++pos_;
      if (pos_ < text_.size() && isDigit(text_[pos_])) {
        while (pos_ < text_.size() && isDigit(text_[pos_])) ++pos_;
      } else {
        pos_ = save;  // `2e` is the number 2 followed by an identifier
      }
    }
    t.kind = Token::Kind::Number;
    t.range = range(begin, pos_);
    size_t len = pos_ - begin;
    if (len > kMaxNumberLength) {
      diags_.error(t.range, "number literal is longer than " + std::to_string(kMaxNumberLength) +
                                " characters");
      t.number = 0;
      return;
    }
    std::string lit = text_.substr(begin, len);
    t.number = std::strtod(lit.c_str(), nullptr);
    if (!std::isfinite(t.number)) {
      diags_.error(t.range, "number " + lit + " is out of range",
                   "numbers must be finite and below about 1.8e308");
      t.number = 0;
    }
  }

  // A string runs to its closing quote; an unterminated one is reported and
  // ends at the line's end, so the parser sees a string all the same.
  void lexString(Token& t, size_t begin) {
    ++pos_;
    std::string s;
    while (pos_ < text_.size() && text_[pos_] != '"' && text_[pos_] != '\n') {
      if (text_[pos_] == '\\' && pos_ + 1 < text_.size() &&
          (text_[pos_ + 1] == '"' || text_[pos_ + 1] == '\\'))
        ++pos_;
      s.push_back(text_[pos_++]);
    }
    if (pos_ >= text_.size() || text_[pos_] != '"') {
      diags_.error(range(begin, pos_), "unterminated string", "close it with '\"' on the same line");
    } else {
      ++pos_;
    }
    t.kind = Token::Kind::String;
    t.text = std::move(s);
    t.range = range(begin, pos_);
  }

  std::shared_ptr<const SourceFile> file_;
  const std::string& text_;
  Diagnostics& diags_;
  size_t pos_ = 0;
};

}  // namespace

std::vector<Token> lex(const std::shared_ptr<const SourceFile>& file, Diagnostics& diags) {
  return Lexer(file, diags).run();
}

}  // namespace pinna
