// The run's counters are defined once (learner/training/run_counters.h), and every form is
// held to that table: a metrics.jsonl check line, report.json and its text, the Prometheus
// text, the StatsReply there and back, and the refusals line.

#include "learner/training/run_counters.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>
#include <sstream>
#include <string>

#include "learner/presentation/prometheus_metrics.h"
#include "learner/service/stats_wire.h"
#include "learner/training/training_report.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

// Every counter set to a value of its own: 1007, 2007, 3007, ...
TrainingStats Numbered() {
  TrainingStats stats;
  int64_t k = 0;
  for (const RunCounter& counter : kRunCounters) stats.*counter.member = 1000 * ++k + 7;
  return stats;
}

TEST(RunCounters, NamesAndFamiliesAreUniqueAndEveryMemberHasOneEntry) {
  std::set<std::string> names, families;
  for (const RunCounter& counter : kRunCounters) {
    EXPECT_TRUE(names.insert(std::string(counter.name)).second) << counter.name;
    EXPECT_TRUE(families.insert(PrometheusName(counter)).second) << counter.name;
    int same_member = 0;
    for (const RunCounter& other : kRunCounters) same_member += other.member == counter.member;
    EXPECT_EQ(same_member, 1) << counter.name;
    EXPECT_EQ(counter.name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_"),
              std::string_view::npos)
        << counter.name;
    EXPECT_FALSE(counter.help.empty()) << counter.name;
    EXPECT_EQ(counter.refusal == Refusal::kNone, counter.label.empty()) << counter.name;
  }
  // A part is of a counter of the same refusal.
  for (const RunCounter& part : kRunCounters) {
    if (part.part_of.empty()) continue;
    bool found = false;
    for (const RunCounter& whole : kRunCounters) {
      found |= whole.name == part.part_of && whole.refusal == part.refusal;
    }
    EXPECT_TRUE(found) << part.name << " is part of " << part.part_of;
  }
}

TEST(RunCounters, EveryCounterIsInTheMetricsLineAndTheReport) {
  const TrainingStats stats = Numbered();
  const nlohmann::ordered_json line = MetricsCheckLine(stats);
  const nlohmann::ordered_json report = ReportJson(TrainOptions{}, RunDescription{}, stats);
  for (const RunCounter& counter : kRunCounters) {
    const std::string name(counter.name);
    EXPECT_EQ(line.value(name, int64_t{-1}), stats.*counter.member) << name;
    EXPECT_EQ(report.value(name, int64_t{-1}), stats.*counter.member) << name;
  }
}

TEST(RunCounters, EveryCounterIsAPrometheusCounterWithItsHelp) {
  const std::string text = PrometheusMetrics(Numbered(), {}, Clock::Steady()->Now());
  const TrainingStats stats = Numbered();
  for (const RunCounter& counter : kRunCounters) {
    const std::string family = PrometheusName(counter);
    EXPECT_THAT(family, ::testing::EndsWith("_total"));
    EXPECT_THAT(text, HasSubstr("# HELP " + family + " " + std::string(counter.help) + "\n"));
    EXPECT_THAT(text, HasSubstr("# TYPE " + family + " counter\n"));
    EXPECT_THAT(text,
                HasSubstr("\n" + family + " " + std::to_string(stats.*counter.member) + "\n"));
  }
}

TEST(RunCounters, EveryCounterSurvivesTheStatsReplyAndAnUnknownOneIsIgnored) {
  const TrainingStats stats = Numbered();
  wire::StatsReply reply;
  StatsToWire(TrainOptions{}, stats, &reply);
  EXPECT_EQ(reply.counters().size(), std::size(kRunCounters));
  (*reply.mutable_counters())["counted_by_a_newer_learner"] = 5;
  const TrainingStats back = StatsFromWire(reply);
  for (const RunCounter& counter : kRunCounters) {
    EXPECT_EQ(back.*counter.member, stats.*counter.member) << counter.name;
  }
  // One an older learner does not send is 0.
  reply.mutable_counters()->erase("pushes");
  EXPECT_EQ(StatsFromWire(reply).pushes, 0);
}

TEST(RunCounters, EveryRefusalIsInTheTextReportAndTheRefusalsLine) {
  const TrainingStats stats = Numbered();
  std::ostringstream text;
  WriteReport(TrainOptions{}, RunDescription{}, stats, ReportFormat::kText, text);
  const std::string line = RefusalsLine(stats);
  for (const RunCounter& counter : kRunCounters) {
    if (counter.refusal == Refusal::kNone) continue;
    const std::string phrase =
        std::to_string(stats.*counter.member) + " " + std::string(counter.label);
    EXPECT_THAT(text.str(), HasSubstr(phrase));
    EXPECT_THAT(line, HasSubstr(phrase));
  }
}

// The words `taxi status`, the text report and the dashboard show (and scripts match).
TEST(RunCounters, TheRefusalsLineReadsAsItAlwaysHas) {
  TrainingStats stats;
  stats.rejected_stale = 4;
  stats.rejected_invalid = 9;
  stats.rejected_outlier = 3;
  stats.rejected_implausible = 5;
  stats.malformed_frames = 2;
  stats.registrations_refused = 7;
  stats.refused_handshakes = 11;
  EXPECT_EQ(RefusalsLine(stats),
            "rejected 4 stale, 9 invalid (3 norm outliers, 5 not of a softmax policy); 2 "
            "malformed frames; refused 7 registrations, 11 handshakes");
}

TEST(RunCounters, AddCountsSumsTheOwnersCounterByCounter) {
  RunCounts server, service;
  server.updates = 10;
  server.rejected_invalid = 2;
  service.rejected_invalid = 3;
  service.malformed_frames = 4;
  AddCounts(service, &server);
  EXPECT_EQ(server.updates, 10);
  EXPECT_EQ(server.rejected_invalid, 5);
  EXPECT_EQ(server.malformed_frames, 4);
}

}  // namespace
}  // namespace taxirl
