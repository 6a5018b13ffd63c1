#pragma once
// The registered contact laws as a GoogleTest type list, for typed tests that run one body for
// every law (TYPED_TEST_SUITE(Suite, test::AllLaws, test::LawName)): a law added to the registry
// (engine/ContactLaw.hpp) is picked up by every such test without being named.
#include <gtest/gtest.h>

#include <string>

#include "engine/ContactLaw.hpp"

namespace grainfork::test {

using AllLaws = Laws::Apply<::testing::Types>;

/// Test names from law names ("hertz-tsuji" -> "hertz_tsuji").
struct LawName {
    template <class L>
    static std::string GetName(int) {
        std::string n = L::name;
        for (char& c : n)
            if (c == '-') c = '_';
        return n;
    }
};

}  // namespace grainfork::test
