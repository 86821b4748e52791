#include "lib/util/text.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "lib/util/atomic_file.h"

namespace mvg {

TextReader::TextReader(const std::string& path) : path_(path), stream_(path) {
  NoteInputFile(path);
  if (!stream_) throw ParseError("cannot open " + path + ": " + std::strerror(errno));
  stream_.seekg(0, std::ios::end);
  const std::streamoff size = stream_.tellg();
  file_size_ = size > 0 ? static_cast<uint64_t>(size) : 0;
  stream_.seekg(0, std::ios::beg);
}

void TextReader::CheckCount(uint64_t n, uint64_t min_bytes_each, const std::string& what) const {
  if (min_bytes_each > 0 && n > file_size_ / min_bytes_each) {
    Fail(what + " " + std::to_string(n) + " exceeds what the file holds (" + std::to_string(file_size_) + " bytes)");
  }
}

bool TextReader::NextRawLine(std::string* line) {
  if (!std::getline(stream_, *line)) return false;
  ++line_number_;
  if (!line->empty() && line->back() == '\r') line->pop_back();
  return true;
}

bool TextReader::NextTokens(std::vector<std::string>* tokens) {
  std::string line;
  while (NextRawLine(&line)) {
    // The separators of SplitWhitespace: a line of only '\r's is blank too
    // (found by fuzz_matches: it gave an empty token list to read [0] of).
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    *tokens = SplitWhitespace(line);
    return true;
  }
  return false;
}

void TextReader::ExpectTokens(std::vector<std::string>* tokens, const std::string& what) {
  if (!NextTokens(tokens)) {
    ++line_number_;
    Fail("unexpected end of file, expected " + what);
  }
}

void TextReader::Fail(const std::string& what) const {
  throw ParseError(path_ + ":" + std::to_string(line_number_) + ": " + what);
}

double TextReader::ToDouble(const std::string& token, const char* field) const {
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(token.c_str(), &end);
  if (token.empty() || end != token.c_str() + token.size()) {
    Fail(std::string(field) + " is not a number: '" + token + "'");
  }
  if (!std::isfinite(value)) Fail(std::string(field) + " is not finite: '" + token + "'");
  return value;
}

int64_t TextReader::ToInt(const std::string& token, const char* field) const {
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(token.c_str(), &end, 10);
  if (token.empty() || end != token.c_str() + token.size() || errno == ERANGE) {
    Fail(std::string(field) + " is not an integer: '" + token + "'");
  }
  return value;
}

uint64_t TextReader::ToUint(const std::string& token, const char* field) const {
  if (!token.empty() && token[0] == '-') {
    Fail(std::string(field) + " must not be negative: '" + token + "'");
  }
  char* end = nullptr;
  errno = 0;
  const unsigned long long value = std::strtoull(token.c_str(), &end, 10);
  if (token.empty() || end != token.c_str() + token.size() || errno == ERANGE) {
    Fail(std::string(field) + " is not a non-negative integer: '" + token + "'");
  }
  return value;
}

std::string FormatDouble(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  return buffer;
}

std::vector<std::string> SplitWhitespace(const std::string& line) {
  std::vector<std::string> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    if (i >= line.size()) break;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    tokens.push_back(line.substr(i, j - i));
    i = j;
  }
  return tokens;
}

}  // namespace mvg
