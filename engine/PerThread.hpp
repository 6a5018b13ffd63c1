#pragma once
#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace grainfork {

/// A barrier of the enclosing parallel region's team, skipped when the team is one thread
/// (libgomp's team barrier makes a futex system call even then: four per step, ~10% of a step
/// at N = 1e3 on a VM). Every thread of a team takes the same branch.
inline void team_barrier() {
    if (omp_get_num_threads() > 1) {
#pragma omp barrier
    }
}

/// One value per thread of a parallel region, each on its own cache line (no false sharing):
/// threads write theirs, and after a barrier every thread reads all of them and reaches the same
/// decision.
template <class T>
class PerThread {
  public:
    /// Room for every thread a parallel region opened now can have. Call outside regions only.
    void fit_team() {
        const std::size_t t = static_cast<std::size_t>(std::max(1, omp_get_max_threads()));
        if (slots_.size() < t) slots_.resize(t);
    }
    /// The calling thread's value.
    T& mine() { return slots_[static_cast<std::size_t>(omp_get_thread_num())].value; }
    /// Thread t's value.
    const T& operator[](int t) const { return slots_[static_cast<std::size_t>(t)].value; }

  private:
    struct alignas(64) Slot {
        T value;
    };
    std::vector<Slot> slots_;
};

}  // namespace grainfork
