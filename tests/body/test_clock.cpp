// The node-clock maps (marg_body_clock, clock.hpp): unwrapping, the offline fit over an hour
// at ±100 ppm, the live tracker over the same hour and on a clock step, and the refusals.
// Its own binary, linked to the clock library only (cheap under the sanitizers).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "marg_body/clock.hpp"

using namespace marg_body;

namespace {

/// Pairs as a receiver sees them: true time t, node clock offset + (1+ppm) t, arrival t +
/// 1 ms + exponential jitter (mean 2 ms) + 2 % outliers of 20–200 ms.
void make_pairs(double duration_s, double hz, double offset_s, double ppm, unsigned seed,
                std::vector<std::uint32_t>& raw, std::vector<double>& host, std::vector<double>& truth_t) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (double t = 0.0; t < duration_s; t += 1.0 / hz) {
    const double node_s = offset_s + (1.0 + ppm * 1e-6) * t;
    raw.push_back(static_cast<std::uint32_t>(static_cast<std::uint64_t>(std::llround(node_s * 1e6)) & 0xffffffffu));
    double lat = 0.001 - 0.002 * std::log(1.0 - u(g));
    if (u(g) < 0.02) lat += 0.02 + 0.18 * u(g);
    host.push_back(t + lat);
    truth_t.push_back(t);
  }
}

}  // namespace

TEST(BodyAlign, UnwrapsThe32BitCount) {
  const std::vector<std::uint32_t> raw{4294967000u, 4294967290u, 100u, 5000u};
  const std::vector<std::int64_t> u = unwrap_us(raw, 4294967000LL);
  ASSERT_EQ(u.size(), 4u);
  EXPECT_EQ(u[2], (std::int64_t(1) << 32) + 100);
  EXPECT_EQ(u[3] - u[0], 5000 + 296);
  // Near a later epoch (two wraps on), the first stamp takes that epoch.
  EXPECT_EQ(unwrap_us({7u}, (std::int64_t(2) << 32) + 3)[0], (std::int64_t(2) << 32) + 7);
}

TEST(BodyAlign, OneHourAt100PpmWithLatencyOutliersWithin1Ms) {
  for (double ppm : {100.0, -100.0}) {
    std::vector<std::uint32_t> raw;
    std::vector<double> host, t;
    make_pairs(3600.0, 10.0, 4000.0, ppm, ppm > 0 ? 1u : 2u, raw, host, t);  // wraps at 294.97 s
    const std::vector<std::int64_t> us = unwrap_us(raw, 4000000000LL);
    std::vector<double> node_s;
    for (std::int64_t v : us) node_s.push_back(static_cast<double>(v) * 1e-6);
    ClockFit f;
    std::string err;
    ASSERT_TRUE(fit_clock(node_s, host, f, err)) << err;
    EXPECT_NEAR(f.drift_ppm(), ppm, 0.01);
    double worst = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i)
      worst = std::max(worst, std::fabs(f.host_at(node_s[i]) - (t[i] + 0.001)));  // + the fixed link latency
    RecordProperty("worst_ms", std::to_string(worst * 1e3));
    std::printf("ppm %+.0f: worst alignment error over the hour %.4f ms (beyond the 1 ms fixed latency)\n", ppm, worst * 1e3);
    EXPECT_LT(worst, 1e-3);
  }
}

// The live map (marg-recv's): each pair's stamp from the pairs up to it, over one hour at
// ±100 ppm with the same latency outliers and a wrap (sanitizer and Debug builds: 20 minutes,
// which still wraps).
TEST(BodyAlign, LiveTrackerOneHourAt100PpmWithin1Ms) {
  const double duration_s = MARG_BODY_SLOW_BUILD ? 1200.0 : 3600.0;
  for (double ppm : {100.0, -100.0}) {
    std::vector<std::uint32_t> raw;
    std::vector<double> host, t;
    make_pairs(duration_s, 10.0, 4000.0, ppm, ppm > 0 ? 3u : 4u, raw, host, t);
    ClockTracker tr;
    double worst = 0.0, worst_after_10s = 0.0;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      const double e = std::fabs(tr.add(raw[i], host[i]) - (t[i] + 0.001));
      worst = std::max(worst, e);
      if (t[i] >= 10.0) worst_after_10s = std::max(worst_after_10s, e);
    }
    std::printf("ppm %+.0f: live map error worst %.3f ms (after 10 s %.3f ms); reported residual worst %.3f ms, "
                "rms %.3f ms, last window %.3f ms; drift %+.2f ppm, %u resets\n",
                ppm, worst * 1e3, worst_after_10s * 1e3, tr.worst_ms(), tr.rms_ms(), tr.residual_ms(),
                tr.fit().drift_ppm(), tr.resets());
    EXPECT_TRUE(tr.fitted());
    EXPECT_EQ(tr.resets(), 0u);  // the wrap is not a restart
    EXPECT_NEAR(tr.fit().drift_ppm(), ppm, 1.0);
    EXPECT_LT(worst_after_10s, 1e-3);
    // What it reports is the earliest arrival of each second against the map: with 10 frames
    // a second and 2 ms mean jitter, a few tenths of a ms, and it covers the true error.
    EXPECT_LT(tr.worst_ms(), 3.0);
    EXPECT_GT(static_cast<double>(tr.chunks()), duration_s - 100.0);
  }
}

// A node that restarts (its stamps step back) starts the map again; so does a stamp that
// jumps ahead of the arrivals (`time set`). Until the new map has a rate, stamps use the
// offset only.
TEST(BodyAlign, LiveTrackerRestartsOnAClockStep) {
  std::vector<std::uint32_t> raw;
  std::vector<double> host, t;
  make_pairs(30.0, 100.0, 100.0, 50.0, 5u, raw, host, t);
  ClockTracker tr;
  for (std::size_t i = 0; i < raw.size(); ++i) (void)tr.add(raw[i], host[i]);
  ASSERT_TRUE(tr.fitted());
  EXPECT_EQ(tr.resets(), 0u);
  // Restarted: the counter from 0 again, 1 s later.
  double e = tr.add(0u, host.back() + 1.0);
  EXPECT_EQ(tr.resets(), 1u);
  EXPECT_FALSE(tr.fitted());
  EXPECT_NEAR(e, host.back() + 1.0, 1e-9);  // the first pair of a new map: stamped at its arrival
  for (int k = 1; k <= 500; ++k) e = tr.add(static_cast<std::uint32_t>(k * 10000), host.back() + 1.0 + k * 0.01 + 0.0005);
  EXPECT_TRUE(tr.fitted());
  EXPECT_NEAR(e, host.back() + 6.0, 1e-3);
  // Ahead of the arrivals by more than a second: started again.
  (void)tr.add(500u * 10000u + 5000000u, host.back() + 6.01);
  EXPECT_EQ(tr.resets(), 2u);
}

TEST(BodyAlign, RefusesWhatIsNotOneClock) {
  std::vector<double> n{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}, h{0, 1.01, 2.02, 3.03, 4.04, 5.05, 6.06, 7.07, 8.08, 9.09};
  ClockFit f;
  std::string err;
  EXPECT_FALSE(fit_clock(n, h, f, err));
  EXPECT_NE(err.find("more than 1000"), std::string::npos) << err;
  EXPECT_FALSE(fit_clock({0, 1}, {0, 1}, f, err));
  EXPECT_NE(err.find("at least 10"), std::string::npos);
}

// Pairs that are not one clock (a node replayed at twice the wall rate, 1e6 ppm off): the live
// map never takes the rate and stays on the offset alone (marg-recv: `clock offset only`,
// clock_fitted=0); every stamp is still at or before its arrival.
TEST(BodyAlign, LiveTrackerKeepsTheOffsetWhenTheRateIsNotOneClock) {
  ClockTracker tr;
  for (int k = 0; k < 2000; ++k) {
    const double arrival = 100.0 + k * 0.005;
    const double t = tr.add(static_cast<std::uint32_t>(k * 10000), arrival);  // node: 10 ms a frame
    ASSERT_LE(t, arrival + 1e-9);
  }
  EXPECT_FALSE(tr.fitted());
  EXPECT_DOUBLE_EQ(tr.fit().rate, 1.0);
  EXPECT_EQ(tr.chunks(), 0u);  // nothing counted before a fitted map
}
