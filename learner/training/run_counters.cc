#include "learner/training/run_counters.h"

namespace taxirl {

void AddCounts(const RunCounts& from, RunCounts* to) {
  for (const RunCounter& counter : kRunCounters) to->*counter.member += from.*counter.member;
}

void AddCountsToJson(const RunCounts& counts, nlohmann::ordered_json* json) {
  for (const RunCounter& counter : kRunCounters) {
    (*json)[std::string(counter.name)] = counts.*counter.member;
  }
}

std::string PrometheusName(const RunCounter& counter) {
  if (!counter.prometheus.empty()) return std::string(counter.prometheus);
  return "taxirl_" + std::string(counter.name) + "_total";
}

std::string RefusalPhrase(const RunCounts& counts, Refusal refusal) {
  std::string phrase;
  for (const RunCounter& counter : kRunCounters) {
    if (counter.refusal != refusal || !counter.part_of.empty()) continue;
    if (!phrase.empty()) phrase += ", ";
    phrase += std::to_string(counts.*counter.member) + " " + std::string(counter.label);
    std::string parts;
    for (const RunCounter& part : kRunCounters) {
      if (part.part_of != counter.name) continue;
      if (!parts.empty()) parts += ", ";
      parts += std::to_string(counts.*part.member) + " " + std::string(part.label);
    }
    if (!parts.empty()) phrase += " (" + parts + ")";
  }
  return phrase;
}

std::string RefusalsLine(const RunCounts& counts) {
  return "rejected " + RefusalPhrase(counts, Refusal::kPush) + "; " +
         RefusalPhrase(counts, Refusal::kFrame) + "; refused " +
         RefusalPhrase(counts, Refusal::kConnection);
}

}  // namespace taxirl
