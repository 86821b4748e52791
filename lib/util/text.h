// Strict parsing of text files with FILE:LINE error messages.
//
// Readers throw ParseError internally and catch it at their public boundary,
// turning it into an error value (STYLE.md: lib reports data failures as values).
#pragma once

#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace mvg {

class ParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads a text file line by line, skipping blank lines and '#' comments,
// splitting on whitespace, and formatting errors as "FILE:LINE: what".
class TextReader {
 public:
  // Throws ParseError if the file cannot be opened.
  explicit TextReader(const std::string& path);

  // Next non-comment, non-blank line split into tokens; false at end of file.
  bool NextTokens(std::vector<std::string>* tokens);
  // Like NextTokens, but a missing line is an error ("expected WHAT").
  void ExpectTokens(std::vector<std::string>* tokens, const std::string& what);
  // The next raw line (comments included); false at end of file.
  bool NextRawLine(std::string* line);

  [[noreturn]] void Fail(const std::string& what) const;
  // Fails unless n records of at least min_bytes_each bytes fit in the
  // file, so that a header's count cannot drive an allocation beyond what
  // the file could hold (a BAL header claiming 2^32 points, #16).
  void CheckCount(uint64_t n, uint64_t min_bytes_each, const std::string& what) const;
  const std::string& path() const { return path_; }
  int line_number() const { return line_number_; }

  // Strict conversions: the whole token must be a number; doubles must be
  // finite. Errors name the field and its value.
  double ToDouble(const std::string& token, const char* field) const;
  int64_t ToInt(const std::string& token, const char* field) const;
  uint64_t ToUint(const std::string& token, const char* field) const;

 private:
  std::string path_;
  std::ifstream stream_;
  int line_number_ = 0;
  uint64_t file_size_ = 0;
};

// "%.17g": enough digits that every double reads back bit-identical.
std::string FormatDouble(double value);

// Splits on whitespace.
std::vector<std::string> SplitWhitespace(const std::string& line);

}  // namespace mvg
