// Little-endian binary files read with byte offsets in every error
// ("FILE: byte N: what"), as ParseError. x86 and ARM hosts are little-endian,
// and so are the formats that use this (COLMAP .bin, mvg binary features).
#pragma once

#include <cmath>
#include <cstring>
#include <string>

#include "lib/util/atomic_file.h"
#include "lib/util/text.h"

namespace mvg {

class BinaryReader {
 public:
  explicit BinaryReader(const std::string& path) : path_(path) {
    std::string error;
    if (!ReadFileToString(path, &data_, &error)) throw ParseError(error);
  }
  template <typename T>
  T Read(const char* what) {
    if (offset_ + sizeof(T) > data_.size()) {
      Fail(std::string("truncated file, expected ") + what);
    }
    T value;
    std::memcpy(&value, data_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  double ReadFinite(const char* what) {
    const size_t at = offset_;
    const double value = Read<double>(what);
    if (!std::isfinite(value)) {
      offset_ = at;
      Fail(std::string(what) + " is not finite: " + FormatDouble(value));
    }
    return value;
  }
  std::string ReadString(const char* what) {
    const size_t end = data_.find('\0', offset_);
    if (end == std::string::npos) Fail(std::string("truncated file, expected ") + what);
    std::string s = data_.substr(offset_, end - offset_);
    offset_ = end + 1;
    return s;
  }
  // A count is checked against the bytes left, so a corrupt count fails fast
  // instead of allocating terabytes.
  uint64_t ReadCount(const char* what, size_t min_bytes_each) {
    const size_t at = offset_;
    const uint64_t n = Read<uint64_t>(what);
    if (min_bytes_each > 0 && n > (data_.size() - offset_) / min_bytes_each) {
      offset_ = at;
      Fail(std::string(what) + " " + std::to_string(n) + " exceeds what the file holds");
    }
    return n;
  }
  // Fails unless n records of at least min_bytes_each bytes fit in what is
  // left of the file: for counts whose record size is known only after more
  // header fields were read.
  void CheckCount(uint64_t n, size_t min_bytes_each, const char* what) const {
    if (min_bytes_each > 0 && n > (data_.size() - offset_) / min_bytes_each) {
      Fail(std::string(what) + " " + std::to_string(n) + " exceeds what the file holds");
    }
  }
  std::string ReadBytes(size_t n, const char* what) {
    if (n > data_.size() - offset_) Fail(std::string("truncated file, expected ") + what);
    std::string bytes = data_.substr(offset_, n);
    offset_ += n;
    return bytes;
  }
  void ExpectMagic(const char* magic) {
    if (ReadBytes(8, "magic") != std::string(magic, 8)) Fail("bad magic");
  }
  void ExpectEnd() {
    if (!AtEnd()) Fail("trailing bytes");
  }
  bool AtEnd() const { return offset_ == data_.size(); }
  [[noreturn]] void Fail(const std::string& what) const {
    throw ParseError(path_ + ": byte " + std::to_string(offset_) + ": " + what);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string data_;
  size_t offset_ = 0;
};

}  // namespace mvg
