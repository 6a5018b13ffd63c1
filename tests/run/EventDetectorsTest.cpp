// The event detectors on synthetic series with known drops, peak, bursts and Z crossings; the
// catalog's CSV and the detectors' state round-trip bitwise; the rewind rules and selectors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "engine/Error.hpp"
#include "run/EventDetectors.hpp"
#include "run/EventRewind.hpp"

using namespace grainfork;
using ::testing::HasSubstr;

namespace {

/// Sample k of a series: step = 10 k, time = 0.5 k, strain = 1e-4 k.
EventSample at(std::uint64_t k, double tau, double ke = 1.0, double z = 3.0, double energy = 0.0,
               std::uint64_t contacts = 100) {
    return {
        10 * k,  0.5 * static_cast<double>(k), 1e-4 * static_cast<double>(k), tau, ke, z, energy,
        contacts};
}

std::vector<CatalogEvent> feed_all(EventDetectors& d, const std::vector<EventSample>& series) {
    std::vector<CatalogEvent> out;
    for (const EventSample& s : series)
        for (CatalogEvent& e : d.feed(s)) out.push_back(std::move(e));
    return out;
}

std::vector<CatalogEvent> of_kind(const std::vector<CatalogEvent>& all, const std::string& kind) {
    std::vector<CatalogEvent> out;
    for (const CatalogEvent& e : all)
        if (e.kind == kind) out.push_back(e);
    return out;
}

EventParams params() {
    EventParams p;
    p.every = 10;
    p.drop_relative = 0.0;
    p.drop_absolute = 0.05;
    p.peak_fraction = 0.2;
    return p;
}

}  // namespace

// τ rises to a peak of 2 at sample 5, falls in 3 steps to 1.4 (a drop of 0.6 with energy and
// contacts released), then a sawtooth: rises of 0.1 per sample and drops of known size; a
// fluctuation of 0.01 stays below the threshold.
TEST(EventDetectors, DropsOfAKnownSawtoothAreFoundWithTheirSizeOnsetAndEnd) {
    std::vector<EventSample> s;
    const double rise[] = {1.0, 1.2, 1.4, 1.6, 1.8, 2.0};
    for (std::uint64_t k = 0; k < 6; ++k) s.push_back(at(k, rise[k], 1, 3, 10.0 * k, 100));
    s.push_back(at(6, 1.8, 1, 3, 40, 97));
    s.push_back(at(7, 1.6, 1, 3, 30, 95));
    s.push_back(at(8, 1.4, 1, 3, 25, 90));  // end of the first drop: 2.0 -> 1.4
    s.push_back(at(9, 1.5));
    s.push_back(at(10, 1.49));  // 0.01: below drop_absolute
    s.push_back(at(11, 1.6));
    s.push_back(at(12, 1.7));
    s.push_back(at(13, 1.45));  // drop of 0.25 in one sample
    s.push_back(at(14, 1.55));
    EventDetectors d(params());
    const auto all = feed_all(d, s);
    const auto drops = of_kind(all, "drop");
    ASSERT_EQ(drops.size(), 2u);
    EXPECT_EQ(drops[0].onset.step, 50u);
    EXPECT_EQ(drops[0].end.step, 80u);
    EXPECT_EQ(drops[0].size, 2.0 - 1.4);
    EXPECT_EQ(drops[0].onset.strain, 5e-4);
    EXPECT_EQ(drops[0].duration(), 1.5);
    EXPECT_EQ(drops[0].energy_released(), 50.0 - 25.0);
    EXPECT_EQ(drops[0].contacts_lost(), 10);
    EXPECT_EQ(drops[1].onset.step, 120u);
    EXPECT_EQ(drops[1].end.step, 130u);
    EXPECT_EQ(drops[1].size, 1.7 - 1.45);
    // the tau before minus the tau after is the size, for every drop
    for (const auto& e : drops) EXPECT_EQ(e.onset.tau - e.end.tau, e.size);
    // ids in order of confirmation; a drop is confirmed at the first sample after its end
    for (std::size_t k = 0; k < all.size(); ++k) EXPECT_EQ(all[k].id, k + 1);
    EXPECT_EQ(d.confirmed(), all.size());
}

TEST(EventDetectors, RelativeThresholdIsAFractionOfTheOnsetStress) {
    EventParams p = params();
    p.drop_absolute = 0.0;
    p.drop_relative = 0.1;
    EventDetectors d(p);
    // drops of 9% and 11% of the onset stress 1.0
    const auto all =
        feed_all(d, {at(0, 0.5), at(1, 1.0), at(2, 0.91), at(3, 1.0), at(4, 0.89), at(5, 0.95)});
    const auto drops = of_kind(all, "drop");
    ASSERT_EQ(drops.size(), 1u);
    EXPECT_EQ(drops[0].onset.step, 30u);
    EXPECT_NEAR(drops[0].size, 0.11, 1e-15);
}

TEST(EventDetectors, BothThresholdsMustBeExceededWhenBothAreSet) {
    EventParams p = params();
    p.drop_absolute = 0.2;
    p.drop_relative = 0.5;  // of 1.0: 0.5
    EventDetectors d(p);
    const auto drops =
        of_kind(feed_all(d, {at(0, 1.0), at(1, 0.7), at(2, 1.0), at(3, 0.4), at(4, 1.0)}), "drop");
    ASSERT_EQ(drops.size(), 1u);  // 0.3 passes the absolute one only; 0.6 passes both
    EXPECT_EQ(drops[0].onset.step, 20u);
}

// The transient's peak: confirmed at the first sample at or below (1 − f)·τ_peak, not before;
// later higher values do not make a second peak.
TEST(EventDetectors, PeakIsConfirmedOnceTauHasFallenTheFraction) {
    EventDetectors d(params());  // f = 0.2
    std::vector<EventSample> s{at(0, 0.2),  at(1, 0.6), at(2, 1.0), at(3, 0.9), at(4, 0.95),
                               at(5, 0.81), at(6, 0.8), at(7, 3.0), at(8, 0.1)};
    std::vector<CatalogEvent> peaks;
    for (std::size_t k = 0; k < s.size(); ++k)
        for (const auto& e : d.feed(s[k]))
            if (e.kind == "peak") {
                EXPECT_EQ(k, 6u) << "confirmed at the sample with tau <= 0.8";
                peaks.push_back(e);
            }
    ASSERT_EQ(peaks.size(), 1u);
    EXPECT_EQ(peaks[0].onset.step, 20u);
    EXPECT_EQ(peaks[0].value, 1.0);
    EXPECT_EQ(peaks[0].end.step, 60u);
    EXPECT_NEAR(peaks[0].size, 0.2, 1e-15);
}

// ke bursts against the running median of the previous window: a burst of three samples at
// 20x the quiet level is one event with its maximum; nothing fires before the window is full.
TEST(EventDetectors, KineticEnergyBurstsAboveKTimesTheRunningMedian) {
    EventParams p = params();
    p.ke_factor = 5.0;
    p.ke_window = 5;
    EventDetectors d(p);
    std::vector<EventSample> s;
    s.push_back(at(0, 1.0, 100.0));  // huge, but the window is not full yet
    for (std::uint64_t k = 1; k < 8; ++k) s.push_back(at(k, 1.0, 1.0 + 0.01 * k));
    s.push_back(at(8, 1.0, 20.0));
    s.push_back(at(9, 1.0, 30.0));
    s.push_back(at(10, 1.0, 25.0));
    s.push_back(at(11, 1.0, 1.0));
    const auto bursts = of_kind(feed_all(d, s), "ke_burst");
    ASSERT_EQ(bursts.size(), 1u);
    EXPECT_EQ(bursts[0].onset.step, 80u);
    EXPECT_EQ(bursts[0].end.step, 110u);
    EXPECT_EQ(bursts[0].value, 30.0);
    EXPECT_EQ(bursts[0].size, 30.0 / 1.05);  // the median of samples 3..7
}

TEST(EventDetectors, ZCrossingsBothWaysWithTheirLevel) {
    EventParams p = params();
    p.z_levels = {3.0, 3.5};
    EventDetectors d(p);
    const auto z = of_kind(feed_all(d, {at(0, 1, 1, 2.9), at(1, 1, 1, 3.2), at(2, 1, 1, 3.6),
                                        at(3, 1, 1, 3.6), at(4, 1, 1, 2.0)}),
                           "z_crossing");
    ASSERT_EQ(z.size(), 4u);
    EXPECT_EQ(z[0].value, 3.0);
    EXPECT_GT(z[0].size, 0.0);  // up
    EXPECT_EQ(z[0].onset.step, 0u);
    EXPECT_EQ(z[1].value, 3.5);
    EXPECT_EQ(z[1].end.step, 20u);
    // one step down across both levels: two events, levels in order
    EXPECT_EQ(z[2].value, 3.0);
    EXPECT_EQ(z[3].value, 3.5);
    EXPECT_LT(z[3].size, 0.0);
}

// Stopping anywhere and continuing from the saved state gives the events of one pass: what a
// checkpoint relies on.
TEST(EventDetectors, StateRoundTripsAndAResumedStreamGivesTheSameEvents) {
    EventParams p = params();
    p.ke_factor = 3.0;
    p.ke_window = 7;
    p.z_levels = {3.1};
    std::vector<EventSample> s;
    for (std::uint64_t k = 0; k < 400; ++k) {
        const double x = static_cast<double>(k);
        const double tau =
            1.0 + 0.3 * std::sin(0.37 * x) + 0.2 * std::sin(1.3 * x) + (k < 50 ? 0.02 * x : 1.0);
        s.push_back(at(k, tau, 1.0 + (k % 37 == 0 ? 10.0 : 0.1 * std::sin(x)),
                       3.0 + 0.2 * std::sin(0.1 * x), 1e3 * tau, 100 + k % 7));
    }
    EventDetectors whole(p);
    const auto ref = feed_all(whole, s);
    ASSERT_GT(of_kind(ref, "drop").size(), 10u);
    ASSERT_EQ(of_kind(ref, "peak").size(), 1u);
    ASSERT_GT(of_kind(ref, "ke_burst").size(), 3u);
    ASSERT_GT(of_kind(ref, "z_crossing").size(), 3u);
    for (std::size_t cut : {1u, 7u, 52u, 133u, 399u}) {
        EventDetectors a(p);
        auto got = feed_all(a, {s.begin(), s.begin() + cut});
        EventDetectors b = EventDetectors::from_state_json(p, a.state_json(), "test");
        EXPECT_EQ(b, a) << cut;
        for (auto& e : feed_all(b, {s.begin() + cut, s.end()})) got.push_back(e);
        EXPECT_EQ(got, ref) << "cut at " << cut;
    }
    EXPECT_THAT([&] { EventDetectors::from_state_json(p, "{\"next_id\": 1}", "m.json"); },
                ::testing::ThrowsMessage<Error>(HasSubstr("m.json: malformed")));
}

TEST(EventDetectors, CsvRowsReadBackBitwise) {
    EventParams p = params();
    p.z_levels = {3.05};
    EventDetectors d(p);
    const auto events = feed_all(
        d, {at(0, 1.0 / 3.0, 0.1, 3.0, 1e-7 / 3.0), at(1, 0.2, 0.1, 3.1), at(2, 2.0 / 7.0)});
    ASSERT_FALSE(events.empty());
    std::string text = events_csv_header();
    for (const auto& e : events) text += event_row(e);
    EXPECT_EQ(parse_events_csv(text, "events.csv"), events);
    EXPECT_THAT([&] { parse_events_csv("id,kind\n", "x.csv"); },
                ::testing::ThrowsMessage<Error>(HasSubstr("x.csv: not an events.csv")));
    EXPECT_THAT([&] { parse_events_csv(events_csv_header() + "1,drop,3\n", "x.csv"); },
                ::testing::ThrowsMessage<Error>(HasSubstr("has 3 fields, expected 23")));
}

namespace {
std::vector<CatalogEvent> catalog() {
    std::vector<CatalogEvent> c;
    const auto add = [&](const char* kind, double size) {
        CatalogEvent e;
        e.id = c.size() + 1;
        e.kind = kind;
        e.size = size;
        c.push_back(e);
    };
    add("drop", 0.1);
    add("peak", 0.5);
    add("drop", 0.3);
    add("z_crossing", 9.0);
    add("drop", 0.2);
    add("drop", 0.3);  // ties with 3: the earlier first
    return c;
}
}  // namespace

TEST(EventRewindRules, PeakLargestAndAboveSelectByIdWithTheirRules) {
    RunConfig::Events r;
    r.detect.every = 1;
    r.rewind_peak = true;
    r.rewind_largest = 2;
    r.rewind_above = 0.15;
    const RewindSelection s = select_rewinds(catalog(), r);
    EXPECT_TRUE(s.warnings.empty());
    ASSERT_EQ(s.chosen.size(), 4u);
    EXPECT_EQ(s.chosen[0].event, 2u);
    EXPECT_EQ(s.chosen[0].rule, "peak");
    EXPECT_EQ(s.chosen[1].event, 3u);
    EXPECT_EQ(s.chosen[1].rule, "largest+above");
    EXPECT_EQ(s.chosen[2].event, 5u);
    EXPECT_EQ(s.chosen[2].rule, "above");
    EXPECT_EQ(s.chosen[3].event, 6u);
    EXPECT_EQ(s.chosen[3].rule, "largest+above");
}

TEST(EventRewindRules, ARuleSelectingNothingIsAWarningNotAnError) {
    RunConfig::Events r;
    r.detect.every = 1;
    r.rewind_peak = true;
    r.rewind_largest = 3;
    r.rewind_above = 1.0;
    std::vector<CatalogEvent> only_drops = catalog();
    std::erase_if(only_drops, [](const CatalogEvent& e) { return e.kind == "peak"; });
    const RewindSelection s = select_rewinds(only_drops, r);
    ASSERT_EQ(s.warnings.size(), 2u);
    EXPECT_THAT(s.warnings[0], HasSubstr("rewind_peak = true selects no event"));
    EXPECT_THAT(s.warnings[1],
                HasSubstr("rewind_above = 1 selects no event: the largest drop is 0.3"));
    EXPECT_EQ(s.chosen.size(), 3u);
    const RewindSelection none = select_rewinds({}, r);
    EXPECT_EQ(none.warnings.size(), 3u);
    EXPECT_TRUE(none.chosen.empty());
}

TEST(EventRewindRules, AtEventSelectors) {
    EXPECT_EQ(select_events(catalog(), "peak"), std::vector<std::uint64_t>{2});
    EXPECT_EQ(select_events(catalog(), "largest:2"), (std::vector<std::uint64_t>{3, 6}));
    EXPECT_EQ(select_events(catalog(), "largest:99"), (std::vector<std::uint64_t>{1, 3, 5, 6}));
    EXPECT_EQ(select_events(catalog(), "4"), std::vector<std::uint64_t>{4});
    for (const char* bad : {"largest:0", "largest:x", "largest:", "-1", "x", "7", ""})
        EXPECT_THROW(select_events(catalog(), bad), Error) << bad;
    EXPECT_THAT([&] { select_events(catalog(), "9"); },
                ::testing::ThrowsMessage<Error>(HasSubstr("--at-event 9: no event with this id")));
}
