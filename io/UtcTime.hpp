#pragma once
#include <string>

namespace grainfork {

/// The current time as ISO 8601 UTC to the second, "2026-05-01T12:00:00Z": the time stamps of
/// snapshot provenance, archive manifests and branch results.
std::string utc_timestamp();

}  // namespace grainfork
