#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "common/option_table.h"
#include "common/samples.h"
#include "scan/geometry.h"

namespace ratem::world {

// The simulated robot is a circle of this radius, in metres.
inline constexpr double kRobotRadius = 0.25;
// Standard deviation of the external laser's range noise, in metres.
inline constexpr double kExternalNoise = 0.01;

// What the world simulates and for how long: the keys of section [world]
// (WorldOptionTable). Field names are those of the error messages.
struct WorldOptions {
  std::uint64_t seed = 1;
  double duration_s = 600;  // virtual seconds to simulate
  // Each sensor's own rate; each period jitters by +-10 %.
  double laser_hz = 5, sonar_hz = 8, external_hz = 5;
  int laser_beams = 90;     // over 180 degrees in front of the robot
  int sonar_count = 16;     // ring, evenly spaced; each reading = min over a ~15 degree cone
  int external_beams = 90;  // the fixed external laser scans 180 degrees
  double laser_range_m = 8, sonar_range_m = 5, external_range_m = 4;
  double laser_noise_m = 0.02, sonar_noise_m = 0.05;  // Gaussian range noise
  double speed_mps = 0.4;  // nominal forward speed; varies (drift) along the way
  bool external = true;    // false: the external laser produces no samples
};

// The three sensor modalities, as TimedSample::modality.
enum Modality : std::uint32_t { kLaser = 0, kSonar = 1, kExternal = 2 };
inline constexpr std::uint32_t kModalityCount = 3;

// "laser", "sonar", "external"; "unknown" for any other value.
const char* ModalityName(std::uint32_t m);

// A named axis-aligned region of the environment (a room or the corridor).
struct Room {
  std::string name;
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// The [world] keys, one per field (common/option_table.h): their binding
// (config/world_config.h), ranges, help and listing.
OptionTable<WorldOptions> WorldOptionTable();

// Throws std::invalid_argument (an OptionsError) naming the first field out
// of its range in WorldOptionTable(), as WorldOptions spells it
// ("duration_s: must be >= 0 seconds (got -1)"): duration_s >= 0; rates in
// (0, 1000]; beams and sonar_count in [1, 4096] (the largest sample a sensor
// port takes); ranges in (0, 100]; noises in [0, 1]; speed_mps in (0, 2]; all
// finite.
void Validate(const WorldOptions& options);

// A closed static 20 m x 12 m environment of four rooms and a corridor, with
// a robot strolling under a wall-following exploration behaviour, sampled by
// an on-board laser, a sonar ring and an external laser fixed on a wall.
class World {
 public:
  // Validates the options (see Validate) and places the robot in the corridor.
  explicit World(const WorldOptions& options);

  // The next sample of any sensor, in non-decreasing time order (ties: lower
  // modality first); nullopt once the next sample would come after duration_s.
  // Deterministic for the options. A TimedSample (common/samples.h): t in
  // virtual seconds since the start; modality a Modality; values the ranges
  // in metres, each in [0, that sensor's range] (computed in float); pose the
  // robot's true pose at t (always set; heading in (-pi, pi]);
  // in_external_range: some beam of the external laser returns from the
  // robot at t (a beam passing within 0.8 kRobotRadius of its centre, with
  // that centre within external_range_m and the robot nearer than the
  // background). Exactly then the external scan differs from
  // external_background() by more than noise.
  std::optional<TimedSample> Next();

  // Every wall and obstacle edge as a segment x0, y0, x1, y1.
  const std::vector<std::array<double, 4>>& walls() const { return walls_; }
  // The rooms and the corridor; every free point lies in exactly one.
  const std::vector<Room>& rooms() const { return rooms_; }
  // The index into rooms() of the region holding (x, y), or -1 outside all.
  int RoomAt(double x, double y) const;
  // Where the external laser sits; its 180-degree scan is centred on theta.
  Pose external_pose() const { return external_pose_; }
  // The external laser's noise-free scan of the empty environment.
  const std::vector<float>& external_background() const { return external_background_; }
  // The robot's true pose at the time of the last sample (at start: t = 0).
  Pose robot_pose() const { return pose_; }
  // The number of values of a sample of modality m (0 for an unknown one).
  std::size_t Dimension(std::uint32_t m) const;
  // The beam geometry of the lasers' scans (kLaser, kExternal: their beams
  // spread over 180 degrees with both ends included, 180 / (n - 1) degrees
  // apart; a range at the sensor's range is no return); nullopt for the
  // sonar ring (each reading the nearest over a cone) and unknown ones.
  std::optional<scan::Geometry> ScanGeometry(std::uint32_t m) const;
  // The options in force.
  const WorldOptions& options() const { return options_; }

 private:
  // One sensor's schedule and its own random streams.
  struct Sensor {
    double period = 0;
    double next_t = 0;
    bool enabled = false;
    std::mt19937_64 timing;
    std::mt19937_64 noise;
  };

  // Behaviour modes of the exploration controller.
  enum class Mode { kFollow, kStraight, kEscape };

  // The distance from (x, y) along `angle` to the nearest wall, at most max_range.
  double Cast(double x, double y, double angle, double max_range) const;
  // The distance from (x, y) to the nearest wall or to the external laser's housing.
  double Clearance(double x, double y) const;
  // The robot's pose at t, for t within the last integration step.
  Pose InterpolatedPose(double t) const;
  // Advances the robot by one integration step, running the behaviour when due.
  void Step();
  // The exploration behaviour: sets the command (v_, omega_) from the ranges.
  void Control();
  // Its steps, in this order (see world.cc). Sensing: what one control step
  // senses, from the followed side.
  struct Ranges;
  Ranges Sense(const Pose& p) const;
  // The stuck check and the escape.
  bool Stuck(const Pose& p);
  void BeginEscape(const Pose& p, const Ranges& g);
  bool EscapeTurn(const Pose& p);
  // The behaviour modes: Straight and Follow return the turn rate; Follow
  // decides at openings and follows the wall, with the island-lap rule.
  void BeginStraight(double heading);
  double Straight(const Pose& p, const Ranges& g);
  double Follow(const Pose& p, const Ranges& g, double target, double v);
  bool PassOpening(const Ranges& g);
  void TakeOpening(const Ranges& g);
  double FollowWall(const Pose& p, const Ranges& g, double target, double v);
  bool IslandLap(const Pose& p, double sd);
  // Speed shaping and obstacle avoidance: sets the command.
  void Command(const Ranges& g, double v, double omega);
  // The on-board laser's scan, the sonar ring's readings, and the external
  // laser's scan (with noise if add_noise; sets *sees_robot) with the robot at p.
  std::vector<float> LaserScan(const Pose& p);
  std::vector<float> SonarRing(const Pose& p);
  std::vector<float> ExternalScan(const Pose& p, bool add_noise, bool* sees_robot);
  // The range with Gaussian noise, clipped to [0, max_range]; max_range (no
  // return) stays as it is.
  double Noisy(double range, double max_range, double sigma, std::mt19937_64& rng) const;

  WorldOptions options_;
  std::vector<std::array<double, 4>> walls_;
  std::vector<Room> rooms_;
  Pose external_pose_;
  std::vector<float> external_background_;
  std::array<Sensor, kModalityCount> sensors_;
  bool finished_ = false;
  Pose pose_;  // at the last sample

  // Robot state on the integration grid: prev_ at step_ - 1, cur_ at step_.
  std::mt19937_64 motion_;
  std::int64_t step_ = 0;
  Pose prev_, cur_;
  double v_ = 0, omega_ = 0;  // the command in force
  bool blocked_ = false;      // the last step was refused: it would have collided
  int avoid_ = 0;             // turning in place (+1 left, -1 right) until the front is clear
  Mode mode_ = Mode::kFollow;
  int side_ = 1;                                           // +1: wall on the left; -1: on the right
  double bias_ = 0, speed_factor_ = 0, target_drift_ = 0;  // drift processes
  double hold_heading_ = 0;                                // kStraight: heading kept
  double parallel_heading_ = 0;        // heading when last parallel to the followed wall
  double mode_distance_ = 0;           // metres travelled since the mode began
  double mode_time_ = 0;               // seconds since the mode began
  double decision_distance_ = 1e9;     // metres travelled since the last decision
  double side_near_distance_ = 0;      // metres travelled with the followed side close (< 1.6 m)
  double opposite_near_distance_ = 0;  // metres travelled with the opposite side close
  double last_theta_ = 0;              // heading at the last control step
  double turned_ = 0;                  // signed heading change in kFollow since the last reset
  double lap_threshold_ = 0;           // radians of same-side turning that count as an island lap
  std::vector<std::array<double, 2>> history_;  // position every control step, last 10 s
};

}  // namespace ratem::world
