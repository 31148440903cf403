// RunCounters: every count a training run keeps, each defined once, and the forms derived
// from that definition. A counter is a member of RunCounts and an entry of kRunCounters,
// side by side below (a static_assert holds the two to each other); from the entry come
//   - its key in the metrics.jsonl check lines, report.json, the dashboard's /api/stats and
//     `taxi status --json`: `name`;
//   - its key in the StatsReply's `counters` map on the wire (learner/service/stats_wire.h):
//     `name`;
//   - its Prometheus family (learner/presentation/prometheus_metrics.h): `prometheus`, or
//     taxirl_<name>_total, with `help` as its HELP and TYPE counter;
//   - for what the learner turned away, its phrase in the text forms (the text report,
//     `taxi status`, the dashboard's refusals line): `label` after the number, in the line
//     of `refusal`, in parentheses after the counter it is `part_of`.
// Adding a counter: a member of RunCounts, its entry in kRunCounters, and the code that
// counts it. Nothing else names it.
//
// Each counter has one owner (the parameter server, the trainer, the learner service)
// and stays 0 in the others' RunCounts; a run's counts are the sum of its owners'
// (AddCounts). rejected_invalid has two: the pushes the service refused before they
// reached the server, and the gradients the server refused.
//
// Plain values and constant data; the functions are reentrant.
#pragma once

#include <cstdint>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace taxirl {

struct RunCounts {
  int64_t env_steps = 0;
  int64_t episodes = 0;
  int64_t updates = 0;
  int64_t evaluations = 0;
  int64_t workers_seen = 0;
  int64_t pushes = 0;
  int64_t a2c_left_out = 0;
  int64_t rejected_stale = 0;
  int64_t rejected_invalid = 0;
  int64_t rejected_outlier = 0;
  int64_t rejected_implausible = 0;
  int64_t malformed_frames = 0;
  int64_t registrations_refused = 0;
  int64_t refused_handshakes = 0;
};

// What a counter counts the refusal of, for the text forms' lines; kNone: not a refusal.
enum class Refusal { kNone, kPush, kFrame, kConnection };

struct RunCounter {
  std::string_view name;  // snake_case
  std::string_view help;  // one line
  int64_t RunCounts::*member;
  std::string_view prometheus = {};  // the family's name, when not taxirl_<name>_total
  Refusal refusal = Refusal::kNone;
  std::string_view label = {};    // the text forms' words after the number
  std::string_view part_of = {};  // the name of the counter this one is a share of
};

inline constexpr RunCounter kRunCounters[] = {
    {.name = "env_steps",
     .help = "Environment steps of every gradient received.",
     .member = &RunCounts::env_steps},
    {.name = "episodes", .help = "Episodes the workers finished.", .member = &RunCounts::episodes},
    {.name = "updates",
     .help = "Gradient updates applied to the weights.",
     .member = &RunCounts::updates},
    {.name = "evaluations",
     .help = "Exact scorings of the greedy policy.",
     .member = &RunCounts::evaluations},
    {.name = "workers_seen",
     .help = "Worker registrations so far.",
     .member = &RunCounts::workers_seen,
     .prometheus = "taxirl_worker_registrations_total"},
    {.name = "pushes",
     .help = "Gradient pushes received from registered workers.",
     .member = &RunCounts::pushes},
    {.name = "a2c_left_out",
     .help = "a2c: live workers left out of a step by its deadline.",
     .member = &RunCounts::a2c_left_out},
    {.name = "rejected_stale",
     .help = "Gradients rejected as computed from weights too old.",
     .member = &RunCounts::rejected_stale,
     .refusal = Refusal::kPush,
     .label = "stale"},
    {.name = "rejected_invalid",
     .help = "Gradient pushes rejected: wrong size, not finite, impossible counters, the rules "
             "counted apart.",
     .member = &RunCounts::rejected_invalid,
     .refusal = Refusal::kPush,
     .label = "invalid"},
    {.name = "rejected_outlier",
     .help = "Of the invalid: a gradient norm far above the recent accepted ones.",
     .member = &RunCounts::rejected_outlier,
     .refusal = Refusal::kPush,
     .label = "norm outliers",
     .part_of = "rejected_invalid"},
    {.name = "rejected_implausible",
     .help = "Of the invalid: a policy head whose actions' gradients do not sum to zero.",
     .member = &RunCounts::rejected_implausible,
     .refusal = Refusal::kPush,
     .label = "not of a softmax policy",
     .part_of = "rejected_invalid"},
    {.name = "malformed_frames",
     .help = "Frames that did not parse or were not expected.",
     .member = &RunCounts::malformed_frames,
     .refusal = Refusal::kFrame,
     .label = "malformed frames"},
    {.name = "registrations_refused",
     .help = "Registrations refused: id in use, too many workers, too many at once.",
     .member = &RunCounts::registrations_refused,
     .refusal = Refusal::kConnection,
     .label = "registrations"},
    {.name = "refused_handshakes",
     .help = "CURVE handshakes refused: the client key is not on the allowed list.",
     .member = &RunCounts::refused_handshakes,
     .refusal = Refusal::kConnection,
     .label = "handshakes"},
};

static_assert(sizeof(RunCounts) == std::size(kRunCounters) * sizeof(int64_t),
              "every member of RunCounts has its entry in kRunCounters, and only those");

// *to += from, counter by counter.
void AddCounts(const RunCounts& from, RunCounts* to);

// Sets json[name] for every counter.
void AddCountsToJson(const RunCounts& counts, nlohmann::ordered_json* json);

// The family of a counter in the Prometheus text format.
std::string PrometheusName(const RunCounter& counter);

// The counters of one kind of refusal as text: "3 stale, 9 invalid (2 norm outliers, 1 not of
// a softmax policy)" for Refusal::kPush.
std::string RefusalPhrase(const RunCounts& counts, Refusal refusal);

// The whole refusals line of the text forms: "rejected <pushes>; <frames>; refused
// <connections>".
std::string RefusalsLine(const RunCounts& counts);

}  // namespace taxirl
