#pragma once

#include <string>
#include <vector>

#include "common/samples.h"
#include "io/lines.h"

namespace ratem::io {

// Two fields of view within this many degrees are the same scanner's (logs
// round 2 pi to 6 or so digits); ReadCarmen keeps ROBOTLASER1's to it.
inline constexpr double kFovSlackDeg = 0.01;

// How ReadCarmen maps a CARMEN log onto modalities.
struct CarmenOptions {
  std::string laser_modality = "laser";  // FLASER and ROBOTLASER1 scans
  std::string odom_modality = "odom";    // ODOM lines; empty: odometry is not a modality
  bool strict = false;  // true: a malformed line is a LogError; false: skipped and counted
  bool keep_pose_echoes = false;  // true: keep the ODOM line repeating a scan's pose (see below)
  // > 0: the log's timestamps are ignored and its scans spaced evenly in
  // file order, scan j at j / rate_hz seconds; an ODOM line after scan j
  // (and before the next) at (j + 0.5) / rate_hz, one before the first scan
  // at 0. 0: the `ts` fields, which must advance (see ReadCarmen).
  double rate_hz = 0.0;
};

// Of consecutive scans in file order, the largest share whose timestamp may
// not advance (the same or an earlier `ts`) before ReadCarmen refuses the
// log's timestamps: Radish's orebro and freiburg-campus logs carry 0 on every
// line, others round them to the second; the intel log has 4 in 909.
inline constexpr double kMaxStalledScans = 0.05;

// Reads a CARMEN log (plain or gzip). Modalities: {laser_modality} or
// {laser_modality, odom_modality}. Messages read:
//   FLASER n r1..rn x y theta odom_x odom_y odom_theta ts host logger_ts
//   ROBOTLASER1 laser_type start_angle fov angular_res max_range accuracy
//     remission_mode n r1..rn m rem1..remm laser_x laser_y laser_theta
//     robot_x robot_y robot_theta tv rv forward_safety side_safety turn_axis
//     ts host logger_ts
//   ODOM x y theta tv rv accel ts host logger_ts
// A scan gives a laser sample: values the n ranges (n >= 1), pose the laser's
// (corrected) pose x y theta. The stream's geometry of the laser modality is
// ROBOTLASER1's (start_angle, angular_res, max_range), or for FLASER, which
// says none, CARMEN's convention: first beam at -90 degrees, 180 / n degrees
// apart, and as the maximum range the largest reading of the log (a
// scanner's no-return value). Every scan of a log has the same geometry and
// beam count, or the log is a LogError naming the line. ROBOTLASER1's fov (radians, in (0, 2 pi])
// goes into the stream's scan_fov_deg, in degrees to 0.01, for the laser modality; a log whose
// ROBOTLASER1 lines give fields of view more than 0.01 degrees apart is a LogError naming the line
// (FLASER says none: 180 degrees by CARMEN's convention, the front end's default). An ODOM line
// gives an odometry sample: values (x, y, cos theta, sin theta), pose (x, y, theta). t is the `ts`
// field. Blank lines, comments (#) and other messages (PARAM, SYNC, NEFF, TRUEPOS, RLASER,
// ...) are ignored. So is, unless keep_pose_echoes, an ODOM line that directly
// follows a scan, repeats its pose exactly and has a time before the scan's:
// the Radish corrected logs write one after every scan, with time 0.
// A line with a wrong number of fields, a non-numeric or non-finite number, a
// bad count or a negative range is malformed: it is skipped and counted in
// `skipped`, or, when strict, a LogError "file:line: TYPE: problem". Samples
// are sorted by time; equal times keep the order of the file. Timestamps
// that do not advance (more than kMaxStalledScans of consecutive scans, or
// all scans at one time) are a LogError that names the remedy, --rate HZ
// (options.rate_hz > 0), unless rate_hz is given. Throws
// std::invalid_argument for an invalid or repeated modality name, LogError as
// ReadLines does.
ratem::SampleStream ReadCarmen(const std::string& path, const CarmenOptions& options = {});

}  // namespace ratem::io
