#pragma once

// The CSV files ratem reads and writes: comma-separated, a header row, no
// quoting (no field holds a comma), fields trimmed of spaces and tabs, plain
// or gzip. The one place that splits and parses their fields.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ratem::io {

// The comma-separated fields of `line`, each trimmed of spaces and tabs.
std::vector<std::string_view> SplitCsvFields(std::string_view line);

// `text` as a finite number (a leading '+' allowed), or nothing.
std::optional<double> ParseFinite(std::string_view text);

// A whole CSV file: its header and rows, with line numbers for errors.
struct CsvTable {
  struct Row {
    std::size_t line = 0;  // from 1
    std::vector<std::string> fields;
  };
  std::string path;
  std::vector<std::string> header;
  std::vector<Row> rows;

  // The index of the column named `name`; throws LogError "path: no column".
  std::size_t Column(const std::string& name) const;
  // The field of `row` at `column` as a finite number; throws LogError
  // "path:line: ..." when it is missing or not a finite number.
  double Number(const Row& row, std::size_t column) const;
};

// Reads `path` (plain or gzip, io::ReadLines): the first non-blank line is
// the header; blank lines are skipped. Throws LogError naming the file (and
// the line) when it is missing, unreadable, has no header, or a row has more
// fields than the header.
CsvTable ReadCsv(const std::string& path);

}  // namespace ratem::io
