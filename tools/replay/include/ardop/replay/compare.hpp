// The pure core of log replay (tools/replay, ardop-replay): which recorded
// outputs each recorded input should produce, and a field-by-field comparison
// of a recorded and a replayed message, decoded from the catalogue's schema
// (tools/spy's codec), with stated tolerances. The first difference names the
// field path (e.g. trajectory.positions[12][3]) and both values.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ardop/spy/codec.hpp"

namespace ardop::replay {

// Tolerance rules, e.g. "utime=ignore", "positions=1e-9", "trajectory.utime=ignore".
// A rule names a field path without indices, or its last components: "utime"
// matches every field called utime, "trajectory.utime" only that one. The most
// specific (longest) matching rule wins; otherwise real numbers must agree
// within default_abs, and integers, strings, booleans and array lengths exactly.
struct Tolerances {
  struct Rule {
    std::string path;
    bool ignore = false;
    double abs = 0;  // absolute tolerance, in the field's own unit
  };
  double default_abs = 0;
  std::vector<Rule> rules;

  // "a=ignore,b=1e-9"; throws std::invalid_argument naming the bad item.
  static Tolerances parse(const std::string& text, double default_abs);
  // The rule for a path without indices, or nullptr.
  const Rule* rule_for(const std::string& path) const;
  std::string describe() const;  // "default 0; utime ignored; positions 1e-09"
};

struct Difference {
  std::string field;     // with indices, e.g. "solutions[0][3]"; "" for the whole message
  std::string recorded;  // value as text
  std::string replayed;
  double tolerance = 0;  // the absolute tolerance that was exceeded (numbers)
};

// The first difference of replayed from recorded, in member order, or nothing.
std::optional<Difference> first_difference(const spy::Value& recorded, const spy::Value& replayed,
                                           const Tolerances& tolerances);

// A recorded event (raw message) in log order.
struct Event {
  std::string channel;
  int64_t log_utime;  // us, the logger's timestamp
  std::vector<uint8_t> data;
};

// The replay schedule: the inputs in log order, each with the number of
// messages per output channel that must have been published once it has been
// answered (the outputs recorded before the next input).
struct Step {
  size_t input;                                // index into inputs
  std::map<std::string, size_t> outputs_done;  // channel -> cumulative count
};
struct Schedule {
  std::vector<Event> inputs;
  std::map<std::string, std::vector<Event>> outputs;  // per channel, in log order
  std::vector<Step> steps;
};
Schedule make_schedule(const std::vector<Event>& log,
                       const std::vector<std::string>& input_channels,
                       const std::vector<std::string>& output_channels);

}  // namespace ardop::replay
