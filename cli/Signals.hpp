#pragma once
#include <atomic>

namespace grainfork::cli {

/// Installs SIGINT/SIGTERM handlers that set the returned flag (the run loop polls it between
/// steps, writes a checkpoint and exits with kInterrupted, as a cluster preemption expects).
const std::atomic<bool>* install_stop_handlers();

}  // namespace grainfork::cli
