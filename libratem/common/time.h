#pragma once

namespace ratem {

// Time in seconds. The algorithm never reads a clock: every call takes the
// time of its input as a parameter. Inside ratem-sim it is virtual time; inside
// ratemd it is the daemon's monotonic clock. Only differences of times matter.
using Time = double;

// Durations in seconds.
using Duration = double;

// The largest |t| the algorithm accepts (about 31 700 years): any difference
// of two accepted times is finite, so no delay line or edge can hold an
// infinite delay. Unix time in seconds is far inside it.
inline constexpr Time kMaxTime = 1e12;

// True for a finite time within [-kMaxTime, kMaxTime].
inline bool IsValidTime(Time t) {
  return t >= -kMaxTime && t <= kMaxTime;  // false for NaN
}

}  // namespace ratem
