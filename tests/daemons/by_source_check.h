#pragma once

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ratem::testing {

// The "by_source" object of a report (ratem-sim's JSON or ratemctl status's;
// docs/design.md 3f): all four sources, none with more hits than predictions,
// summing to the report's `predictions` and `hits`.
inline void ExpectBySourceSums(const nlohmann::json& report) {
  double predictions = 0, hits = 0;
  std::vector<std::string> sources;
  for (const auto& [source, count] : report.at("by_source").items()) {
    sources.push_back(source);
    EXPECT_LE(count.at("hits").get<double>(), count.at("predictions").get<double>()) << source;
    predictions += count.at("predictions").get<double>();
    hits += count.at("hits").get<double>();
  }
  // nlohmann::json keeps its keys sorted.
  EXPECT_EQ(sources, (std::vector<std::string>{"carried", "front", "sibling", "winner"}));
  EXPECT_EQ(predictions, report.at("predictions").get<double>());
  EXPECT_EQ(hits, report.at("hits").get<double>());
}

}  // namespace ratem::testing
