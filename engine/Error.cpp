#include "engine/Error.hpp"

#include <cstdio>

namespace grainfork {

void require(bool ok, const std::string& field, double value, const std::string& allowed) {
    if (ok) return;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", value);
    throw Error(field + " = " + buf + ": must be " + allowed);
}

}  // namespace grainfork
