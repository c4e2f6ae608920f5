// Monte Carlo statistics of a sweep's results (docs/campaigns.md):
// per solver, capture and held rates with 95% Wilson intervals, percentiles
// (Hyndman-Fan type 7) of the peak figures, and failure reasons.
#pragma once

#include <string>
#include <vector>

#include "capture/v1/sweep.pb.h"

namespace capture::io {

/// One run of a sweep: point `index` (0..sweep_size-1) with solver `solver`
/// (an index into Sweep.solvers; 0 when that is empty).
struct PointResult {
  long index = 0;
  int solver = 0;
  v1::RunSummary summary;
};

/// The statistics of `results` (any order; duplicates of one (index, solver)
/// count once, the first given). Points of the sweep without a result are
/// counted as missing. Deterministic: the same set of results gives the same
/// message, bit for bit, whatever the order.
v1::SweepStatistics sweep_statistics(const v1::Sweep& sweep, const std::vector<PointResult>& results);

/// Wilson score interval of `successes` out of `trials` at z (1.959963984540054: 95%).
v1::RateInterval wilson_interval(long successes, long trials, double z = 1.959963984540054);

/// The p-quantile (p in [0, 1]) of sorted values, Hyndman-Fan type 7. Empty: 0.
double percentile_sorted(const std::vector<double>& sorted, double p);

/// Percentiles (5, 50, 95, max) and mean of `values` (sorted inside).
v1::Percentiles percentiles(std::vector<double> values);

/// The failure reason of one run ("" for a held capture), as FailureCount.reason.
std::string failure_reason(const v1::RunSummary& s);
/// `text` with every decimal number (sign, fraction and exponent included) replaced by '#'.
std::string normalise_numbers(const std::string& text);

/// statistics.json: the message's JSON with every field printed (zeros too).
std::string statistics_json(const v1::SweepStatistics& st);

/// The statistics as a text table, the solvers side by side (capture-sim prints it).
std::string statistics_table(const v1::SweepStatistics& st);

}  // namespace capture::io
