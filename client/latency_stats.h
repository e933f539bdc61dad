#pragma once
// Summary statistics of a sample of durations, as the bench report prints them.

#include <string>
#include <vector>

namespace tryon::client {

struct LatencySummary {
  size_t count = 0;
  double fastest = 0, slowest = 0, average = 0;
  // p10 p25 p50 p75 p90 p95 p99, in that order.
  std::vector<std::pair<double, double>> percentiles;
};

// Percentile by linear interpolation between closest ranks; `sorted` must be ascending.
double Percentile(const std::vector<double>& sorted, double p);

LatencySummary Summarize(std::vector<double> values);

}  // namespace tryon::client
