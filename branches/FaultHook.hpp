#pragma once
#include <string>

#include "kinds/BranchKind.hpp"

namespace grainfork {

/// TEST HOOK, not a feature: lets the isolation tests make one branch process crash, hang or
/// fail. `grainfork branch-exec` reads the environment variable GRAINFORK_TEST_BRANCH_FAULT, a
/// comma-separated list of rules `MODE:KIND[@STEM][:N]`:
///   MODE  crash (abort(), killed by SIGABRT), hang (sleeps until killed), fail (exit 1)
///   KIND  a branch kind or `*`
///   STEM  only jobs whose directory path contains STEM (a snapshot stem, or a run's name)
///   N     only attempts 1 … N (so `crash:relaxation:1` crashes once, then the retry succeeds)
/// Unset or empty: no effect. A malformed value is a user error (grainfork::Error).
enum class Fault { None, Crash, Hang, Fail };

/// The fault the rules in `spec` (the variable's value) assign to this job (`job_dir`: its
/// absolute directory).
Fault fault_for(const std::string& rules, const BranchKind& kind, const std::string& job_dir,
                int attempt);

/// Applies fault_for(getenv(GRAINFORK_TEST_BRANCH_FAULT), ...): aborts, hangs or exits(1).
void apply_test_fault(const BranchKind& kind, const std::string& job_dir, int attempt);

}  // namespace grainfork
