#include "realtime.h"

#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace ratem::daemon {

void ApplyRealtime(const RealtimeOptions& o) {
  if (o.priority > 0) {
    sched_param p{};
    p.sched_priority = o.priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0) {
      spdlog::warn("realtime: SCHED_FIFO priority {} refused: {} (running without it)", o.priority,
                   std::strerror(errno));
    } else {
      spdlog::info("realtime: SCHED_FIFO priority {}", o.priority);
    }
  }
  if (o.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(o.cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) {
      spdlog::warn("realtime: affinity to CPU {} refused: {} (running unpinned)", o.cpu,
                   std::strerror(errno));
    } else {
      spdlog::info("realtime: pinned to CPU {}", o.cpu);
    }
  }
  if (o.mlockall) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      spdlog::warn("realtime: mlockall refused: {} (memory may be paged)", std::strerror(errno));
    } else {
      spdlog::info("realtime: memory locked");
    }
  }
}

}  // namespace ratem::daemon
