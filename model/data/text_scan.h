#pragma once
// Line and token scanning shared by the BVH, ASF, AMC and index readers. Every error it raises
// is a ParseError "name:line: problem".
#include <optional>
#include <string>
#include <string_view>

namespace motion {

// Throws ParseError for an empty file or one with bytes no text file has (NUL, most control bytes).
void check_text(std::string_view text, const std::string& name);
// Reads a whole file; NotFound when it cannot be opened.
std::string read_file(const std::string& path);

// Parses a complete token as a finite double (any strtod syntax, leading '+' allowed).
std::optional<double> parse_double(std::string_view token);
// Like parse_double but also accepts inf/-inf (limits in ASF files).
std::optional<double> parse_double_or_inf(std::string_view token);
std::optional<long long> parse_int(std::string_view token);

// Splits a line at spaces, tabs and the given extra separators.
class Tokens {
 public:
  explicit Tokens(std::string_view line, std::string_view separators = "") : rest_(line), seps_(separators) {}
  bool next(std::string_view& token);
  std::string_view rest() const { return rest_; }  // the unread part

 private:
  bool is_sep(char c) const;
  std::string_view rest_, seps_;
};

// Walks a text line by line, counting lines from 1.
class Lines {
 public:
  Lines(std::string_view text, std::string name) : text_(text), name_(std::move(name)) {}
  bool next(std::string_view& line);       // line without its end-of-line characters
  bool next_nonblank(std::string_view& line);
  int line_no() const { return line_; }
  size_t remaining() const { return text_.size() - pos_; }
  const std::string& name() const { return name_; }
  [[noreturn]] void fail(const std::string& problem) const;  // at the current line
  [[noreturn]] void fail_at(int line, const std::string& problem) const;

 private:
  std::string_view text_;
  std::string name_;
  size_t pos_ = 0;
  int line_ = 0;
};

std::string_view trim(std::string_view s);

}  // namespace motion
