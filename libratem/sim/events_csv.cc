#include "sim/events_csv.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <vector>

#include "node/modality_node.h"

namespace ratem::sim {
namespace {

std::vector<std::string_view> SplitCommas(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(
        line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
    if (comma == std::string_view::npos)
      break;
    start = comma + 1;
  }
  return fields;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

}  // namespace

EventStream ReadEventsCsv(std::istream& in, const std::string& file_name) {
  const auto fail = [&](std::size_t line, const std::string& what) {
    throw InputError(file_name + ":" + std::to_string(line) + ": " + what);
  };
  EventStream stream;
  std::string line;
  std::size_t number = 0;
  if (!std::getline(in, line))
    fail(1, "empty file; expected the header t,modality,event");
  number = 1;
  {
    const auto header = SplitCommas(Trim(line));
    if (header.size() != 3 || Trim(header[0]) != "t" || Trim(header[1]) != "modality" ||
        Trim(header[2]) != "event") {
      fail(1, "expected the header t,modality,event");
    }
  }
  Time previous = -INFINITY;
  while (std::getline(in, line)) {
    ++number;
    const std::string_view text = Trim(line);
    if (text.empty())
      continue;
    const auto fields = SplitCommas(text);
    if (fields.size() != 3) {
      fail(number, "expected 3 columns t,modality,event, found " + std::to_string(fields.size()));
    }
    const std::string t_text(Trim(fields[0]));
    char* end = nullptr;
    errno = 0;
    const double t = std::strtod(t_text.c_str(), &end);
    if (t_text.empty() || end != t_text.c_str() + t_text.size() || errno != 0 ||
        !std::isfinite(t)) {
      fail(number, "time '" + t_text + "' is not a finite number of seconds");
    }
    if (t < previous)
      fail(number, "time " + t_text + " precedes the previous row: rows must be in time order");
    previous = t;
    const std::string_view name = Trim(fields[1]);
    if (!node::IsValidModalityName(name)) {
      fail(number,
           "modality '" + std::string(name) + "' is not a valid name ([A-Za-z0-9_.-], 1 to 32)");
    }
    const std::string_view e_text = Trim(fields[2]);
    mapping::EventId event = 0;
    const auto [ptr, ec] = std::from_chars(e_text.data(), e_text.data() + e_text.size(), event);
    if (e_text.empty() || ec != std::errc() || ptr != e_text.data() + e_text.size() || event < 0) {
      fail(number, "event '" + std::string(e_text) + "' is not a non-negative integer");
    }
    std::uint32_t modality = 0;
    while (modality < stream.modalities.size() && stream.modalities[modality] != name)
      ++modality;
    if (modality == stream.modalities.size())
      stream.modalities.emplace_back(name);
    stream.events.push_back({t, modality, event});
  }
  if (in.bad())
    fail(number, "read error");
  if (stream.events.empty())
    fail(number, "no events");
  return stream;
}

EventStream ReadEventsCsvFile(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw InputError(path + ": cannot open: " + std::strerror(errno));
  return ReadEventsCsv(in, path);
}

void WriteEventsCsv(const EventStream& stream, std::ostream& out) {
  out << "t,modality,event\n" << std::setprecision(10);
  for (const TimedEvent& e : stream.events) {
    out << e.t << ',' << stream.modalities[e.modality] << ',' << e.event << '\n';
  }
}

}  // namespace ratem::sim
