// The engine tests run on one OpenMP thread unless OMP_NUM_THREADS says otherwise: their systems
// are small (N ≤ 256), and on a shared, oversubscribed machine OpenMP barriers make such runs
// 10-20x slower with two threads. Thread-count independence is tested explicitly in
// DeterminismTest.cpp, which sets its own thread counts. (Registered before main() runs, as
// GoogleTest's global environments are meant to be with gtest_main.)
#include <gtest/gtest.h>
#include <omp.h>

#include <cstdlib>

namespace {

class SingleThread : public ::testing::Environment {
  public:
    void SetUp() override {
        if (std::getenv("OMP_NUM_THREADS") == nullptr) omp_set_num_threads(1);
    }
};

[[maybe_unused]] ::testing::Environment* const kSingleThread =
    ::testing::AddGlobalTestEnvironment(new SingleThread);

}  // namespace
