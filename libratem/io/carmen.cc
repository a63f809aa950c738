#include "io/carmen.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string_view>

#include "common/names.h"
#include "scan/geometry.h"

namespace ratem::io {
namespace {

// The problem with one malformed line, without its file and line.
struct Malformed {
  std::string what;
};

std::vector<std::string_view> SplitWhitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t'))
      ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t')
      ++i;
    if (i > start)
      tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

// The fields of one CARMEN line; the accessors throw Malformed naming the message type.
class Fields {
 public:
  explicit Fields(std::string_view line) : tokens_(SplitWhitespace(line)) {}

  bool empty() const { return tokens_.empty(); }
  std::string_view type() const { return tokens_.front(); }
  std::string_view token(std::size_t i) const { return tokens_.at(i); }
  std::size_t size() const { return tokens_.size(); }

  // Throws Malformed unless there are exactly `expected` fields.
  void RequireSize(std::size_t expected, const std::string& layout) const {
    if (tokens_.size() != expected) {
      Fail(layout + " need " + std::to_string(expected) + " fields, found " +
           std::to_string(tokens_.size()));
    }
  }

  // Throws Malformed unless there are at least `expected` fields.
  void RequireAtLeast(std::size_t expected, const std::string& layout) const {
    if (tokens_.size() < expected) {
      Fail(layout + " need at least " + std::to_string(expected) + " fields, found " +
           std::to_string(tokens_.size()));
    }
  }

  // Field `i` as a finite number.
  double Number(std::size_t i, const std::string& name) const {
    std::string_view text = tokens_.at(i);
    if (text.size() > 1 && text.front() == '+' && text[1] != '-')
      text.remove_prefix(1);
    double value = 0.0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(value))
      Fail(name + " is '" + std::string(tokens_[i]) + "', not a finite number");
    return value;
  }

  // Field `i` as a count of at least `minimum` that fits in the line.
  std::size_t Count(std::size_t i, const std::string& name, std::size_t minimum) const {
    const std::string_view text = tokens_.at(i);
    std::size_t value = 0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (error != std::errc() || end != text.data() + text.size())
      Fail(name + " is '" + std::string(text) + "', not a count");
    if (value < minimum)
      Fail(name + " is " + std::string(text) + ", must be at least " + std::to_string(minimum));
    if (value > tokens_.size())
      Fail(name + " is " + std::string(text) + ", more than the line's " +
           std::to_string(tokens_.size()) + " fields");
    return value;
  }

  // Fields [first, first + n) as ranges: finite and non-negative.
  Eigen::VectorXd Ranges(std::size_t first, std::size_t n) const {
    Eigen::VectorXd ranges(static_cast<Eigen::Index>(n));
    for (std::size_t k = 0; k < n; ++k) {
      const std::string name = "range " + std::to_string(k + 1);
      const double r = Number(first + k, name);
      if (r < 0.0)
        Fail(name + " is negative (" + std::string(tokens_[first + k]) + ")");
      ranges[static_cast<Eigen::Index>(k)] = r;
    }
    return ranges;
  }

  // Fields [first, first + 3) as a pose.
  ratem::Pose Pose(std::size_t first, const std::string& name) const {
    return {Number(first, name + " x"), Number(first + 1, name + " y"),
            Number(first + 2, name + " theta")};
  }

  // Checks fields [first, first + n) are finite numbers.
  void Numbers(std::size_t first, std::size_t n, const std::string& name) const {
    for (std::size_t k = 0; k < n; ++k)
      Number(first + k, name + " " + std::to_string(k + 1));
  }

  // Reads the trailing `ts host logger_ts` starting at `first`; returns ts.
  double Timestamps(std::size_t first) const {
    const double ts = Number(first, "timestamp");
    Number(first + 2, "logger timestamp");
    return ts;
  }

  [[noreturn]] void Fail(const std::string& problem) const {
    throw Malformed{std::string(type()) + ": " + problem};
  }

 private:
  std::vector<std::string_view> tokens_;
};

// One parsed laser or odometry line.
struct Record {
  bool laser = false;
  double t = 0.0;
  Eigen::VectorXd values;
  ratem::Pose pose;
  std::optional<double> fov_deg;           // ROBOTLASER1's field of view
  std::optional<scan::Geometry> geometry;  // ROBOTLASER1's beam geometry
};

Record ParseFlaser(const Fields& f) {
  f.RequireAtLeast(2, "the type and range count");
  const std::size_t n = f.Count(1, "the range count", 1);
  f.RequireSize(n + 11, std::to_string(n) + " ranges");
  Record r;
  r.laser = true;
  r.values = f.Ranges(2, n);
  r.pose = f.Pose(2 + n, "pose");
  f.Pose(5 + n, "odometry pose");
  r.t = f.Timestamps(8 + n);
  return r;
}

Record ParseRobotLaser(const Fields& f) {
  f.RequireAtLeast(10, "the type, 7 laser parameters and range count");
  f.Numbers(1, 7, "laser parameter");
  const std::size_t n = f.Count(8, "the range count", 1);
  f.RequireAtLeast(n + 10, std::to_string(n) + " ranges");
  const std::size_t m = f.Count(9 + n, "the remission count", 0);
  f.RequireSize(n + m + 24, std::to_string(n) + " ranges and " + std::to_string(m) + " remissions");
  Record r;
  r.laser = true;
  // CARMEN gives the field of view in radians.
  const double fov = f.Number(3, "field of view") * 180.0 / std::numbers::pi;
  if (!(fov > 0.0 && fov <= 360.0 + kFovSlackDeg))
    f.Fail("field of view is " + std::string(f.token(3)) + " rad, outside (0, 2 pi]");
  // Logs round 2 pi to 6 digits or so; a scanner's field of view is a whole
  // number of degrees or near one, so it is kept to 0.01 degrees.
  r.fov_deg = std::min(std::round(fov * 100.0) / 100.0, 360.0);
  r.geometry = scan::Geometry{f.Number(2, "start angle"), f.Number(4, "angular resolution"),
                              f.Number(5, "maximum range")};
  if (const auto problem = scan::GeometryProblem(*r.geometry, n))
    f.Fail(*problem);
  r.values = f.Ranges(9, n);
  f.Numbers(10 + n, m, "remission");
  r.pose = f.Pose(10 + n + m, "laser pose");
  f.Pose(13 + n + m, "robot pose");
  f.Numbers(16 + n + m, 5, "velocity or safety field");
  r.t = f.Timestamps(21 + n + m);
  return r;
}

Record ParseOdom(const Fields& f) {
  f.RequireSize(10, "ODOM x y theta tv rv accel ts host logger_ts");
  Record r;
  r.pose = f.Pose(1, "pose");
  f.Numbers(4, 3, "velocity field");
  r.t = f.Timestamps(7);
  r.values.resize(4);
  r.values << r.pose.x, r.pose.y, std::cos(r.pose.theta), std::sin(r.pose.theta);
  return r;
}

void RequireModalityName(const std::string& name, const std::string& option) {
  if (!IsValidModalityName(name)) {
    throw std::invalid_argument("CarmenOptions." + option + ": '" + name +
                                "' is not 1 to 32 characters of [A-Za-z0-9_.-]");
  }
}

bool SamePose(const ratem::Pose& a, const ratem::Pose& b) {
  return a.x == b.x && a.y == b.y && a.theta == b.theta;
}

}  // namespace

ratem::SampleStream ReadCarmen(const std::string& path, const CarmenOptions& options) {
  RequireModalityName(options.laser_modality, "laser_modality");
  const bool with_odom = !options.odom_modality.empty();
  if (with_odom) {
    RequireModalityName(options.odom_modality, "odom_modality");
    if (options.odom_modality == options.laser_modality) {
      throw std::invalid_argument("CarmenOptions.odom_modality: '" + options.odom_modality +
                                  "' is also the laser modality");
    }
  }

  const std::vector<std::string> lines = ReadLines(path);
  ratem::SampleStream stream;
  stream.modalities.push_back(options.laser_modality);
  if (with_odom)
    stream.modalities.push_back(options.odom_modality);

  // The beam geometry of the first scan (ROBOTLASER1's; FLASER says none, so
  // it stays nullopt with the first scan's beam count in flaser_beams).
  std::optional<std::optional<scan::Geometry>> scan_geometry;
  std::size_t flaser_beams = 0;
  double flaser_max = 0.0;
  // The last scan read, to recognise the pose echo on the line after it.
  std::optional<std::size_t> last_scan_line;
  ratem::Pose last_scan_pose;
  double last_scan_t = 0.0;
  if (!(options.rate_hz >= 0.0 && std::isfinite(options.rate_hz)))
    throw std::invalid_argument("CarmenOptions.rate_hz must be finite and >= 0");
  // Scans read so far, and of consecutive ones those whose ts did not advance.
  std::size_t scans = 0;
  std::size_t stalled = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const Fields fields(lines[i]);
    if (fields.empty() || fields.type().front() == '#')
      continue;
    const std::string_view type = fields.type();
    const bool is_scan = type == "FLASER" || type == "ROBOTLASER1";
    if (!is_scan && !(with_odom && type == "ODOM"))
      continue;
    Record record;
    try {
      record = type == "FLASER" ? ParseFlaser(fields)
               : is_scan        ? ParseRobotLaser(fields)
                                : ParseOdom(fields);
    } catch (const Malformed& m) {
      if (options.strict)
        throw LogError(path + ":" + std::to_string(i + 1) + ": " + m.what);
      ++stream.skipped;
      continue;
    }
    if (record.fov_deg) {
      if (!stream.scan_fov_deg.contains(options.laser_modality)) {
        stream.scan_fov_deg[options.laser_modality] = *record.fov_deg;
      } else if (std::abs(stream.scan_fov_deg[options.laser_modality] - *record.fov_deg) >
                 kFovSlackDeg) {
        // One front end cannot take scans of two geometries.
        throw LogError(path + ":" + std::to_string(i + 1) + ": ROBOTLASER1: field of view " +
                       std::to_string(*record.fov_deg) + " degrees, where the log's first said " +
                       std::to_string(stream.scan_fov_deg[options.laser_modality]));
      }
    }
    if (record.laser) {
      const std::string where = path + ":" + std::to_string(i + 1) + ": " + std::string(type);
      if (!scan_geometry) {
        scan_geometry = record.geometry;
        flaser_beams = record.geometry ? 0 : static_cast<std::size_t>(record.values.size());
      } else if (!(record.geometry == *scan_geometry) ||
                 (!record.geometry &&
                  static_cast<std::size_t>(record.values.size()) != flaser_beams)) {
        // One clustering cannot take scans of two geometries.
        throw LogError(where + ": a scan of " + std::to_string(record.values.size()) +
                       " beams in another geometry than the log's first scan");
      }
      if (!record.geometry)
        flaser_max = std::max(flaser_max, record.values.maxCoeff());
      if (scans > 0 && !(record.t > last_scan_t))
        ++stalled;
      if (options.rate_hz > 0.0)
        record.t = static_cast<double>(scans) / options.rate_hz;
      ++scans;
      last_scan_line = i;
      last_scan_pose = record.pose;
      last_scan_t = record.t;
    } else if (!options.keep_pose_echoes && last_scan_line && *last_scan_line + 1 == i &&
               SamePose(record.pose, last_scan_pose) && record.t < last_scan_t) {
      continue;
    }
    if (!record.laser && options.rate_hz > 0.0)
      record.t = scans == 0 ? 0.0 : (static_cast<double>(scans - 1) + 0.5) / options.rate_hz;
    ratem::TimedSample sample;
    sample.t = record.t;
    sample.modality = record.laser ? 0 : 1;
    sample.values = std::move(record.values);
    sample.pose = record.pose;
    stream.samples.push_back(std::move(sample));
  }
  if (options.rate_hz == 0.0 && scans > 1 &&
      static_cast<double>(stalled) > kMaxStalledScans * static_cast<double>(scans - 1)) {
    throw LogError(path + ": the timestamps do not advance: " + std::to_string(stalled) + " of " +
                   std::to_string(scans - 1) +
                   " consecutive scans carry the same or an earlier time than the scan before "
                   "(the log's clock is missing or rounded); give --rate HZ, the scanner's rate, "
                   "to space the scans evenly in file order");
  }
  std::stable_sort(
      stream.samples.begin(), stream.samples.end(),
      [](const ratem::TimedSample& a, const ratem::TimedSample& b) { return a.t < b.t; });
  if (scan_geometry && *scan_geometry) {
    stream.geometry[options.laser_modality] = **scan_geometry;
  } else if (scan_geometry && flaser_max > scan::kMinRange) {
    stream.geometry[options.laser_modality] = scan::CarmenFlaserGeometry(flaser_beams, flaser_max);
  }
  return stream;
}

}  // namespace ratem::io
