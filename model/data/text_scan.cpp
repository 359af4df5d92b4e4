#include "model/data/text_scan.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "model/data/error.h"

namespace motion {

void check_text(std::string_view text, const std::string& name) {
  if (trim(text).empty()) throw ParseError(name + ":1: empty file");
  int line = 1;
  for (unsigned char c : text) {
    if (c == '\n') ++line;
    else if (c < 0x20 && c != '\t' && c != '\r' && c != '\f' && c != '\v') {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      throw ParseError(name + ":" + std::to_string(line) + ": binary data (byte " + hex + "), not a text file");
    }
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw NotFound(path + ": cannot open file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<double> parse_double_or_inf(std::string_view token) {
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  if (token.empty() || token[0] == '+') return std::nullopt;
  double v = 0;
  const char* end = token.data() + token.size();
  auto [p, ec] = std::from_chars(token.data(), end, v);
  if (ec != std::errc() || p != end || std::isnan(v)) return std::nullopt;
  return v;
}

std::optional<double> parse_double(std::string_view token) {
  auto v = parse_double_or_inf(token);
  if (v && !std::isfinite(*v)) return std::nullopt;
  return v;
}

std::optional<long long> parse_int(std::string_view token) {
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  long long v = 0;
  const char* end = token.data() + token.size();
  auto [p, ec] = std::from_chars(token.data(), end, v);
  if (token.empty() || ec != std::errc() || p != end) return std::nullopt;
  return v;
}

bool Tokens::is_sep(char c) const {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v' || seps_.find(c) != std::string_view::npos;
}

bool Tokens::next(std::string_view& token) {
  size_t i = 0;
  while (i < rest_.size() && is_sep(rest_[i])) ++i;
  size_t j = i;
  while (j < rest_.size() && !is_sep(rest_[j])) ++j;
  token = rest_.substr(i, j - i);
  rest_.remove_prefix(j);
  return !token.empty();
}

bool Lines::next(std::string_view& line) {
  if (pos_ >= text_.size()) return false;
  size_t end = text_.find('\n', pos_);
  if (end == std::string_view::npos) end = text_.size();
  line = text_.substr(pos_, end - pos_);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  pos_ = end + 1;
  ++line_;
  return true;
}

bool Lines::next_nonblank(std::string_view& line) {
  while (next(line))
    if (!trim(line).empty()) return true;
  return false;
}

void Lines::fail(const std::string& problem) const { fail_at(line_ == 0 ? 1 : line_, problem); }

void Lines::fail_at(int line, const std::string& problem) const {
  throw ParseError(name_ + ":" + std::to_string(line) + ": " + problem);
}

std::string_view trim(std::string_view s) {
  const char* ws = " \t\r\n\f\v";
  const size_t b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(ws) - b + 1);
}

}  // namespace motion
