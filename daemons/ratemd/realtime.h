#pragma once

#include "daemon_options.h"

namespace ratem::daemon {

// The one place that sets realtime parameters: SCHED_FIFO priority, CPU
// affinity and mlockall, as configured. A refusal (no privilege, no such CPU)
// is logged as a warning, never fatal.
void ApplyRealtime(const RealtimeOptions& options);

}  // namespace ratem::daemon
