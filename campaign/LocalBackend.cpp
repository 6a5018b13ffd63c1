#include <unistd.h>

#include <climits>

#include "campaign/Backends.hpp"
#include "engine/Error.hpp"

namespace grainfork {

namespace fs = std::filesystem;

std::string self_executable() {
    char buf[PATH_MAX];
    const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) throw Error("cannot read /proc/self/exe (the path of this executable)");
    return std::string(buf, static_cast<std::size_t>(n));
}

LocalBackend::LocalBackend(fs::path dir, std::vector<std::string> command, unsigned jobs)
    : dir_(std::move(dir)), pool_(LocalPoolOptions{std::move(command), jobs, 1, 0}) {
    fs::create_directories(dir_ / campaign_layout::kLogs);
}

std::string LocalBackend::submit(const TaskUnit& unit, const std::vector<std::size_t>& items,
                                 const std::vector<std::string>& after, int attempt) {
    if (!after.empty())
        throw Error("local backend: dependencies on running tasks are not supported");
    const std::string handle = "local-" + std::to_string(next_);
    for (std::size_t i : items) {
        ExecJob j;
        j.id = next_++;
        j.args = {unit.id, "--index", std::to_string(i)};
        j.attempt = attempt;
        j.log_file = dir_ / campaign_layout::kLogs /
                     (unit.file_stem() + (unit.is_array() ? "_" + std::to_string(i) : "") + ".log");
        jobs_[j.id] = {handle, i};
        pool_.submit(j);
    }
    return handle;
}

std::vector<EndedItem> LocalBackend::poll(const std::vector<Submission>&,
                                          std::chrono::milliseconds wait) {
    std::vector<EndedItem> out;
    for (const ExecResult& r : pool_.poll(wait)) {
        const auto it = jobs_.find(r.id);
        if (it == jobs_.end()) continue;
        out.push_back({it->second.first, it->second.second, r.describe()});
        jobs_.erase(it);
    }
    return out;
}

void LocalBackend::cancel(const Submission&, const std::vector<std::size_t>&) {
    throw Error(
        "local backend: cancel of single tasks is not supported (it never holds queued "
        "dependents)");
}

}  // namespace grainfork
