// The dashboard's parts that need no running learner: the --http address, the loopback
// rule, the Prometheus text (checked by Prometheus's own promtool) and the curve history.
#include "learner/presentation/dashboard.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "learner/presentation/curve_history.h"
#include "learner/presentation/prometheus_metrics.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

TEST(ParseHttpAddress, TakesHostAndPortIncludingBracketedIpv6AndPortZero) {
  auto parsed = ParseHttpAddress("127.0.0.1:8080");
  ASSERT_TRUE(parsed.ok()) << parsed.status().message();
  EXPECT_EQ(parsed->host, "127.0.0.1");
  EXPECT_EQ(parsed->port, 8080);
  parsed = ParseHttpAddress("[::1]:0");
  ASSERT_TRUE(parsed.ok()) << parsed.status().message();
  EXPECT_EQ(parsed->host, "::1");
  EXPECT_EQ(parsed->port, 0);
  EXPECT_EQ(parsed->exposure, DashboardOptions::Exposure::kLoopbackOnly);
}

TEST(ParseHttpAddress, RejectsWhatIsNotAddressColonPortSayingWhatItWants) {
  for (const char* bad : {"8080", ":8080", "localhost", "::1:8080", "[::1:80", "host:"}) {
    auto parsed = ParseHttpAddress(bad);
    EXPECT_FALSE(parsed.ok()) << bad;
    EXPECT_THAT(parsed.status().message(), HasSubstr("http: required")) << bad;
  }
  for (const char* bad : {"127.0.0.1:65536", "127.0.0.1:-1", "127.0.0.1:80x"}) {
    auto parsed = ParseHttpAddress(bad);
    EXPECT_FALSE(parsed.ok()) << bad;
    EXPECT_THAT(parsed.status().message(), HasSubstr("required a port in [0, 65535]")) << bad;
  }
}

TEST(CheckDashboardExposure, LoopbackAlwaysOtherAddressesOnlyWithTheFlagAndCurve) {
  for (const char* host : {"127.0.0.1", "127.1.2.3", "localhost", "::1"}) {
    EXPECT_TRUE(IsLoopbackHost(host)) << host;
    EXPECT_TRUE(CheckDashboardExposure({.host = host}, /*curve_on=*/false).ok()) << host;
  }
  for (const char* host : {"0.0.0.0", "10.0.0.7", "::", "example.org", "128.0.0.1"}) {
    EXPECT_FALSE(IsLoopbackHost(host)) << host;
  }
  DashboardOptions open{.host = "0.0.0.0", .port = 8080};
  Status status = CheckDashboardExposure(open, /*curve_on=*/true);
  EXPECT_THAT(status.message(), HasSubstr("unless --http-public is given, got 0.0.0.0"));
  open.exposure = DashboardOptions::Exposure::kAnyAddress;
  status = CheckDashboardExposure(open, /*curve_on=*/false);
  EXPECT_THAT(status.message(), HasSubstr("required the learner's CURVE on"));
  EXPECT_TRUE(CheckDashboardExposure(open, /*curve_on=*/true).ok());
}

LearnerStats SomeStats() {
  LearnerStats stats;
  stats.version = 120;
  stats.workers_alive = 2;
  stats.workers_seen = 3;
  stats.env_steps = 24000;
  stats.episodes = 310;
  stats.updates = 119;
  stats.rejected_stale = 4;
  stats.rejected_invalid = 9;
  stats.rejected_outlier = 3;
  stats.rejected_implausible = 5;
  stats.malformed_frames = 2;
  stats.registrations_refused = 7;
  stats.refused_handshakes = 11;
  stats.evaluations = 6;
  stats.seconds = 3.5;
  stats.steps_per_second = 6857.1;
  stats.score = {.score = 7.5,
                 .optimal_score = 7.93,
                 .gap = 0.43,
                 .optimal_action_share = 0.8,
                 .solved = false};
  stats.last_checkpoint =
      std::chrono::system_clock::time_point(std::chrono::seconds(1'800'000'000));
  return stats;
}

TEST(PrometheusMetrics, NamesEveryCounterAndGaugeWithItsValue) {
  const auto now = std::chrono::steady_clock::now();
  const std::vector<WorkerActivity> workers = {
      {.id = "w\"1",
       .pushes = 50,
       .steps_per_second = 3000.5,
       .last_heard = now - std::chrono::milliseconds(250)}};
  const std::string text = PrometheusMetrics(SomeStats(), workers, now);
  for (const char* line :
       {"taxirl_updates_total 119\n", "taxirl_env_steps_total 24000\n", "taxirl_workers_alive 2\n",
        "taxirl_rejected_stale_total 4\n", "taxirl_rejected_invalid_total 9\n",
        "taxirl_rejected_outlier_total 3\n", "taxirl_rejected_implausible_total 5\n",
        "taxirl_registrations_refused_total 7\n", "taxirl_refused_handshakes_total 11\n",
        "taxirl_malformed_frames_total 2\n", "taxirl_exact_gap 0.42999999999999999\n",
        "taxirl_exact_score 7.5\n", "taxirl_last_checkpoint_timestamp_seconds 1800000000\n",
        "# TYPE taxirl_updates_total counter\n", "# TYPE taxirl_exact_gap gauge\n",
        // The label value escapes its quote.
        "taxirl_worker_env_steps_per_second{worker=\"w\\\"1\"} 3000.5\n",
        "taxirl_worker_last_heard_seconds{worker=\"w\\\"1\"} 0.25\n"}) {
    EXPECT_THAT(text, HasSubstr(line));
  }
  // No checkpoint yet: no timestamp at all rather than a false one.
  LearnerStats fresh;
  EXPECT_THAT(PrometheusMetrics(fresh, {}, now),
              ::testing::Not(HasSubstr("taxirl_last_checkpoint_timestamp_seconds")));
}

TEST(PrometheusMetrics, PassesPromtoolCheckMetrics) {
  if (!std::filesystem::exists("/usr/bin/promtool")) {
    GTEST_SKIP() << "promtool is not installed (Debian package prometheus; "
                    "deploy/install-deps.sh installs it)";
  }
  const auto now = std::chrono::steady_clock::now();
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("taxirl-metrics-" + std::to_string(::getpid()));
  std::ofstream(file) << PrometheusMetrics(
      SomeStats(), {{.id = "worker-1", .last_heard = now}, {.id = "worker-2", .last_heard = now}},
      now);
  const auto r =
      testutil::RunProgram({"/bin/sh", "-c", "/usr/bin/promtool check metrics < " + file.string()});
  std::filesystem::remove(file);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(r.out + r.err, "") << "promtool's lint found problems";
}

TEST(CurveHistory, KeepsEveryPointUntilFullThenThinsEvenlyKeepingTheNewest) {
  CurveHistory history(8);
  for (int i = 0; i < 8; ++i) history.Add({.env_steps = i});
  EXPECT_EQ(history.PointsFrom(0).size(), 8u);
  history.Add({.env_steps = 8});
  const std::vector<CurvePoint> kept = history.PointsFrom(0);
  ASSERT_EQ(kept.size(), 5u);  // 0 2 4 6, then 8
  for (size_t i = 0; i < kept.size(); ++i) {
    EXPECT_EQ(kept[i].env_steps, static_cast<int64_t>(2 * i));
    EXPECT_EQ(kept[i].sequence, static_cast<int64_t>(2 * i));
  }
  EXPECT_EQ(history.total(), 9);
  // What is new since a reader's last total.
  const std::vector<CurvePoint> fresh = history.PointsFrom(7);
  ASSERT_EQ(fresh.size(), 1u);
  EXPECT_EQ(fresh[0].env_steps, 8);
  EXPECT_TRUE(history.PointsFrom(9).empty());
}

}  // namespace
}  // namespace taxirl
