// Sliding-window rate and bandwidth per channel, and the table layout.
#include "ardop/spy/channel_table.hpp"

#include <algorithm>
#include <cstdio>

namespace ardop::spy {

void ChannelTable::on_message(const std::string& channel, double time_s, size_t bytes,
                              const std::string& type_text, bool decoded) {
  Channel& c = channels_[channel];
  if (c.messages == 0) c.first_s = time_s;
  ++c.messages;
  if (!decoded) ++c.decode_errors;
  c.type = type_text;
  c.newest_s = time_s;
  c.recent.push_back({time_s, bytes});
  while (!c.recent.empty() && c.recent.front().time_s < time_s - window_s_) c.recent.pop_front();
}

void ChannelTable::on_heartbeat(const std::string& process_key,
                                const std::vector<ReportedCounts>& counts) {
  reports_[process_key] = counts;
}

std::vector<ChannelRow> ChannelTable::rows(double now_s) const {
  std::map<std::string, ChannelRow> by_channel;
  for (const auto& [name, c] : channels_) {
    ChannelRow& row = by_channel[name];
    row.channel = name;
    row.type = c.type;
    row.messages = c.messages;
    row.decode_errors = c.decode_errors;
    row.age_s = now_s - c.newest_s;
    size_t count = 0;
    double bytes = 0.0;
    double oldest_s = now_s;
    for (const Arrival& arrival : c.recent) {
      if (arrival.time_s < now_s - window_s_) continue;
      ++count;
      bytes += static_cast<double>(arrival.bytes);
      oldest_s = std::min(oldest_s, arrival.time_s);
    }
    // A channel younger than the window is measured over its own life (first
    // to newest message, one interval per message after the first) so the
    // first seconds read the true rate instead of a ramp from zero.
    const bool young = c.first_s > now_s - window_s_;
    if (young && count >= 2 && c.newest_s > oldest_s) {
      const double span_s = c.newest_s - oldest_s;
      row.rate_hz = static_cast<double>(count - 1) / span_s;
      row.bandwidth_Bps =
          bytes * static_cast<double>(count - 1) / static_cast<double>(count) / span_s;
    } else if (!young) {
      row.rate_hz = static_cast<double>(count) / window_s_;
      row.bandwidth_Bps = bytes / window_s_;
    }
  }
  for (const auto& [process, counts] : reports_) {
    for (const ReportedCounts& reported : counts) {
      ChannelRow& row = by_channel[reported.channel];
      if (row.channel.empty()) {
        row.channel = reported.channel;
        row.type = "-";
        row.age_s = -1.0;
      }
      row.reported_dropped += reported.dropped;
      row.reported_decode_errors += reported.decode_errors;
    }
  }
  std::vector<ChannelRow> out;
  for (auto& [name, row] : by_channel) out.push_back(row);
  return out;
}

std::string format_table(const std::vector<ChannelRow>& rows) {
  size_t channel_width = 7;
  size_t type_width = 4;
  for (const ChannelRow& row : rows) {
    channel_width = std::max(channel_width, row.channel.size());
    type_width = std::max(type_width, row.type.size());
  }
  const int cw = static_cast<int>(channel_width);
  const int tw = static_cast<int>(type_width);
  std::string out;
  char line[1024];
  std::snprintf(line, sizeof line, "%-*s  %-*s  %9s  %9s  %8s  %7s  %7s  %7s\n", cw, "CHANNEL", tw,
                "TYPE", "RATE_HZ", "KB/S", "MSGS", "DEC_ERR", "SUB_ERR", "DROPPED");
  out += line;
  for (const ChannelRow& row : rows) {
    std::snprintf(line, sizeof line, "%-*s  %-*s  %9.1f  %9.1f  %8lld  %7lld  %7lld  %7lld\n", cw,
                  row.channel.c_str(), tw, row.type.c_str(), row.rate_hz,
                  row.bandwidth_Bps / 1000.0, static_cast<long long>(row.messages),
                  static_cast<long long>(row.decode_errors),
                  static_cast<long long>(row.reported_decode_errors),
                  static_cast<long long>(row.reported_dropped));
    out += line;
  }
  out +=
      "DEC_ERR: malformed messages seen by the spy; SUB_ERR, DROPPED: decode errors and "
      "newest-wins overwrites reported by subscribers' heartbeats\n";
  return out;
}

}  // namespace ardop::spy
