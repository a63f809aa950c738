#include "world/world.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>
#include <string>
#include <string_view>

namespace ratem::world {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr double kStep = 0.02;       // seconds per integration step
constexpr int kStepsPerControl = 5;  // the controller runs at 10 Hz
constexpr double kControlPeriod = kStep * kStepsPerControl;
constexpr double kControlRange = 8.0;  // the behaviour's own ranges, metres
constexpr int kControlRays = 48;       // 7.5 degrees apart, all around
constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr double kMargin = 0.03;         // extra clearance a step must keep, metres
constexpr double kWallThickness = 0.12;  // interior walls, metres
constexpr double kMaxOmega = 1.5;        // rad/s
constexpr std::size_t kMaxValues =
    4096;  // the largest sample a sensor port takes (net::kMaxScanValues)

// The controller's drift processes (Ornstein-Uhlenbeck): deviation and correlation time.
constexpr double kBiasSigma = 0.06;      // turn-rate bias, rad/s
constexpr double kBiasTau = 4.0;         // seconds
constexpr double kSpeedSigma = 0.12;     // speed factor, relative to options.speed_mps
constexpr double kSpeedTau = 8.0;        // seconds
constexpr double kTargetSigma = 0.1;     // wall distance kept, metres
constexpr double kTargetTau = 12.0;      // seconds
constexpr double kTarget = 0.8;          // nominal wall distance kept, metres
constexpr double kTargetMin = 0.6;       // the drifting wall distance at least, metres
constexpr double kTargetMax = 1.0;       // and at most, metres
constexpr double kSpeedFactorMin = 0.6;  // the drifting speed at least this of speed_mps
constexpr double kSpeedFactorMax = 1.3;  // and at most this

// Sensing: the windows of the derived distances, as angles from the heading.
constexpr double kAngleSlack = 1e-9;        // rays on a window's edge belong to it, radians
constexpr double kFrontCone = 30.0 * kDeg;  // front: within this of the heading
constexpr double kSideAngle = 90.0 * kDeg;  // the followed side's normal; the opposite's is minus
constexpr double kSideWindow = 7.5 * kDeg;  // side and opposite: within this of kSideAngle
constexpr double kCurvatureSlack = 1e-9;    // a parabola flatter than this is not refined
constexpr std::size_t kHistory = 100;       // control steps of history: 10 s
constexpr double kStillRadius = 0.35;       // stuck: all of the history within this, metres

// Escape: turn in place towards the widest ray, then go straight.
constexpr double kEscapeJitterDeg = 60.0;  // heading: the widest ray's +- half this, degrees
constexpr double kEscapeTurn = 1.0;        // turn rate, rad/s
constexpr double kEscapeAligned = 0.15;    // heading error at which the turn ends, radians
constexpr double kEscapeTimeout = 6.0;     // the turn ends after this anyway, seconds

// Straight: hold a heading until a wall is ahead or reacquired on the followed side.
constexpr double kHoldGain = 1.5;        // turn rate per radian of heading error
constexpr double kStraightFront = 1.0;   // straight ends when the front is nearer, metres
constexpr double kStraightMax = 5.0;     // or after this far, metres
constexpr double kReacquireAfter = 1.2;  // or, after this far, when the wall is reacquired, m
constexpr double kReacquireFrom = 45.0 * kDeg;  // reacquired: a ray on the followed side from
constexpr double kReacquireTo = 110.0 * kDeg;   // this angle to this one
constexpr double kReacquireRange = 1.5;         // is nearer than this, metres

// Follow: decisions at openings, where a side's wall ends.
constexpr double kDecisionProbability = 0.3;  // chance of passing / taking an opening
constexpr double kSideNear = 1.6;             // the followed side's wall is near within this, m
constexpr double kSideOpen = 2.6;             // its wall has ended beyond this: opening, metres
constexpr double kOppositeNear = 2.2;         // the opposite side's wall is near within this, m
constexpr double kOppositeOpen = 3.0;         // its wall has ended beyond this: opening, metres
constexpr double kWallAlong = 1.0;            // an opening counts after this far along its wall, m
constexpr double kDecisionSpacing = 2.0;      // metres travelled between decisions

// Follow: steering along the wall.
constexpr double kLost = 2.5;              // no wall on the side beyond this, metres
constexpr double kLostRadius = 3.0;        // lost: circle towards the side at this radius, m
constexpr double kMaxDistanceError = 0.6;  // the distance error steered by is clamped to this, m
constexpr double kAngleGain = 1.6;         // turn rate per radian of the wall's angle off parallel
constexpr double kDistanceGain = 1.2;      // turn rate per metre of distance error
constexpr double kParallelAngle = 10.0 * kDeg;  // the wall's angle off parallel within this
constexpr double kParallelRange = 1.2;          // and the wall nearer than this: parallel, m
constexpr double kLapExitDeg = 30.0;            // leaving an island: turn away by this, degrees
constexpr double kLapExitSpreadDeg = 60.0;      // plus up to this more, degrees

// Speed shaping and obstacle avoidance.
constexpr double kOmegaNoise = 0.05;     // turn-rate noise, rad/s
constexpr double kSlowFront = 0.4;       // slowest with the front this near, metres
constexpr double kSlowSpan = 0.8;        // full speed with the front this much further, metres
constexpr double kMinSlowFactor = 0.15;  // the slowest, relative to the nominal speed
constexpr double kTurnSlowdown = 0.4;    // speed lost per rad/s of turning, relative
constexpr double kMinTurnFactor = 0.3;   // the slowest in a turn, relative
constexpr double kAvoidFront = 0.45;     // turn in place when the front is nearer, metres
constexpr double kAvoidClear = 0.7;      // until it is further than this, metres
constexpr double kRoomCap = 3.0;         // a ray counts for a side's room up to this, metres

// The angle in (-pi, pi].
double Wrap(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

// A uniform double in [0, 1), independent of the standard library.
double Uniform(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// A standard normal deviate (Box-Muller), independent of the standard library.
double Normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - Uniform(rng);
  const double u2 = Uniform(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

// One step of an Ornstein-Uhlenbeck process of stationary deviation sigma
// and correlation time tau.
double Ou(double x, double sigma, double tau, double dt, std::mt19937_64& rng) {
  return x - x * dt / tau + sigma * std::sqrt(2.0 * dt / tau) * Normal(rng);
}

// A generator for one purpose of one seed (splitmix64 of both).
std::mt19937_64 Stream(std::uint64_t seed, std::uint64_t purpose) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (purpose + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return std::mt19937_64(z ^ (z >> 31));
}

// Appends the four edges of the box [x0, x1] x [y0, y1].
void AddBox(std::vector<std::array<double, 4>>& walls, double x0, double y0, double x1, double y1) {
  walls.push_back({x0, y0, x1, y0});
  walls.push_back({x1, y0, x1, y1});
  walls.push_back({x1, y1, x0, y1});
  walls.push_back({x0, y1, x0, y0});
}

// Appends a wall along the axis-parallel line (x0, y0)-(x1, y1), as a box
// kWallThickness thick centred on it.
void AddWall(std::vector<std::array<double, 4>>& walls, double x0, double y0, double x1,
             double y1) {
  const double h = kWallThickness / 2.0;
  if (y0 == y1)
    AddBox(walls, std::min(x0, x1), y0 - h, std::max(x0, x1), y0 + h);
  else
    AddBox(walls, x0 - h, std::min(y0, y1), x0 + h, std::max(y0, y1));
}

// Distance along the ray (x, y) + t (c, s), t >= 0, to the segment; +inf if it misses.
double RaySegment(double x, double y, double c, double s, const std::array<double, 4>& w) {
  const double ex = w[2] - w[0], ey = w[3] - w[1];
  const double den = c * ey - s * ex;
  if (std::abs(den) < 1e-12)
    return std::numeric_limits<double>::infinity();
  const double qx = w[0] - x, qy = w[1] - y;
  const double t = (qx * ey - qy * ex) / den;
  const double u = (qx * s - qy * c) / den;
  if (t < 0.0 || u < 0.0 || u > 1.0)
    return std::numeric_limits<double>::infinity();
  return t;
}

// Distance from (x, y) to the segment.
double PointSegment(double x, double y, const std::array<double, 4>& w) {
  const double ex = w[2] - w[0], ey = w[3] - w[1];
  const double len2 = ex * ex + ey * ey;
  double u = len2 > 0.0 ? ((x - w[0]) * ex + (y - w[1]) * ey) / len2 : 0.0;
  u = std::clamp(u, 0.0, 1.0);
  return std::hypot(x - (w[0] + u * ex), y - (w[1] + u * ey));
}

// The angle of beam i of n spread evenly over 180 degrees centred on heading.
double FanAngle(double heading, int i, int n) {
  if (n == 1)
    return heading;
  return heading - kPi / 2.0 + kPi * static_cast<double>(i) / static_cast<double>(n - 1);
}

}  // namespace

const char* ModalityName(std::uint32_t m) {
  switch (m) {
    case kLaser:
      return "laser";
    case kSonar:
      return "sonar";
    case kExternal:
      return "external";
    default:
      return "unknown";
  }
}

namespace {

using W = WorldOptions;

// The ranges the sensors share.
constexpr Range kRate = Range::OpenClosed(0, 1000, "Hz");
constexpr Range kCount = Range::Closed(1, static_cast<double>(kMaxValues));
constexpr Range kReach = Range::OpenClosed(0, 100, "m");
constexpr Range kNoise = Range::Closed(0, 1, "m");

// In the order of the key listing and of Validate. None enters a snapshot
// fingerprint: the world is no part of what a daemon learns.
const OptionSpec<W> kTable[] = {
    {"world.seed", Uint64Field<W>{&W::seed}, Range::Any(),
     "random seed; the run is deterministic for a seed"},
    {"world.duration_s", FloatField<W>{&W::duration_s}, Range::AtLeast(0, "seconds"),
     "virtual time to simulate"},
    {"world.laser_hz", FloatField<W>{&W::laser_hz}, kRate,
     "on-board laser scans per second (each period jitters +-10 %)"},
    {"world.sonar_hz", FloatField<W>{&W::sonar_hz}, kRate, "sonar ring readings per second"},
    {"world.external_hz", FloatField<W>{&W::external_hz}, kRate, "external laser scans per second"},
    {"world.laser_beams", IntField<W>{&W::laser_beams}, kCount,
     "on-board laser beams over 180 degrees"},
    {"world.sonar_count", IntField<W>{&W::sonar_count}, kCount, "sonars in the ring"},
    {"world.external_beams", IntField<W>{&W::external_beams}, kCount,
     "external laser beams over 180 degrees"},
    {"world.laser_range_m", FloatField<W>{&W::laser_range_m}, kReach, "on-board laser range"},
    {"world.sonar_range_m", FloatField<W>{&W::sonar_range_m}, kReach, "sonar range"},
    {"world.external_range_m", FloatField<W>{&W::external_range_m}, kReach, "external laser range"},
    {"world.laser_noise_m", FloatField<W>{&W::laser_noise_m}, kNoise,
     "on-board laser Gaussian range noise"},
    {"world.sonar_noise_m", FloatField<W>{&W::sonar_noise_m}, kNoise, "sonar Gaussian range noise"},
    {"world.speed_mps", FloatField<W>{&W::speed_mps}, Range::OpenClosed(0, 2, "m/s"),
     "the robot's nominal forward speed"},
    {"world.external", BoolField<W>{&W::external}, Range::Any(),
     "false: the external laser produces no samples"},
};

// Names every member of WorldOptions, so that a new one fails to compile here
// until the table above (and this list) has it.
[[maybe_unused]] void EveryMemberIsInTheTable(const W& o) {
  [[maybe_unused]] const auto& [seed, duration_s, laser_hz, sonar_hz, external_hz, laser_beams,
                                sonar_count, external_beams, laser_range_m, sonar_range_m,
                                external_range_m, laser_noise_m, sonar_noise_m, speed_mps,
                                external] = o;
  static_assert(std::size(kTable) == 15);
}

// The field of a key, as WorldOptions and Validate's messages name it.
std::string FieldOf(std::string_view key) {
  return std::string(key.substr(key.find('.') + 1));
}

}  // namespace

OptionTable<WorldOptions> WorldOptionTable() {
  return kTable;
}

void Validate(const WorldOptions& options) {
  ValidateRanges(WorldOptionTable(), options, &FieldOf);
}

World::World(const WorldOptions& options) : options_(options) {
  Validate(options_);

  // Outer boundary, 20 m x 12 m.
  walls_ = {{0, 0, 20, 0}, {20, 0, 20, 12}, {20, 12, 0, 12}, {0, 12, 0, 0}};
  // Interior walls, kWallThickness thick, centred on these lines.
  // North corridor wall (y = 7), doorways into A (x 2..3.8) and B (x 15.5..17.3).
  AddWall(walls_, 0, 7, 2, 7);
  AddWall(walls_, 3.8, 7, 15.5, 7);
  AddWall(walls_, 17.3, 7, 20, 7);
  // Wall between A and B (x = 10), doorway at y 9..10.8.
  AddWall(walls_, 10, 7, 10, 9);
  AddWall(walls_, 10, 10.8, 10, 12);
  // South corridor wall (y = 5), doorways into C (x 3.2..5) and D (x 14.5..16.3).
  AddWall(walls_, 0, 5, 3.2, 5);
  AddWall(walls_, 5, 5, 14.5, 5);
  AddWall(walls_, 16.3, 5, 20, 5);
  // Wall between C and D (x = 12), doorway at y 1.6..3.4.
  AddWall(walls_, 12, 0, 12, 1.6);
  AddWall(walls_, 12, 3.4, 12, 5);
  // Static obstacles: a box in A, a crate in C, a box in D, a column in B and
  // a cabinet against B's north wall.
  AddBox(walls_, 5.5, 9.1, 6.5, 10.1);
  AddBox(walls_, 7.0, 1.8, 8.2, 2.8);
  AddBox(walls_, 17.0, 2.0, 18.0, 3.0);
  AddBox(walls_, 13.5, 9.3, 14.1, 9.9);
  walls_.push_back({17, 12, 17, 11.4});
  walls_.push_back({17, 11.4, 19, 11.4});
  walls_.push_back({19, 11.4, 19, 12});

  rooms_ = {{"A", 0, 7, 10, 12},
            {"B", 10, 7, 20, 12},
            {"corridor", 0, 5, 20, 7},
            {"C", 0, 0, 12, 5},
            {"D", 12, 0, 20, 5}};

  // The external laser: on the corridor's north wall by the doorway into A,
  // 5 cm off it, looking south over the corridor's west section and through
  // the doorway into C.
  external_pose_ = {4.5, 7.0 - kWallThickness / 2.0 - 0.05, -kPi / 2.0};
  external_background_.resize(static_cast<std::size_t>(options_.external_beams));
  for (int i = 0; i < options_.external_beams; ++i) {
    external_background_[static_cast<std::size_t>(i)] = static_cast<float>(Cast(
        external_pose_.x, external_pose_.y,
        FanAngle(external_pose_.theta, i, options_.external_beams), options_.external_range_m));
  }

  const std::array<double, kModalityCount> hz = {options_.laser_hz, options_.sonar_hz,
                                                 options_.external_hz};
  for (std::uint32_t m = 0; m < kModalityCount; ++m) {
    Sensor& s = sensors_[m];
    s.period = 1.0 / hz[m];
    s.enabled = m != kExternal || options_.external;
    s.timing = Stream(options_.seed, 10 + m);
    s.noise = Stream(options_.seed, 20 + m);
    s.next_t = s.period * Uniform(s.timing);
  }

  motion_ = Stream(options_.seed, 1);
  cur_ = {1.2 + 0.3 * Uniform(motion_), 5.7 + 0.6 * Uniform(motion_),
          (Uniform(motion_) - 0.5) * 0.5};
  prev_ = cur_;
  pose_ = cur_;
  side_ = Uniform(motion_) < 0.5 ? 1 : -1;
  speed_factor_ = kSpeedSigma * Normal(motion_);
  target_drift_ = kTargetSigma * Normal(motion_);
  parallel_heading_ = cur_.theta;
  lap_threshold_ = 2.0 * kPi * (1.0 + Uniform(motion_));
}

int World::RoomAt(double x, double y) const {
  for (std::size_t i = 0; i < rooms_.size(); ++i) {
    const Room& r = rooms_[i];
    if (x >= r.x0 && x <= r.x1 && y >= r.y0 && y <= r.y1)
      return static_cast<int>(i);
  }
  return -1;
}

std::optional<scan::Geometry> World::ScanGeometry(std::uint32_t m) const {
  const auto fan = [](int beams, double range) {
    const double increment = beams > 1 ? kPi / static_cast<double>(beams - 1) : kPi;
    return scan::Geometry{beams > 1 ? -kPi / 2.0 : 0.0, increment, range};
  };
  switch (m) {
    case kLaser:
      return fan(options_.laser_beams, options_.laser_range_m);
    case kExternal:
      return fan(options_.external_beams, options_.external_range_m);
    default:
      return std::nullopt;
  }
}

std::size_t World::Dimension(std::uint32_t m) const {
  switch (m) {
    case kLaser:
      return static_cast<std::size_t>(options_.laser_beams);
    case kSonar:
      return static_cast<std::size_t>(options_.sonar_count);
    case kExternal:
      return static_cast<std::size_t>(options_.external_beams);
    default:
      return 0;
  }
}

// The distance from (x, y) along `angle` to the nearest wall, at most max_range.
double World::Cast(double x, double y, double angle, double max_range) const {
  const double c = std::cos(angle), s = std::sin(angle);
  double best = max_range;
  for (const auto& w : walls_)
    best = std::min(best, RaySegment(x, y, c, s, w));
  return best;
}

// The distance from (x, y) to the nearest wall or to the external laser's housing.
double World::Clearance(double x, double y) const {
  double best = std::hypot(x - external_pose_.x, y - external_pose_.y);
  for (const auto& w : walls_)
    best = std::min(best, PointSegment(x, y, w));
  return best;
}

// The robot's pose at t, interpolated between the grid poses around it.
Pose World::InterpolatedPose(double t) const {
  const double t1 = static_cast<double>(step_) * kStep;
  const double f = std::clamp((t - (t1 - kStep)) / kStep, 0.0, 1.0);
  return {prev_.x + f * (cur_.x - prev_.x), prev_.y + f * (cur_.y - prev_.y),
          Wrap(prev_.theta + f * Wrap(cur_.theta - prev_.theta))};
}

// Advances the robot by one integration step; the controller runs every
// kStepsPerControl steps. A step that would come within kRobotRadius +
// kMargin of a wall only turns.
void World::Step() {
  if (step_ % kStepsPerControl == 0)
    Control();
  prev_ = cur_;
  const double mid = cur_.theta + 0.5 * omega_ * kStep;
  const double nx = cur_.x + v_ * std::cos(mid) * kStep;
  const double ny = cur_.y + v_ * std::sin(mid) * kStep;
  if (v_ > 0.0 && Clearance(nx, ny) >= kRobotRadius + kMargin) {
    cur_.x = nx;
    cur_.y = ny;
    mode_distance_ += v_ * kStep;
    decision_distance_ += v_ * kStep;
  } else if (v_ > 0.0) {
    blocked_ = true;
  }
  cur_.theta = Wrap(cur_.theta + omega_ * kStep);
  ++step_;
}

// What the controller senses at one control step, from the followed side
// of that step.
struct World::Ranges {
  double side = 1;                       // side_ when sensed
  std::array<double, kControlRays> r{};  // the range of ray i, at 2 pi i / kControlRays
  // Ray i's angle from the heading on the followed side (left-handed when
  // side = -1), in (-pi, pi].
  std::array<double, kControlRays> q{};
  double d_front = kInfinity;     // the nearest range within kFrontCone ahead
  double d_opposite = kInfinity;  // the nearest within kSideWindow of the opposite side's normal
  double d_side = kInfinity;      // the nearest within kSideWindow of the followed side's normal
  double d_near = kInfinity;      // the nearest from -kFrontCone round over the followed side
  double q_near = 0;              // its angle, refined between the rays

  // The nearest point as seen from the other side (after a switch of side_),
  // without refinement; leaves *q_other unchanged if there is none.
  void NearestOnOtherSide(double* d, double* q_other) const {
    *d = kInfinity;
    for (std::size_t i = 0; i < r.size(); ++i) {
      double qi = -q[i];
      if (qi <= -kPi + kAngleSlack)
        qi = kPi;
      if (qi >= -kFrontCone - kAngleSlack && r[i] < *d) {
        *d = r[i];
        *q_other = qi;
      }
    }
  }
};

// The ranges all around the robot at p and the distances derived from them.
World::Ranges World::Sense(const Pose& p) const {
  Ranges g;
  g.side = static_cast<double>(side_);
  for (int i = 0; i < kControlRays; ++i) {
    const double a = Wrap(2.0 * kPi * i / kControlRays);
    g.r[static_cast<std::size_t>(i)] = Cast(p.x, p.y, p.theta + a, kControlRange);
    double qi = Wrap(g.side * a);
    if (qi <= -kPi + kAngleSlack)
      qi = kPi;
    g.q[static_cast<std::size_t>(i)] = qi;
  }
  std::size_t near = 0;
  for (std::size_t i = 0; i < g.r.size(); ++i) {
    if (std::abs(g.q[i]) <= kFrontCone + kAngleSlack)
      g.d_front = std::min(g.d_front, g.r[i]);
    if (std::abs(g.q[i] + kSideAngle) <= kSideWindow + kAngleSlack)
      g.d_opposite = std::min(g.d_opposite, g.r[i]);
    if (std::abs(g.q[i] - kSideAngle) <= kSideWindow + kAngleSlack)
      g.d_side = std::min(g.d_side, g.r[i]);
    if (g.q[i] >= -kFrontCone - kAngleSlack && g.r[i] < g.d_near) {
      g.d_near = g.r[i];
      near = i;
    }
  }
  // Refine the nearest point's angle by a parabola through its neighbours.
  g.q_near = g.q[near];
  const double rm = g.r[(near + kControlRays - 1) % kControlRays];
  const double rp = g.r[(near + 1) % kControlRays];
  const double den = rm - 2.0 * g.r[near] + rp;
  if (den > kCurvatureSlack) {
    const double offset = std::clamp(0.5 * (rm - rp) / den, -0.5, 0.5);
    g.q_near += g.side * offset * 2.0 * kPi / kControlRays;
  }
  return g;
}

// Records p in the history; true if the robot has not left kStillRadius of
// it over the whole history, unless it is escaping already.
bool World::Stuck(const Pose& p) {
  history_.push_back({p.x, p.y});
  if (history_.size() > kHistory)
    history_.erase(history_.begin());
  if (mode_ == Mode::kEscape || history_.size() != kHistory)
    return false;
  bool still = true;
  for (const auto& h : history_)
    still = still && std::hypot(h[0] - p.x, h[1] - p.y) < kStillRadius;
  return still;
}

// Starts kEscape towards the widest ray (+- kEscapeJitterDeg / 2), switching
// the followed side at random, and stops.
void World::BeginEscape(const Pose& p, const Ranges& g) {
  std::size_t widest = 0;
  for (std::size_t i = 0; i < g.r.size(); ++i) {
    if (g.r[i] > g.r[widest])
      widest = i;
  }
  mode_ = Mode::kEscape;
  hold_heading_ = Wrap(p.theta + 2.0 * kPi * static_cast<double>(widest) / kControlRays +
                       (Uniform(motion_) - 0.5) * kEscapeJitterDeg * kDeg);
  if (Uniform(motion_) < 0.5)
    side_ = -side_;
  mode_distance_ = 0;
  mode_time_ = 0;
  turned_ = 0;
  history_.clear();
  v_ = 0;
  omega_ = 0;
}

// kEscape: turns in place towards hold_heading_ and returns true (the command
// set) until within kEscapeAligned of it or kEscapeTimeout has passed; then
// switches to kStraight and returns false.
bool World::EscapeTurn(const Pose& p) {
  const double err = Wrap(hold_heading_ - p.theta);
  if (std::abs(err) > kEscapeAligned && mode_time_ < kEscapeTimeout) {
    v_ = 0;
    omega_ = std::copysign(kEscapeTurn, err);
    return true;
  }
  mode_ = Mode::kStraight;
  mode_distance_ = 0;
  mode_time_ = 0;
  return false;
}

// Switches to kStraight holding `heading`.
void World::BeginStraight(double heading) {
  mode_ = Mode::kStraight;
  hold_heading_ = heading;
  mode_distance_ = 0;
  mode_time_ = 0;
  turned_ = 0;
}

// kStraight: the turn rate holding hold_heading_; switches to kFollow (and
// returns 0) when the front is near, after kStraightMax, or when a wall is
// reacquired on the followed side after kReacquireAfter.
double World::Straight(const Pose& p, const Ranges& g) {
  bool reacquired = false;
  for (std::size_t i = 0; i < g.r.size(); ++i) {
    reacquired = reacquired ||
                 (g.q[i] >= kReacquireFrom && g.q[i] <= kReacquireTo && g.r[i] < kReacquireRange);
  }
  if (g.d_front < kStraightFront || mode_distance_ > kStraightMax ||
      (mode_distance_ > kReacquireAfter && reacquired)) {
    mode_ = Mode::kFollow;
    mode_distance_ = 0;
    mode_time_ = 0;
    side_near_distance_ = 0;
    opposite_near_distance_ = 0;
    return 0;
  }
  return kHoldGain * Wrap(hold_heading_ - p.theta);
}

// At an opening of the followed side (its wall near for kWallAlong, then
// ended), decides at random whether to pass it: then goes straight on along
// the wall's last parallel heading and returns true.
bool World::PassOpening(const Ranges& g) {
  if (g.d_side < kSideNear) {
    side_near_distance_ += v_ * kControlPeriod;
    return false;
  }
  bool pass = false;
  if (g.d_side > kSideOpen && side_near_distance_ > kWallAlong &&
      decision_distance_ >= kDecisionSpacing) {
    decision_distance_ = 0;
    if (Uniform(motion_) < kDecisionProbability) {
      BeginStraight(parallel_heading_);
      pass = true;
    }
  }
  side_near_distance_ = 0;
  return pass;
}

// At an opening of the opposite side, decides at random whether to take it:
// then follows that side.
void World::TakeOpening(const Ranges& g) {
  if (g.d_opposite < kOppositeNear) {
    opposite_near_distance_ += v_ * kControlPeriod;
    return;
  }
  if (g.d_opposite > kOppositeOpen && opposite_near_distance_ > kWallAlong &&
      decision_distance_ >= kDecisionSpacing) {
    decision_distance_ = 0;
    if (Uniform(motion_) < kDecisionProbability) {
      side_ = -side_;
      turned_ = 0;
    }
  }
  opposite_near_distance_ = 0;
}

// Adds the heading change since the last control step towards the followed
// side (sd) to turned_; past lap_threshold_ (one to two laps around an
// island) goes straight away from it and returns true.
bool World::IslandLap(const Pose& p, double sd) {
  turned_ = std::max(0.0, turned_ + sd * Wrap(p.theta - last_theta_));
  if (turned_ > lap_threshold_) {
    BeginStraight(Wrap(p.theta - sd * (kLapExitDeg + kLapExitSpreadDeg * Uniform(motion_)) * kDeg));
    lap_threshold_ = 2.0 * kPi * (1.0 + Uniform(motion_));
    return true;
  }
  return false;
}

// kFollow: the turn rate keeping the wall on side_ at `target`, parallel;
// circles towards side_ when no wall is within kLost. May switch to kStraight
// after an island lap.
double World::FollowWall(const Pose& p, const Ranges& g, double target, double v) {
  const double sd = static_cast<double>(side_);
  double d_near = g.d_near;
  double q_near = g.q_near;
  if (sd != g.side)
    g.NearestOnOtherSide(&d_near, &q_near);
  if (d_near > kLost)
    return sd * v / kLostRadius;
  const double phi = q_near - kPi / 2.0;
  const double err = std::clamp(d_near - target, -kMaxDistanceError, kMaxDistanceError);
  const double omega = sd * (kAngleGain * phi + kDistanceGain * err);
  if (std::abs(phi) < kParallelAngle && d_near < kParallelRange)
    parallel_heading_ = p.theta;
  if (IslandLap(p, sd))
    return kHoldGain * Wrap(hold_heading_ - p.theta);
  return omega;
}

// kFollow: the random decisions at openings, then wall following; the turn rate.
double World::Follow(const Pose& p, const Ranges& g, double target, double v) {
  if (PassOpening(g))
    return kHoldGain * Wrap(hold_heading_ - p.theta);
  TakeOpening(g);
  return FollowWall(p, g, target, v);
}

// Sets the command from the behaviour's speed v and turn rate omega: adds
// the bias and noise to omega, slows down before obstacles ahead and in
// tight turns, and turns in place towards the roomier side while blocked.
void World::Command(const Ranges& g, double v, double omega) {
  omega = std::clamp(omega + bias_ + kOmegaNoise * Normal(motion_), -kMaxOmega, kMaxOmega);
  v *= std::clamp((g.d_front - kSlowFront) / kSlowSpan, kMinSlowFactor, 1.0);
  v *= std::max(kMinTurnFactor, 1.0 - kTurnSlowdown * std::abs(omega));
  if (avoid_ == 0 && (g.d_front < kAvoidFront || blocked_)) {
    double left = 0, right = 0;
    for (std::size_t i = 0; i < g.r.size(); ++i) {
      const double a = g.side * g.q[i];
      if (a > kAngleSlack && a <= kPi / 2.0 + kAngleSlack)
        left += std::min(g.r[i], kRoomCap);
      if (a < -kAngleSlack && a >= -kPi / 2.0 - kAngleSlack)
        right += std::min(g.r[i], kRoomCap);
    }
    avoid_ = left >= right ? 1 : -1;
  }
  if (avoid_ != 0 && g.d_front > kAvoidClear && !blocked_)
    avoid_ = 0;
  if (avoid_ != 0) {
    v = 0;
    omega = avoid_;
  }
  blocked_ = false;
  v_ = v;
  omega_ = omega;
}

// The exploration behaviour: follows the wall on side_ at a drifting distance
// of about kTarget, rounds wall ends into openings, and at random (probability
// kDecisionProbability) passes an opening on the followed side or turns into
// one on the other side; leaves an island after one to two laps around it;
// escapes when it has hardly moved for 10 s.
void World::Control() {
  const Pose p = cur_;
  mode_time_ += kControlPeriod;
  bias_ = Ou(bias_, kBiasSigma, kBiasTau, kControlPeriod, motion_);
  speed_factor_ = Ou(speed_factor_, kSpeedSigma, kSpeedTau, kControlPeriod, motion_);
  target_drift_ = Ou(target_drift_, kTargetSigma, kTargetTau, kControlPeriod, motion_);
  const double target = std::clamp(kTarget + target_drift_, kTargetMin, kTargetMax);
  const double v_nominal =
      options_.speed_mps * std::clamp(1.0 + speed_factor_, kSpeedFactorMin, kSpeedFactorMax);

  const Ranges g = Sense(p);
  if (Stuck(p)) {
    BeginEscape(p, g);
    return;
  }
  if (mode_ == Mode::kEscape && EscapeTurn(p))
    return;
  double omega = 0;
  if (mode_ == Mode::kStraight)
    omega = Straight(p, g);
  if (mode_ == Mode::kFollow)
    omega = Follow(p, g, target, v_nominal);
  last_theta_ = p.theta;
  Command(g, v_nominal, omega);
}

// Adds Gaussian noise to a range that hit something, clipped to [0, max_range];
// a range that hit nothing stays max_range.
double World::Noisy(double range, double max_range, double sigma, std::mt19937_64& rng) const {
  if (range >= max_range)
    return max_range;
  return std::clamp(range + sigma * Normal(rng), 0.0, max_range);
}

std::vector<float> World::LaserScan(const Pose& p) {
  const int n = options_.laser_beams;
  std::vector<float> values(static_cast<std::size_t>(n));
  Sensor& sensor = sensors_[kLaser];
  for (int i = 0; i < n; ++i) {
    const double d = Cast(p.x, p.y, FanAngle(p.theta, i, n), options_.laser_range_m);
    values[static_cast<std::size_t>(i)] =
        static_cast<float>(Noisy(d, options_.laser_range_m, options_.laser_noise_m, sensor.noise));
  }
  return values;
}

std::vector<float> World::SonarRing(const Pose& p) {
  const int n = options_.sonar_count;
  std::vector<float> values(static_cast<std::size_t>(n));
  Sensor& sensor = sensors_[kSonar];
  constexpr std::array<double, 5> kCone = {-7.5 * kDeg, -3.75 * kDeg, 0.0, 3.75 * kDeg, 7.5 * kDeg};
  for (int i = 0; i < n; ++i) {
    const double a = p.theta + 2.0 * kPi * i / n;
    const double ox = p.x + kRobotRadius * std::cos(a), oy = p.y + kRobotRadius * std::sin(a);
    double d = options_.sonar_range_m;
    for (double c : kCone)
      d = std::min(d, Cast(ox, oy, a + c, options_.sonar_range_m));
    values[static_cast<std::size_t>(i)] =
        static_cast<float>(Noisy(d, options_.sonar_range_m, options_.sonar_noise_m, sensor.noise));
  }
  return values;
}

// The external laser's ranges with the robot at p: a beam passing within
// 0.8 kRobotRadius of the robot's centre, with that centre within range,
// returns from the robot's surface if that is nearer than the background;
// grazing beams pass. Sets *sees_robot if any beam returns from the robot.
std::vector<float> World::ExternalScan(const Pose& p, bool add_noise, bool* sees_robot) {
  const int n = options_.external_beams;
  const double range = options_.external_range_m;
  std::vector<float> values(static_cast<std::size_t>(n));
  Sensor& sensor = sensors_[kExternal];
  const double wx = p.x - external_pose_.x, wy = p.y - external_pose_.y;
  bool sees = false;
  for (int i = 0; i < n; ++i) {
    const double a = FanAngle(external_pose_.theta, i, n);
    const double c = std::cos(a), s = std::sin(a);
    double d = external_background_[static_cast<std::size_t>(i)];
    const double along = wx * c + wy * s;
    const double off = std::abs(wx * s - wy * c);
    if (along > 0.0 && along <= range && off <= 0.8 * kRobotRadius) {
      const double hit = along - std::sqrt(kRobotRadius * kRobotRadius - off * off);
      if (hit < d) {
        d = std::max(0.0, hit);
        sees = true;
      }
    }
    values[static_cast<std::size_t>(i)] =
        static_cast<float>(add_noise ? Noisy(d, range, kExternalNoise, sensor.noise) : d);
  }
  if (sees_robot)
    *sees_robot = sees;
  return values;
}

std::optional<TimedSample> World::Next() {
  if (finished_)
    return std::nullopt;
  std::uint32_t m = kModalityCount;
  for (std::uint32_t i = 0; i < kModalityCount; ++i) {
    if (sensors_[i].enabled && (m == kModalityCount || sensors_[i].next_t < sensors_[m].next_t))
      m = i;
  }
  if (m == kModalityCount || sensors_[m].next_t > options_.duration_s) {
    finished_ = true;
    return std::nullopt;
  }
  Sensor& sensor = sensors_[m];
  TimedSample sample;
  sample.t = sensor.next_t;
  sample.modality = m;
  while (static_cast<double>(step_) * kStep < sample.t)
    Step();
  pose_ = InterpolatedPose(sample.t);
  sample.pose = pose_;
  std::vector<float> values;
  switch (m) {
    case kLaser:
      values = LaserScan(pose_);
      ExternalScan(pose_, false, &sample.in_external_range);
      break;
    case kSonar:
      values = SonarRing(pose_);
      ExternalScan(pose_, false, &sample.in_external_range);
      break;
    default:
      values = ExternalScan(pose_, true, &sample.in_external_range);
      break;
  }
  sample.values =
      Eigen::Map<const Eigen::VectorXf>(values.data(), static_cast<Eigen::Index>(values.size()))
          .cast<double>();
  sensor.next_t += sensor.period * (1.0 + 0.1 * (2.0 * Uniform(sensor.timing) - 1.0));
  return sample;
}

}  // namespace ratem::world
