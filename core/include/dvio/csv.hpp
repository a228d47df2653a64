// Minimal CSV reader for the dataset format (PRODUCT.md §5): header line, '#' comments, numeric
// fields, empty or "nan" fields as NaN.  Every error names the file, line and column.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "dvio/error.hpp"

namespace dvio {

class CsvReader {
 public:
  /// Opens `path` and checks that the header has the `expected` columns (in order).
  CsvReader(const std::string& path, const std::vector<std::string>& expected) : path_(path), in_(path) {
    if (!in_) throw InputError(path + ": cannot open the file.");
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      // A UTF-8 byte order mark (spreadsheet exports) is not part of the first column's name.
      if (line_no_ == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
      strip(line);
      if (line.empty() || line[0] == '#') continue;
      header_ = split(line);
      break;
    }
    if (header_.empty()) throw InputError(path + ": the file is empty (expected a header line).");
    for (size_t i = 0; i < expected.size(); ++i) {
      if (i >= header_.size() || header_[i] != expected[i])
        throw InputError(path + ":" + std::to_string(line_no_) + ": header column " + std::to_string(i + 1) +
                         " should be '" + expected[i] + "' but is '" +
                         (i < header_.size() ? printable(header_[i]) : std::string("<missing>")) + "'.");
    }
    // The format lists exactly these columns (docs/dataset.md): an extra one is a file for
    // another reader or a shifted export, not data to drop silently.
    if (header_.size() > expected.size()) {
      std::string list;
      for (const auto& e : expected) list += (list.empty() ? "" : ",") + e;
      throw InputError(path + ":" + std::to_string(line_no_) + ": header has " + std::to_string(header_.size()) +
                       " columns but the format has exactly " + std::to_string(expected.size()) + " (" + list +
                       "); column " + std::to_string(expected.size() + 1) + " '" + printable(header_[expected.size()]) +
                       "' is extra.");
    }
    ncols_ = expected.size();
  }

  /// Reads the next data row into `out` (numbers; NaN for empty/nan).  False at end of file.
  bool next(std::vector<double>& out) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_no_;
      // A last line without its end of line was being written when the file was cut off (every
      // row a logger writes ends in one).  When it is not a whole row it is left out, and said
      // (cutOff()), instead of failing the whole file (issue 24).
      const bool unterminated = in_.eof();
      strip(line);
      if (line.empty() || line[0] == '#') continue;
      fields_ = split(line);
      if (unterminated && !wholeRow()) {
        cut_ = path_ + ":" + std::to_string(line_no_) + ": the last line has no end of line and is not a whole row (" +
               std::to_string(fields_.size()) + " of " + std::to_string(ncols_) +
               " fields): the file was cut off while being written; it is read up to the line before";
        fields_.clear();
        return false;
      }
      if (fields_.size() != ncols_)
        throw InputError(path_ + ":" + std::to_string(line_no_) + ": expected " + std::to_string(ncols_) +
                         " fields but found " + std::to_string(fields_.size()) + ".");
      out.resize(ncols_);
      for (size_t i = 0; i < ncols_; ++i) out[i] = number(fields_[i], i);
      return true;
    }
    return false;
  }

  /// "" or, when the file ended in a cut-off row that was left out, one sentence naming the file
  /// and line (without the final full stop).
  const std::string& cutOff() const { return cut_; }

  /// Raw text of field i of the current row (for string columns such as a file name).
  const std::string& field(size_t i) const { return fields_.at(i); }
  int line() const { return line_no_; }
  const std::string& path() const { return path_; }
  const std::vector<std::string>& header() const { return header_; }

  /// Error at the current row.
  InputError error(size_t col, const std::string& what) const {
    return InputError(path_ + ":" + std::to_string(line_no_) + ": field '" +
                      (col < header_.size() ? header_[col] : std::to_string(col + 1)) + "' " + what);
  }

  /// Parses field i as a number; "" / "nan" give NaN.
  double number(const std::string& s, size_t col) const {
    if (s.empty() || s == "nan" || s == "NaN" || s == "NAN") return std::numeric_limits<double>::quiet_NaN();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || errno == ERANGE) {
      if (col < ncols_ && isStringColumn(col)) return std::numeric_limits<double>::quiet_NaN();
      throw error(col, "is not a number: '" + printable(s) + "'.");
    }
    return v;
  }

  /// The current fields are a whole row: as many as the header's, each one a number (or a string
  /// column, empty, nan).
  bool wholeRow() const {
    if (fields_.size() != ncols_) return false;
    try {
      for (size_t i = 0; i < ncols_; ++i) (void)number(fields_[i], i);
    } catch (const InputError&) {
      return false;
    }
    return true;
  }

  /// `s` with bytes that do not print (control characters, a stray byte order mark) shown as
  /// \xHH, so that an error message never hides what is wrong.
  static std::string printable(const std::string& s) {
    static const char* hex = "0123456789ABCDEF";
    std::string o;
    for (unsigned char c : s) {
      if (c >= 0x20 && c < 0x7F) {
        o.push_back(static_cast<char>(c));
      } else {
        o += "\\x";
        o.push_back(hex[c >> 4]);
        o.push_back(hex[c & 15]);
      }
    }
    return o;
  }

  /// Columns that hold text (e.g. camera.csv 'file') are not parsed as numbers.
  void setStringColumn(size_t col) {
    if (string_cols_.size() <= col) string_cols_.resize(col + 1, false);
    string_cols_[col] = true;
  }

 private:
  bool isStringColumn(size_t c) const { return c < string_cols_.size() && string_cols_[c]; }
  static void strip(std::string& s) {
    while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
    size_t i = 0;
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    s.erase(0, i);
  }
  static std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> f;
    std::string cur;
    for (char c : s) {
      if (c == ',') {
        strip(cur);
        f.push_back(cur);
        cur.clear();
      } else {
        cur.push_back(c);
      }
    }
    strip(cur);
    f.push_back(cur);
    return f;
  }

  std::string path_;
  std::ifstream in_;
  std::vector<std::string> header_, fields_;
  std::vector<bool> string_cols_;
  size_t ncols_ = 0;
  int line_no_ = 0;
  std::string cut_;
};

}  // namespace dvio
