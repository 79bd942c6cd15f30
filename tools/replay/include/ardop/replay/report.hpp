// What every replay (tools/replay: the bus replay of ardop-replay and the
// in-process replays of the vision and controller cores) prints: per output
// channel the recorded, replayed and differing message counts, and the FIRST
// difference in words (channel, message number, log time, type, field, both
// values, the tolerance exceeded), so a changed behaviour reads at a glance.
// Also the log reader (lcm::LogFile) the replays share.
#pragma once

#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "ardop/replay/compare.hpp"

namespace ardop::replay {

// Every event of an LCM log in order; throws std::runtime_error if the file
// cannot be opened.
std::vector<Event> read_log(const std::string& path);

class Report {
 public:
  // log_start_utime: the log's first timestamp (log times print from it).
  // out: where the first difference is printed the moment it is found (may be null).
  Report(int64_t log_start_utime, std::FILE* out);

  // "CHANNEL message N (log time T s)", N counted from 1.
  std::string where(const std::string& channel, size_t index, int64_t log_utime) const;
  // A difference on channel; the first one is printed as "first difference: TEXT".
  void difference(const std::string& channel, const std::string& text);
  // A general failure not tied to one channel (e.g. a malformed log).
  void failure(const std::string& text);
  // Decodes both messages from the catalogue and compares them field by
  // field; a difference is reported as "WHERE, TYPE field F: recorded A,
  // replayed B (tolerance T)", followed by what explain(F) returns (e.g.
  // " (detection 0: ball)"; may be empty). True if they agree.
  bool compare(const spy::Schema& schema, const std::string& channel, size_t index,
               const Event& recorded, const std::vector<uint8_t>& replayed,
               const Tolerances& tolerances,
               const std::function<std::string(const std::string& field)>& explain = nullptr);
  // The counts printed by summary() for a channel.
  void counts(const std::string& channel, size_t recorded, size_t replayed);

  // "CHANNEL: R recorded, P replayed, D differ" per channel, then
  // "replay: all outputs agree with the log" or "replay: N difference(s)".
  void summary(std::FILE* out) const;
  int failures() const { return failures_; }
  const std::string& first_difference_text() const { return first_; }

 private:
  struct Counts {
    size_t recorded = 0, replayed = 0, differing = 0;
  };
  int64_t log_start_utime_;
  std::FILE* out_;
  std::map<std::string, Counts> channels_;
  std::string first_;
  int failures_ = 0;
};

}  // namespace ardop::replay
