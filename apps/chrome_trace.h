// A traced run as Chrome Trace Event JSON (Perfetto, chrome://tracing): one
// track per thread and one for the device queue.
#pragma once

#include <string>

#include "apps/traced_run.h"

namespace hetsim {

std::string trace_event_json(const TracedRun& run);

}  // namespace hetsim
