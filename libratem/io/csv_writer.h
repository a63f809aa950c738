#pragma once

// Writes the CSV files ratem reads (io/csv.h): comma-separated fields, no
// quoting, one row a line ending in "\n". The one place that formats them.

#include <cstdint>
#include <fstream>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace ratem::io {

// A CSV file or stream written row by row: add a row's fields, then EndRow.
// Numbers are formatted with std::to_chars, so the bytes do not depend on
// the locale.
class CsvWriter {
 public:
  // Opens (creates or truncates) the file `path`; throws std::runtime_error
  // "cannot write 'path'" when it cannot.
  explicit CsvWriter(const std::string& path);
  // Writes to `out`, which the caller owns and checks.
  explicit CsvWriter(std::ostream& out);
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  // Writes `names` as one row.
  void Header(const std::vector<std::string>& names);

  // Adds a field to the current row: text as it is, which must not hold a
  // comma or a newline.
  CsvWriter& Text(std::string_view text);
  // A number in its shortest exact form.
  CsvWriter& Number(double value);
  // A number with `decimals` digits after the point (printf's %.*f).
  CsvWriter& Fixed(double value, int decimals);
  // A number with `digits` significant digits (printf's %.*g).
  CsvWriter& Significant(double value, int digits);
  CsvWriter& Integer(std::int64_t value);

  // Ends the row: writes its fields and a newline. Writing a file, throws
  // std::runtime_error "writing 'path' failed" on failure.
  void EndRow();

  // Flushes and closes a file (flushes a stream); throws std::runtime_error
  // "writing 'path' failed" on failure. The destructor closes a file without
  // reporting.
  void Close();

 private:
  void Separate();

  std::string path_;  // empty: writing a caller's stream
  std::ofstream file_;
  std::ostream* out_;
  std::string row_;
  bool first_field_ = true;
};

}  // namespace ratem::io
