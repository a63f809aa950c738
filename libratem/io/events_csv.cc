#include "io/events_csv.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <string_view>
#include <system_error>
#include <vector>

#include "common/names.h"
#include "io/csv.h"
#include "io/csv_writer.h"

namespace ratem::io {
namespace {

// Reads the lines of an events file, `file_name` naming it in errors.
ratem::EventStream ParseEvents(const std::vector<std::string>& lines,
                               const std::string& file_name) {
  const auto fail = [&](std::size_t line, const std::string& what) {
    throw LogError(file_name + ":" + std::to_string(line) + ": " + what);
  };
  if (lines.empty())
    fail(1, "empty file; expected the header t,modality,event");
  {
    const std::vector<std::string_view> header = SplitCsvFields(lines[0]);
    if (header.size() != 3 || header[0] != "t" || header[1] != "modality" || header[2] != "event") {
      fail(1, "expected the header t,modality,event");
    }
  }
  ratem::EventStream stream;
  double previous = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::size_t number = i + 1;
    if (lines[i].find_first_not_of(" \t") == std::string::npos)
      continue;
    const std::vector<std::string_view> fields = SplitCsvFields(lines[i]);
    if (fields.size() != 3) {
      fail(number, "expected 3 columns t,modality,event, found " + std::to_string(fields.size()));
    }
    const std::string t_text(fields[0]);
    const std::optional<double> t = ParseFinite(t_text);
    if (!t)
      fail(number, "time '" + t_text + "' is not a finite number of seconds");
    if (*t < previous)
      fail(number, "time " + t_text + " precedes the previous row: rows must be in time order");
    previous = *t;
    const std::string_view name = fields[1];
    if (!IsValidModalityName(name)) {
      fail(number,
           "modality '" + std::string(name) + "' is not a valid name ([A-Za-z0-9_.-], 1 to 32)");
    }
    const std::string_view e_text = fields[2];
    std::int64_t event = 0;
    const auto [ptr, ec] = std::from_chars(e_text.data(), e_text.data() + e_text.size(), event);
    if (e_text.empty() || ec != std::errc() || ptr != e_text.data() + e_text.size() || event < 0) {
      fail(number, "event '" + std::string(e_text) + "' is not a non-negative integer");
    }
    std::uint32_t modality = 0;
    while (modality < stream.modalities.size() && stream.modalities[modality] != name)
      ++modality;
    if (modality == stream.modalities.size())
      stream.modalities.emplace_back(name);
    stream.events.push_back({*t, modality, event});
  }
  if (stream.events.empty())
    fail(lines.size(), "no events");
  return stream;
}

}  // namespace

ratem::EventStream ReadEventsCsv(std::istream& in, const std::string& file_name) {
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    lines.push_back(std::move(line));
  }
  if (in.bad())
    throw LogError(file_name + ":" + std::to_string(lines.size()) + ": read error");
  return ParseEvents(lines, file_name);
}

ratem::EventStream ReadEventsCsvFile(const std::string& path) {
  return ParseEvents(ReadLines(path), path);
}

void WriteEventsCsv(const ratem::EventStream& stream, std::ostream& out) {
  CsvWriter csv(out);
  csv.Header({"t", "modality", "event"});
  for (const ratem::TimedEvent& e : stream.events) {
    csv.Significant(e.t, 10).Text(stream.modalities[e.modality]).Integer(e.event);
    csv.EndRow();
  }
  csv.Close();
}

}  // namespace ratem::io
