#pragma once

namespace ratem {

// Time in seconds. The algorithm never reads a clock: every call takes the
// time of its input as a parameter. Inside ratem-sim it is virtual time; inside
// ratemd it is the daemon's monotonic clock. Only differences of times matter.
using Time = double;

// Durations in seconds.
using Duration = double;

}  // namespace ratem
