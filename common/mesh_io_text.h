// Internal to mesh_io: a cursor over an in-memory text file for the OBJ, ASCII PLY and ASCII STL
// parsers. It splits tokens on blanks, tracks the line number for error messages and parses
// numbers with std::from_chars (exact, locale-free, no allocation).
//
// A line ends at "\n", "\r\n" or a lone "\r": old Mac tools write CR-only files, and files
// edited on several systems mix the three. "\r\r\n" is two line ends, as editors show it.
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

  // Next token, crossing line ends (ASCII PLY lets an element span lines, ASCII STL may put
  // everything on one line or split it anywhere), or "" at the end of the text. At the end the
  // cursor stays on the last line that holds a token, so an error there names that line.
  std::string_view token_any_line() {
    const size_t pos = pos_, line = line_;
    for (;;) {
      skip_blanks();
      if (!at_line_end(pos_)) break;
      skip_line_end();
    }
    if (pos_ >= text_.size()) {
      pos_ = pos;
      line_ = line;
      skip_blanks();
      return {};
    }
    return token();
  }

  // Skips the rest of the current line (continuations included), including its line end.
  void next_line() {
    while (pos_ < text_.size() && !at_line_end(pos_)) {
      if (continues_at(pos_)) {
        skip_blanks();  // crosses the joined line end
      } else {
        ++pos_;
      }
    }
    skip_line_end();
  }

 private:
  static bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
  }
  bool at_line_end(size_t p) const {
    return p < text_.size() && (text_[p] == '\n' || text_[p] == '\r');
  }
  // Consumes one line end ("\r\n" counts once), if the cursor is on one.
  void skip_line_end() {
    if (!at_line_end(pos_)) return;
    if (text_[pos_] == '\r' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '\n') ++pos_;
    ++pos_;
    ++line_;
  }
  void skip_blanks() {
    for (;;) {
      while (pos_ < text_.size() && is_space(text_[pos_]) && !at_line_end(pos_)) ++pos_;
      if (!continues_at(pos_)) return;
      // Past the backslash, the blanks after it and the line end: the next line goes on this one.
      for (++pos_; pos_ < text_.size() && !at_line_end(pos_);) ++pos_;
      skip_line_end();
    }
  }
  // Whether a line continuation starts at p: a backslash with only blanks after it on its line.
  bool continues_at(size_t p) const {
    if (!continuation_ || p >= text_.size() || text_[p] != '\\') return false;
    for (++p; p < text_.size() && !at_line_end(p); ++p) {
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

// Quotes a token for an error message, cut short so a hostile file cannot flood the log, with
// control and non-ASCII bytes as \xNN so that none reaches a terminal raw.
inline std::string quote(std::string_view token) {
  constexpr size_t kMaxShown = 40;
  constexpr char kHex[] = "0123456789abcdef";
  std::string s = "'";
  for (const char c : token.substr(0, kMaxShown)) {
    const auto b = static_cast<unsigned char>(c);
    if (b >= 0x20 && b < 0x7f) {
      s += c;
    } else {
      s += "\\x";
      s += kHex[b >> 4];
      s += kHex[b & 15];
    }
  }
  s += token.size() > kMaxShown ? "...'" : "'";
  return s;
}

}  // namespace pm::mesh_io
