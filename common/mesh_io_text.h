// Internal to mesh_io: a cursor over an in-memory text file for the OBJ, ASCII PLY and ASCII STL
// parsers. It splits tokens on blanks, tracks the line number for error messages and parses
// numbers with std::from_chars (exact, locale-free, no allocation).
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <system_error>

namespace pm::mesh_io {

class TextCursor {
 public:
  // line_continuation: a backslash that ends a line joins the next line to it (OBJ).
  explicit TextCursor(std::string_view text, size_t first_line = 1, bool line_continuation = false)
      : text_(text), line_(first_line), continuation_(line_continuation) {}

  bool at_end() const { return pos_ >= text_.size(); }
  size_t line() const { return line_; }
  size_t offset() const { return pos_; }  // bytes consumed
  std::string line_prefix() const {
    std::string s = "line ";  // not "line " + to_string(): GCC 12 warns falsely (-Wrestrict)
    s += std::to_string(line_);
    return s;
  }

  // Next token on the current line, or "" at the end of the line.
  std::string_view token() {
    skip_blanks();
    const size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_]) && !continues_at(pos_)) ++pos_;
    return text_.substr(start, pos_ - start);
  }

  // Next token, crossing line ends (ASCII PLY lets an element span lines), or "" at the end.
  std::string_view token_any_line() {
    for (;;) {
      skip_blanks();
      if (pos_ >= text_.size() || text_[pos_] != '\n') break;
      ++pos_;
      ++line_;
    }
    return token();
  }

  // Skips the rest of the current line (continuations included), including its newline.
  void next_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') {
      if (continues_at(pos_)) {
        skip_blanks();  // crosses the joined line end
      } else {
        ++pos_;
      }
    }
    if (pos_ < text_.size()) {
      ++pos_;
      ++line_;
    }
  }

 private:
  static bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
  }
  void skip_blanks() {
    for (;;) {
      while (pos_ < text_.size() && is_space(text_[pos_]) && text_[pos_] != '\n') ++pos_;
      if (!continues_at(pos_)) return;
      // Past the backslash, the blanks after it and the newline: the next line goes on this one.
      pos_ = text_.find('\n', pos_);
      if (pos_ == std::string_view::npos) {
        pos_ = text_.size();
        return;
      }
      ++pos_;
      ++line_;
    }
  }
  // Whether a line continuation starts at p: a backslash with only blanks after it on its line.
  bool continues_at(size_t p) const {
    if (!continuation_ || p >= text_.size() || text_[p] != '\\') return false;
    for (++p; p < text_.size() && text_[p] != '\n'; ++p) {
      if (!is_space(text_[p])) return false;
    }
    return true;
  }

  std::string_view text_;
  size_t pos_ = 0;
  size_t line_;
  bool continuation_;
};

// Parses a whole token as a number; false if the token is not exactly one number. Accepts a
// leading '+', which from_chars does not. "nan"/"inf" parse, so the caller's finiteness check
// names the vertex.
template <typename T>
bool parse_number(std::string_view token, T* out) {
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *out);
  return ec == std::errc() && ptr == end;
}

// Quotes a token for an error message, cut short so a hostile file cannot flood the log.
inline std::string quote(std::string_view token) {
  constexpr size_t kMaxShown = 40;
  std::string s = "'";
  s += token.substr(0, kMaxShown);
  s += token.size() > kMaxShown ? "...'" : "'";
  return s;
}

}  // namespace pm::mesh_io
