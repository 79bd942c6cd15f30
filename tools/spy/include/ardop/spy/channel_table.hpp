// Per-channel statistics of ardop-spy's table: rate, bandwidth, type, the
// spy's own decode errors, and the drops and decode errors that subscribers
// report in their heartbeats (LCM drops silently; ARDOP processes count and
// publish what they lost, so the spy sums those). Pure: the caller passes the
// time of every event, so the arithmetic is testable without a clock.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <vector>

namespace ardop::spy {

struct ChannelRow {
  std::string channel;
  std::string type;  // "ardop.joint_state_t", or "? 0x0123456789abcdef" for an unknown fingerprint
  double rate_hz = 0.0;                // Hz, over the last window
  double bandwidth_Bps = 0.0;          // bytes/s, over the last window
  int64_t messages = 0;                // received by the spy since it started
  int64_t decode_errors = 0;           // messages the spy could not decode (known type, bad body)
  int64_t reported_dropped = 0;        // sum over subscribers' heartbeats: overwritten before use
  int64_t reported_decode_errors = 0;  // sum over subscribers' heartbeats
  double age_s = 0.0;                  // s since the newest message
};

// One subscriber's latest heartbeat counters for one channel.
struct ReportedCounts {
  std::string channel;
  int64_t decode_errors = 0;
  int64_t dropped = 0;
};

class ChannelTable {
 public:
  explicit ChannelTable(double window_s = 2.0) : window_s_(window_s) {}

  // type_text: see ChannelRow::type; decoded: false when the body was malformed.
  void on_message(const std::string& channel, double time_s, size_t bytes,
                  const std::string& type_text, bool decoded);
  // The newest counters of one process (keyed by host and pid): they replace its previous ones.
  void on_heartbeat(const std::string& process_key, const std::vector<ReportedCounts>& counts);

  // Every channel seen, sorted by name, including channels only reported by heartbeats.
  std::vector<ChannelRow> rows(double now_s) const;

 private:
  struct Arrival {
    double time_s;
    size_t bytes;
  };
  struct Channel {
    std::string type;
    int64_t messages = 0;
    int64_t decode_errors = 0;
    double first_s = 0.0;
    double newest_s = 0.0;
    std::deque<Arrival> recent;  // arrivals within the window before newest_s
  };

  double window_s_;
  std::map<std::string, Channel> channels_;
  std::map<std::string, std::vector<ReportedCounts>> reports_;
};

// The table as fixed-width text with a header line and a legend; ends with a newline.
std::string format_table(const std::vector<ChannelRow>& rows);

}  // namespace ardop::spy
