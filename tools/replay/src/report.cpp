// The replay verdict and the shared log reader (report.hpp).
#include "ardop/replay/report.hpp"

#include <lcm/lcm-cpp.hpp>
#include <stdexcept>

namespace ardop::replay {

std::vector<Event> read_log(const std::string& path) {
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error(path + ": cannot open the LCM log");
  std::vector<Event> events;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    const auto* bytes = static_cast<const uint8_t*>(e->data);
    events.push_back({e->channel, e->timestamp, std::vector<uint8_t>(bytes, bytes + e->datalen)});
  }
  return events;
}

Report::Report(int64_t log_start_utime, std::FILE* out)
    : log_start_utime_(log_start_utime), out_(out) {}

std::string Report::where(const std::string& channel, size_t index, int64_t log_utime) const {
  char text[200];
  std::snprintf(text, sizeof text, "%s message %zu (log time %.3f s)", channel.c_str(), index + 1,
                static_cast<double>(log_utime - log_start_utime_) * 1e-6);
  return text;
}

void Report::failure(const std::string& text) {
  if (first_.empty()) {
    first_ = text;
    if (out_ != nullptr) std::fprintf(out_, "first difference: %s\n", text.c_str());
  }
  ++failures_;
}

void Report::difference(const std::string& channel, const std::string& text) {
  ++channels_[channel].differing;
  failure(text);
}

void Report::counts(const std::string& channel, size_t recorded, size_t replayed) {
  Counts& c = channels_[channel];
  c.recorded = recorded;
  c.replayed = replayed;
}

bool Report::compare(const spy::Schema& schema, const std::string& channel, size_t index,
                     const Event& recorded, const std::vector<uint8_t>& replayed,
                     const Tolerances& tolerances,
                     const std::function<std::string(const std::string& field)>& explain) {
  const std::string at = where(channel, index, recorded.log_utime);
  spy::DecodedMessage a, b;
  const auto sa = spy::decode_message(schema, recorded.data.data(), recorded.data.size(), &a);
  const auto sb = spy::decode_message(schema, replayed.data(), replayed.size(), &b);
  if (sa != spy::DecodeStatus::kOk || sb != spy::DecodeStatus::kOk) {
    difference(channel, at + ": cannot decode (recorded: " + spy::to_string(sa) +
                            ", replayed: " + spy::to_string(sb) + ")");
    return false;
  }
  if (a.type != b.type) {
    difference(channel, at + ": type " + a.type->full_name + " became " + b.type->full_name);
    return false;
  }
  const auto d = first_difference(a.value, b.value, tolerances);
  if (!d) return true;
  char tolerance[48] = "";
  if (d->tolerance > 0) std::snprintf(tolerance, sizeof tolerance, " (tolerance %g)", d->tolerance);
  difference(channel, at + ", " + a.type->full_name + " field " +
                          (d->field.empty() ? "(whole)" : d->field) + ": recorded " + d->recorded +
                          ", replayed " + d->replayed + tolerance +
                          (explain ? explain(d->field) : std::string()));
  return false;
}

void Report::summary(std::FILE* out) const {
  for (const auto& [channel, c] : channels_) {
    std::fprintf(out, "%s: %zu recorded, %zu replayed, %zu differ\n", channel.c_str(), c.recorded,
                 c.replayed, c.differing);
  }
  if (failures_ == 0) {
    std::fprintf(out, "replay: all outputs agree with the log\n");
  } else {
    std::fprintf(out, "replay: %d difference(s)\n", failures_);
  }
}

}  // namespace ardop::replay
