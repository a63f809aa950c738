#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "clustering/clustering_options.h"
#include "scan/geometry.h"

namespace ratem::clustering {

// The front end of a fixed range sensor that watches the robot (features =
// foreground): a model of the static scene, one background range per beam,
// and as the feature where what moved against it is. A beam is foreground
// when it returns nearer than its background by more than
// foreground_margin_m. The background follows the farthest stable reading
// of each beam: a reading beyond it (the scene seen behind something that
// left) replaces it, a reading within the margin refines it, and a
// foreground reading that holds one range for foreground_adopt_samples
// samples (something that came to stay) becomes background.
class Foreground {
 public:
  // Neighbouring foreground points farther apart than this are two objects.
  static constexpr double kGroupGap = 0.5;

  explicit Foreground(const ClusteringOptions& options);

  // The feature of one scan into `out`: (x, y) in metres in the sensor's
  // frame, the centroid of the largest group of foreground points (beams in
  // order, each within kGroupGap of the one before), or (0, 0), the
  // sensor's own position where nothing can stand, when nothing moved. The
  // caller has checked the geometry and that the ranges are finite.
  void Apply(const Eigen::VectorXd& ranges, const scan::Geometry& geometry, Eigen::VectorXd* out);

  // Beams in foreground at the last scan.
  std::size_t foreground_beams() const { return foreground_; }

 private:
  double margin_;
  int adopt_;
  std::vector<double> background_;
  std::vector<double> held_range_;  // a foreground beam's range while it holds still
  std::vector<int> held_;           // samples it has held it
  std::size_t foreground_ = 0;
};

}  // namespace ratem::clustering
