#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "engine/State.hpp"

namespace grainfork {

/// Lowercase hex SHA-256 of canonical_state_bytes(s): every field of State (all of it is
/// dynamics-relevant), nothing of a snapshot's provenance. Two states have the same hash iff
/// they are equal bit for bit, field by field, in storage order (a state with its grains
/// stored in another order hashes differently; grainfork's storage order is deterministic).
/// The encoding is defined in docs/snapshot-format.md §5 ("grainfork.state.v1").
std::string state_hash(const State& s);

/// The canonical byte encoding that state_hash() digests: the ASCII tag
/// "grainfork.state.v1" and a NUL, then every field in declaration order, little-endian:
/// integers at their width, doubles as IEEE-754 bit patterns (so -0.0 and NaN payloads count),
/// bools as one byte 0/1, enums as u32 enumerator values, strings and vectors as a u64 length
/// then their contents. Meant for tests and debugging (diff two states); state_hash() streams
/// it without building it.
std::vector<std::uint8_t> canonical_state_bytes(const State& s);

/// Bitwise equality (what state_hash equality means): unlike State::operator==, NaN equals an
/// identical NaN and -0.0 differs from 0.0.
bool bitwise_equal(const State& a, const State& b);

}  // namespace grainfork
