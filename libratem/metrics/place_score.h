#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/samples.h"

namespace ratem::metrics {

// One sample of a modality, where the robot truly was, and the cell the
// clustering assigned it to (its winner after the sample; -1 for none yet).
struct PlacedSample {
  double t = 0.0;
  Pose pose;
  std::int64_t cell = -1;
};

// Whether cells are places (docs/results.md, "Places"), over the scored
// samples (at or after a start time):
//   precision: of the samples whose cell had members kGap seconds or more
//     earlier, the share whose median distance to those members is within
//     kRadius;
//   recall: of the revisits (a sample within kRadius and kHeading of a pose
//     kGap seconds or more earlier), the share whose cell had such a member
//     within kRadius.
struct PlaceQuality {
  static constexpr double kRadius = 1.0;                 // m
  static constexpr double kHeading = 0.785398163397448;  // rad: 45 degrees
  static constexpr double kGap = 30.0;                   // s: closer in time is the same pass
  std::uint64_t judged = 0;
  std::uint64_t right = 0;
  std::uint64_t revisits = 0;
  std::uint64_t recalled = 0;
  double precision() const;  // right / judged, 0 with none
  double recall() const;     // recalled / revisits, 0 with none
};

// Scores `samples` (in time order) from `from_t` on.
PlaceQuality ScorePlaces(const std::vector<PlacedSample>& samples, double from_t);

// The distinct places the poses visited, a ground-truth reference: leader
// clustering, each pose joining the nearest leader within kRadius and
// kHeading, else founding one; a change is a pose whose leader differs from
// the one before's.
struct OraclePlaces {
  std::size_t places = 0;
  std::size_t changes = 0;
};
OraclePlaces LeaderPlaces(const std::vector<Pose>& poses);

}  // namespace ratem::metrics
