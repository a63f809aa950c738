#pragma once

#include <chrono>

namespace ratem::tools {

// The steady clock in seconds (for net::Sessions' `now`).
inline double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The wall clock in seconds since 1970 (arrival times, net::Sessions' `wall`).
inline double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace ratem::tools
