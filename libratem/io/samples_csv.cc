#include "io/samples_csv.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "common/names.h"
#include "io/csv.h"
#include "io/csv_writer.h"

namespace ratem::io {
namespace {

constexpr std::size_t kUciSensors = 24;

// Throws LogError "path:line: problem" for line numbers from 1.
class LineErrors {
 public:
  explicit LineErrors(const std::string& path) : path_(path) {}

  [[noreturn]] void Fail(std::size_t line, const std::string& problem) const {
    throw LogError(path_ + ":" + std::to_string(line) + ": " + problem);
  }

 private:
  const std::string& path_;
};

// The lines of `path` (ReadLines); an empty file fails at line 1, naming
// `expected_header`.
std::vector<std::string> ReadHeaderedLines(const std::string& path, const LineErrors& errors,
                                           const std::string& expected_header) {
  std::vector<std::string> lines = ReadLines(path);
  if (lines.empty())
    errors.Fail(1, "empty file; expected " + expected_header);
  return lines;
}

}  // namespace

std::map<std::string, scan::Geometry> ReadGeometryCsv(const std::string& path) {
  const CsvTable table = ReadCsv(path);
  const std::vector<std::string> expected = {"modality", "first_angle_deg", "increment_deg",
                                             "max_range_m"};
  if (table.header != expected) {
    throw LogError(path +
                   ":1: expected the header modality,first_angle_deg,increment_deg,max_range_m");
  }
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  std::map<std::string, scan::Geometry> geometry;
  for (const CsvTable::Row& row : table.rows) {
    const std::string where = path + ":" + std::to_string(row.line) + ": ";
    if (row.fields.size() != expected.size())
      throw LogError(where + "expected 4 fields");
    const std::string& name = row.fields[0];
    if (!IsValidModalityName(name))
      throw LogError(where + "modality '" + name + "' is not 1 to 32 characters of [A-Za-z0-9_.-]");
    const scan::Geometry g{table.Number(row, 1) * kDeg, table.Number(row, 2) * kDeg,
                           table.Number(row, 3)};
    if (const auto problem = scan::GeometryProblem(g, 1))
      throw LogError(where + *problem);
    if (!geometry.emplace(name, g).second)
      throw LogError(where + "modality '" + name + "' appears twice");
  }
  return geometry;
}

void WriteGeometryCsv(const std::map<std::string, scan::Geometry>& geometry, std::ostream& out) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  CsvWriter csv(out);
  csv.Header({"modality", "first_angle_deg", "increment_deg", "max_range_m"});
  for (const auto& [name, g] : geometry) {
    csv.Text(name).Number(g.first_angle_rad / kDeg).Number(g.increment_rad / kDeg);
    csv.Number(g.max_range_m).EndRow();
  }
  csv.Close();
}

ratem::SampleStream ReadSamplesCsv(const std::string& path) {
  const LineErrors errors(path);
  const std::string expected_header = "the header t,modality,v0,v1,...";
  const std::vector<std::string> lines = ReadHeaderedLines(path, errors, expected_header);
  const std::vector<std::string_view> header = SplitCsvFields(lines[0]);
  if (header.size() < 2 || header[0] != "t" || header[1] != "modality")
    errors.Fail(1, "expected " + expected_header);
  for (std::size_t k = 2; k < header.size(); ++k) {
    const std::string name = "v" + std::to_string(k - 2);
    if (header[k] != name) {
      errors.Fail(1, "column " + std::to_string(k + 1) + " is '" + std::string(header[k]) +
                         "', expected '" + name + "' in " + expected_header);
    }
  }
  const std::size_t columns = header.size() - 2;

  ratem::SampleStream stream;
  std::map<std::string, std::uint32_t, std::less<>> index;
  std::vector<std::pair<std::size_t, std::size_t>> dimension;  // values and first line
  double previous = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::size_t line = i + 1;
    if (lines[i].find_first_not_of(" \t") == std::string::npos)
      continue;
    std::vector<std::string_view> fields = SplitCsvFields(lines[i]);
    while (fields.size() > 2 && fields.back().empty())
      fields.pop_back();
    if (fields.size() < 3)
      errors.Fail(line, "expected t,modality and at least one value");
    const std::size_t n = fields.size() - 2;
    if (n > columns) {
      errors.Fail(line, "found " + std::to_string(n) + " values, more than the header's " +
                            std::to_string(columns) + " value columns");
    }
    const std::optional<double> t = ParseFinite(fields[0]);
    if (!t)
      errors.Fail(line, "time '" + std::string(fields[0]) + "' is not a finite number of seconds");
    if (*t < previous) {
      errors.Fail(line, "time " + std::string(fields[0]) +
                            " precedes the previous row's: rows must be in time order");
    }
    previous = *t;
    const std::string_view name = fields[1];
    if (!IsValidModalityName(name)) {
      errors.Fail(
          line, "modality '" + std::string(name) + "' is not 1 to 32 characters of [A-Za-z0-9_.-]");
    }
    auto found = index.find(name);
    if (found == index.end()) {
      found = index.emplace(std::string(name), static_cast<std::uint32_t>(index.size())).first;
      stream.modalities.emplace_back(name);
      dimension.emplace_back(n, line);
    }
    const auto [dim, first_line] = dimension[found->second];
    if (n != dim) {
      errors.Fail(line, "modality '" + std::string(name) + "' has " + std::to_string(n) +
                            " values here but " + std::to_string(dim) + " on line " +
                            std::to_string(first_line));
    }
    ratem::TimedSample sample;
    sample.t = *t;
    sample.modality = found->second;
    sample.values.resize(static_cast<Eigen::Index>(n));
    for (std::size_t k = 0; k < n; ++k) {
      const std::optional<double> v = ParseFinite(fields[k + 2]);
      if (!v) {
        errors.Fail(line, "value v" + std::to_string(k) + " '" + std::string(fields[k + 2]) +
                              "' is not a finite number");
      }
      sample.values[static_cast<Eigen::Index>(k)] = *v;
    }
    stream.samples.push_back(std::move(sample));
  }
  return stream;
}

void WriteSamplesCsv(const ratem::SampleStream& stream, std::ostream& out) {
  const auto fail = [](std::size_t k, const std::string& problem) {
    throw std::invalid_argument("WriteSamplesCsv: sample " + std::to_string(k) + ": " + problem);
  };
  for (const std::string& name : stream.modalities) {
    if (!IsValidModalityName(name))
      throw std::invalid_argument("WriteSamplesCsv: invalid modality name '" + name + "'");
  }
  std::vector<Eigen::Index> dimension(stream.modalities.size(), 0);
  Eigen::Index columns = 0;
  double previous = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < stream.samples.size(); ++k) {
    const ratem::TimedSample& s = stream.samples[k];
    if (s.modality >= stream.modalities.size())
      fail(k, "modality index " + std::to_string(s.modality) + " out of range");
    if (s.values.size() == 0)
      fail(k, "no values");
    if (!std::isfinite(s.t) || !s.values.allFinite())
      fail(k, "non-finite time or value");
    if (s.t < previous)
      fail(k, "out of time order");
    previous = s.t;
    Eigen::Index& dim = dimension[s.modality];
    if (dim != 0 && dim != s.values.size())
      fail(k, "dimension differs from the modality's earlier samples");
    dim = s.values.size();
    columns = std::max(columns, dim);
  }

  CsvWriter csv(out);
  std::vector<std::string> header = {"t", "modality"};
  for (Eigen::Index c = 0; c < columns; ++c)
    header.push_back("v" + std::to_string(c));
  csv.Header(header);
  for (const ratem::TimedSample& s : stream.samples) {
    csv.Number(s.t).Text(stream.modalities[s.modality]);
    for (const double v : s.values)
      csv.Number(v);
    csv.EndRow();
  }
  csv.Close();
}

ratem::SampleStream ReadUciSonar(const std::string& path, const std::string& modality,
                                 double rate_hz) {
  if (!IsValidModalityName(modality)) {
    throw std::invalid_argument("ReadUciSonar: modality '" + modality +
                                "' is not 1 to 32 characters of [A-Za-z0-9_.-]");
  }
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    throw std::invalid_argument("ReadUciSonar: rate_hz must be finite and positive (got " +
                                std::to_string(rate_hz) + ")");
  }
  const LineErrors errors(path);
  const std::string expected_header = "the header S1,...,S24,OUTPUT";
  const std::vector<std::string> lines = ReadHeaderedLines(path, errors, expected_header);
  {
    const std::vector<std::string_view> header = SplitCsvFields(lines[0]);
    bool ok = header.size() == kUciSensors + 1 && header.back() == "OUTPUT";
    for (std::size_t k = 0; ok && k < kUciSensors; ++k)
      ok = header[k] == "S" + std::to_string(k + 1);
    if (!ok)
      errors.Fail(1, "expected " + expected_header);
  }

  ratem::SampleStream stream;
  stream.modalities.push_back(modality);
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::size_t line = i + 1;
    if (lines[i].find_first_not_of(" \t") == std::string::npos)
      continue;
    const std::vector<std::string_view> fields = SplitCsvFields(lines[i]);
    if (fields.size() != kUciSensors + 1) {
      errors.Fail(line, "expected 24 ranges and the label, found " + std::to_string(fields.size()) +
                            " fields");
    }
    if (fields.back().empty())
      errors.Fail(line, "empty OUTPUT label");
    ratem::TimedSample sample;
    sample.t = static_cast<double>(stream.samples.size()) / rate_hz;
    sample.values.resize(kUciSensors);
    for (std::size_t k = 0; k < kUciSensors; ++k) {
      const std::optional<double> r = ParseFinite(fields[k]);
      if (!r || *r < 0.0) {
        errors.Fail(line, "S" + std::to_string(k + 1) + " '" + std::string(fields[k]) +
                              "' is not a finite non-negative range");
      }
      sample.values[static_cast<Eigen::Index>(k)] = *r;
    }
    stream.samples.push_back(std::move(sample));
  }
  return stream;
}

}  // namespace ratem::io
