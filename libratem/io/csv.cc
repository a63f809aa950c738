#include "io/csv.h"

#include <charconv>
#include <cmath>
#include <system_error>

#include "io/lines.h"

namespace ratem::io {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  return s;
}

}  // namespace

std::vector<std::string_view> SplitCsvFields(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(Trim(line.substr(start, comma == line.npos ? line.npos : comma - start)));
    if (comma == line.npos)
      break;
    start = comma + 1;
  }
  return fields;
}

std::optional<double> ParseFinite(std::string_view text) {
  if (text.size() > 1 && text.front() == '+' && text[1] != '-')
    text.remove_prefix(1);
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || error != std::errc() || end != text.data() + text.size() ||
      !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

std::size_t CsvTable::Column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name)
      return i;
  }
  throw LogError(path + ": no column '" + name + "' in the header");
}

double CsvTable::Number(const Row& row, std::size_t column) const {
  const std::string where = path + ":" + std::to_string(row.line) + ": column '" +
                            (column < header.size() ? header[column] : "?") + "'";
  if (column >= row.fields.size())
    throw LogError(where + " is missing");
  const std::optional<double> v = ParseFinite(row.fields[column]);
  if (!v)
    throw LogError(where + ": '" + row.fields[column] + "' is not a finite number");
  return *v;
}

CsvTable ReadCsv(const std::string& path) {
  CsvTable table;
  table.path = path;
  const std::vector<std::string> lines = ReadLines(path);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (Trim(lines[i]).empty())
      continue;
    std::vector<std::string> fields;
    for (const std::string_view f : SplitCsvFields(lines[i]))
      fields.emplace_back(f);
    if (table.header.empty()) {
      table.header = std::move(fields);
      continue;
    }
    if (fields.size() > table.header.size()) {
      throw LogError(path + ":" + std::to_string(i + 1) + ": " + std::to_string(fields.size()) +
                     " fields, the header has " + std::to_string(table.header.size()));
    }
    table.rows.push_back({i + 1, std::move(fields)});
  }
  if (table.header.empty())
    throw LogError(path + ": empty, no header");
  return table;
}

}  // namespace ratem::io
