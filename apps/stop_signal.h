// A clean stop on SIGINT or SIGTERM: the handler only records the signal;
// the run's loop checks stop_requested() between steps (or frames), then
// writes its outputs and exits with kInterruptedStatus. The handler is
// installed with SA_RESETHAND: a second signal while the outputs are being
// written takes the default action and ends the process at once (the
// outputs are temporary files renamed when whole, so none is left torn).
#pragma once

namespace hetsim {

inline constexpr int kInterruptedStatus = 4;

void install_stop_handlers();
bool stop_requested();
int stop_signal();  // the signal received, 0 when none
const char* stop_signal_name();  // "SIGINT", "SIGTERM" or ""

}  // namespace hetsim
