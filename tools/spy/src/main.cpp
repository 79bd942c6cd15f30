// ardop-spy: the terminal spy for the robot laptop over ssh (lcm-spy stays the
// GUI). With no channel it shows every live channel with its rate, bandwidth,
// type (by LCM fingerprint) and error counts, refreshed every second, or once
// with --once; with a channel it prints every message there, field by field.
// Only I/O lives here: the schema, codec, text and table are ardop_spy_codec.
#include <unistd.h>

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <ctime>
#include <lcm/lcm-cpp.hpp>
#include <regex>
#include <string>

#include "ardop/heartbeat_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/spy/catalogue.hpp"
#include "ardop/spy/channel_table.hpp"
#include "ardop/spy/codec.hpp"
#include "ardop/spy/format.hpp"
#include "ardop/spy/schema.hpp"

namespace {

using ardop::runtime::Node;
using namespace ardop::spy;

constexpr double kOnceDefaultDuration_s = 3.0;
constexpr double kStopCheckPeriod_s = 0.05;
const char* const kClearScreen = "\033[H\033[2J";

struct Options {
  std::string channel;  // regular expression; empty: table mode
  bool once = false;
  double duration_s = 0.0;  // 0: until interrupted (--once: kOnceDefaultDuration_s)
  int count = 0;            // channel mode: stop after this many messages; 0: no limit
  int max_array = 16;
  double refresh_s = 1.0;
};

std::string type_text(const DecodedMessage& decoded, DecodeStatus status) {
  if (status == DecodeStatus::kTooShort) return "? (no fingerprint)";
  if (decoded.type != nullptr) return decoded.type->full_name;
  char text[32];
  std::snprintf(text, sizeof text, "? 0x%016" PRIx64, decoded.fingerprint);
  return text;
}

std::string wall_clock_text() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()) % 1000;
  std::tm local{};
  localtime_r(&seconds, &local);
  char text[32];
  std::snprintf(text, sizeof text, "%02d:%02d:%02d.%03d", local.tm_hour, local.tm_min, local.tm_sec,
                static_cast<int>(ms.count()));
  return text;
}

class Spy {
 public:
  Spy(Node& node, const Options& options)
      : node_(node),
        options_(options),
        schema_(parse_schema(embedded_catalogue())),
        start_(std::chrono::steady_clock::now()) {
    if (!options_.channel.empty()) {
      try {
        channel_pattern_ = std::regex(options_.channel);
      } catch (const std::regex_error&) {
        throw ardop::runtime::StartupError("channel '" + options_.channel +
                                           "' is not a regular expression");
      }
    }
    format_.max_array_elements = static_cast<size_t>(options_.max_array);
  }

  int run() {
    // Through the runtime, so malformed messages also show in the spy's own heartbeat.
    node_.subscribe_raw(".*", [this](const lcm::ReceiveBuffer& buffer, const std::string& channel) {
      return on_message(static_cast<const uint8_t*>(buffer.data), buffer.data_size, channel);
    });
    ARDOP_LOG_INFO(
        "%zu catalogue types; %s", schema_.types().size(),
        options_.channel.empty() ? "listing channels" : ("printing " + options_.channel).c_str());
    double duration_s = options_.duration_s;
    if (options_.once && duration_s <= 0.0) duration_s = kOnceDefaultDuration_s;
    if (options_.channel.empty() && !options_.once) {
      node_.every(options_.refresh_s, [this] { print_table(isatty(STDOUT_FILENO) != 0); });
    }
    if (duration_s > 0.0) {
      node_.every(kStopCheckPeriod_s, [this, duration_s] {
        if (elapsed_s() >= duration_s) node_.stop();
      });
    }
    const int exit_code = node_.spin();
    if (options_.channel.empty() && options_.once) print_table(false);
    return exit_code;
  }

 private:
  // False for a malformed message (an unknown type is not the message's fault).
  bool on_message(const uint8_t* data, size_t size, const std::string& channel) {
    DecodedMessage decoded;
    const DecodeStatus status = decode_message(schema_, data, size, &decoded);
    // An unknown type is not the message's fault; everything else that is not ok is.
    const bool malformed =
        status != DecodeStatus::kOk && status != DecodeStatus::kUnknownFingerprint;
    table_.on_message(channel, elapsed_s(), size, type_text(decoded, status), !malformed);
    if (status == DecodeStatus::kOk && channel == ardop::runtime::channels::kHealth &&
        decoded.fingerprint == static_cast<uint64_t>(ardop::heartbeat_t::getHash())) {
      on_heartbeat(data, size);
    }
    if (!options_.channel.empty() && std::regex_match(channel, channel_pattern_)) {
      print_message(channel, size, decoded, status);
    }
    return !malformed;
  }

  void on_heartbeat(const uint8_t* data, size_t size) {
    ardop::heartbeat_t beat;
    if (beat.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) return;
    // The spy's own heartbeat repeats what DEC_ERR already counts: never add it to SUB_ERR.
    if (beat.pid == getpid() && beat.process == node_.name()) return;
    std::vector<ReportedCounts> counts;
    for (int32_t i = 0; i < beat.num_channels; ++i) {
      counts.push_back({beat.channel[i], beat.decode_errors[i], beat.dropped[i]});
    }
    table_.on_heartbeat(beat.hostname + ":" + std::to_string(beat.pid), counts);
  }

  void print_message(const std::string& channel, size_t size, const DecodedMessage& decoded,
                     DecodeStatus status) {
    std::string text = wall_clock_text() + " " + channel + " " + type_text(decoded, status) + " (" +
                       std::to_string(size) + " bytes)";
    if (status == DecodeStatus::kOk) {
      text += "\n" + format_fields(decoded.value, format_);
    } else if (status != DecodeStatus::kUnknownFingerprint) {
      text += std::string(": malformed, ") + to_string(status) + "\n";
    } else {
      text += ": not a catalogue type\n";
    }
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
    if (options_.count > 0 && ++printed_ >= options_.count) node_.stop();
  }

  void print_table(bool clear_screen) {
    const std::string text = format_table(table_.rows(elapsed_s()));
    if (clear_screen) std::fputs(kClearScreen, stdout);
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
  }

  double elapsed_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

  Node& node_;
  Options options_;
  Schema schema_;
  ChannelTable table_;
  FormatOptions format_;
  std::regex channel_pattern_;
  std::chrono::steady_clock::time_point start_;
  int printed_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli(
      "ardop-spy",
      "Terminal LCM spy. Without CHANNEL: a table of live channels (rate, bandwidth, type by\n"
      "fingerprint, decode errors; drops and subscriber errors from the processes'\n"
      "heartbeats), refreshed every second. With CHANNEL (a name or regular expression):\n"
      "every message on it, decoded field by field from the embedded message catalogue.");
  Options options;
  cli.add_option("--channel", &options.channel, "channel (regular expression) to print");
  cli.add_flag("--once", &options.once, "print the table once, after --duration, and exit");
  cli.add_option("--duration", &options.duration_s,
                 "s, exit after this long (0: until interrupted; --once: 3 s)");
  cli.add_option("--count", &options.count, "exit after printing this many messages (0: no limit)");
  cli.add_option("--max-array", &options.max_array, "array elements shown before \"...\"");
  cli.add_option("--refresh", &options.refresh_s, "s, table refresh period");
  cli.set_positional_usage("[CHANNEL]", 0, 1);
  return ardop::runtime::run_process(cli, argc, argv, [&](Node& node) {
    if (!cli.positional().empty()) options.channel = cli.positional().front();
    if (options.max_array < 0 || options.refresh_s <= 0.0 || options.duration_s < 0.0) {
      throw ardop::runtime::StartupError(
          "--max-array and --duration must not be negative, --refresh must be positive");
    }
    Spy spy(node, options);
    return spy.run();
  });
}
