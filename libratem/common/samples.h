#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/time.h"
#include "scan/geometry.h"

namespace ratem {

// The one sample, event and pose types: ratem-world produces samples, the
// readers of io/ (CSV, CARMEN, UCI, events) return them, the simulator and the
// tools consume them.

// A robot pose in metres and radians, for evaluation only (ground truth or
// corrected log pose).
struct Pose {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

// One raw sensor sample of one modality at a time.
struct TimedSample {
  Time t = 0.0;
  std::uint32_t modality = 0;  // index into SampleStream::modalities
  Eigen::VectorXd values;
  std::optional<Pose> pose;  // where the robot truly was, when known
  bool in_external_range =
      false;  // ground truth of ratem-world: the external sensor sees the robot
};

// Raw samples of any number of modalities, in time order (ties keep input order).
struct SampleStream {
  std::vector<std::string> modalities;
  std::vector<TimedSample> samples;
  std::size_t skipped = 0;  // input lines skipped (and counted) by a reader
  // Per modality, the angle in degrees a range scan spans where the input
  // says (CARMEN ROBOTLASER1); clustering.scan_fov_deg for the pairs front end.
  std::map<std::string, double> scan_fov_deg;
  // Per modality, the beam geometry of its range scans where the input gives
  // one (CARMEN; ratem-world's geometry.csv): what scan_match and foreground
  // need.
  std::map<std::string, scan::Geometry> geometry;
};

// One discrete event of one modality at a time.
struct TimedEvent {
  Time t = 0.0;
  std::uint32_t modality = 0;  // index into EventStream::modalities
  std::int64_t event = 0;      // a mapping::EventId
};

// Events of any number of modalities, in time order (ties keep input order).
struct EventStream {
  std::vector<std::string> modalities;
  std::vector<TimedEvent> events;
};

}  // namespace ratem
