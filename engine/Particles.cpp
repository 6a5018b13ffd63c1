#include "engine/Particles.hpp"

#include <numbers>

namespace grainfork {

void Particles::add(std::uint64_t grain_id, double r, double px, double py, double density) {
    const double m = density * std::numbers::pi * r * r;
    id.push_back(grain_id);
    radius.push_back(r);
    mass.push_back(m);
    inertia.push_back(0.5 * m * r * r);
    x.push_back(px);
    y.push_back(py);
    for (auto* v : {&vx, &vy, &omega, &fx, &fy, &torque}) v->push_back(0.0);
    // θ from 0, unless the grains added before this one were not tracking it
    if (theta.size() + 1 == id.size()) theta.push_back(0.0);
}

namespace {
template <class T>
void apply(std::vector<T>& v, const std::vector<std::size_t>& perm) {
    std::vector<T> out(v.size());
    for (std::size_t k = 0; k < perm.size(); ++k) out[k] = v[perm[k]];
    v.swap(out);
}
}  // namespace

void Particles::permute(const std::vector<std::size_t>& perm) {
    apply(id, perm);
    for (auto* v : {&radius, &mass, &inertia, &x, &y, &vx, &vy, &omega, &fx, &fy, &torque})
        apply(*v, perm);
    if (tracks_theta()) apply(theta, perm);
}

std::size_t Particles::memory_bytes() const {
    std::size_t b = vector_bytes(id);
    for (const auto* v :
         {&radius, &mass, &inertia, &x, &y, &vx, &vy, &omega, &fx, &fy, &torque, &theta})
        b += vector_bytes(*v);
    return b;
}

}  // namespace grainfork
