// Test helper for the multi-process tests: publishes the catalogue samples,
// receives and checks them in another process, checks an lcm-logger log of
// them, and streams one type or malformed bytes for the ardop-spy tests.
// The LCM URL is $LCM_DEFAULT_URL (the isolated bus of tools/netns-run).
//
//   lcm_samples publish   --prefix RT. --done RT_DONE    every type on RT.<type> until RT_DONE
//   lcm_samples receive   --prefix RT. --done RT_DONE    exit 0 once every type came intact
//   lcm_samples check-log --prefix RT. --log FILE        every RT.* event intact, every type there
//   lcm_samples stream    --type joint_state_t --channel C --rate 50 --duration 3
//   lcm_samples garbage   --channel C --count 20 [--fingerprint-of joint_state_t]
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <random>
#include <set>
#include <string>
#include <thread>

#include "sample_messages.hpp"

namespace {

using ardop::testing::catalogue_samples;
using ardop::testing::find_sample;
using ardop::testing::SampleType;
using Clock = std::chrono::steady_clock;

constexpr int kDonePublishCount = 3;
constexpr uint32_t kGarbageSeed = 20261213;

std::map<std::string, std::string> parse_options(int argc, char** argv) {
  std::map<std::string, std::string> options;
  for (int i = 2; i + 1 < argc; i += 2) options[argv[i]] = argv[i + 1];
  return options;
}

std::string option(const std::map<std::string, std::string>& options, const std::string& name,
                   const std::string& fallback) {
  const auto it = options.find(name);
  return it == options.end() ? fallback : it->second;
}

Clock::time_point after(double seconds) {
  return Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// Why an event is not the sample it should be, or "" if it is intact.
std::string check_intact(const SampleType& sample, const uint8_t* data, size_t size) {
  if (size != sample.encoded.size() || std::memcmp(data, sample.encoded.data(), size) != 0) {
    return "bytes differ from the sample (" + std::to_string(size) + " bytes, expected " +
           std::to_string(sample.encoded.size()) + ")";
  }
  std::vector<uint8_t> reencoded;
  if (!sample.decode_and_reencode(data, size, &reencoded)) return "does not decode";
  if (reencoded != sample.encoded) return "decodes to other values";
  return "";
}

int publish(lcm::LCM& lcm, const std::map<std::string, std::string>& options) {
  const std::string prefix = option(options, "--prefix", "RT.");
  const std::string done_channel = option(options, "--done", "RT_DONE");
  const int period_ms = std::stoi(option(options, "--period-ms", "50"));
  const int min_rounds = std::stoi(option(options, "--min-rounds", "3"));
  const auto deadline = after(std::stod(option(options, "--timeout", "20")));
  bool done = false;
  lcm.subscribeFunction(
      done_channel,
      +[](const lcm::ReceiveBuffer*, const std::string&, bool* flag) { *flag = true; }, &done);
  // Repeat the whole catalogue until the receiver says it has everything:
  // the receiver and the logger may subscribe after our first round.
  int rounds = 0;
  while (!(done && rounds >= min_rounds)) {
    if (Clock::now() > deadline) {
      std::fprintf(stderr, "publish: no %s after %d rounds\n", done_channel.c_str(), rounds);
      return 1;
    }
    for (const SampleType& sample : catalogue_samples()) {
      lcm.publish(prefix + sample.name, sample.encoded.data(),
                  static_cast<unsigned>(sample.encoded.size()));
    }
    ++rounds;
    const auto next_round = after(period_ms / 1000.0);
    while (Clock::now() < next_round) lcm.handleTimeout(period_ms);
  }
  std::printf("publish: %d rounds of %zu types\n", rounds, catalogue_samples().size());
  return 0;
}

struct ReceiveState {
  std::string prefix;
  std::set<std::string> intact;
  int corrupt = 0;
};

void on_received(const lcm::ReceiveBuffer* buffer, const std::string& channel,
                 ReceiveState* state) {
  const std::string name = channel.substr(state->prefix.size());
  const SampleType* sample = find_sample(name);
  if (sample == nullptr) {
    std::fprintf(stderr, "receive: %s is not a catalogue type\n", channel.c_str());
    ++state->corrupt;
    return;
  }
  const std::string problem =
      check_intact(*sample, static_cast<const uint8_t*>(buffer->data), buffer->data_size);
  if (!problem.empty()) {
    std::fprintf(stderr, "receive: %s %s\n", channel.c_str(), problem.c_str());
    ++state->corrupt;
    return;
  }
  state->intact.insert(name);
}

int receive(lcm::LCM& lcm, const std::map<std::string, std::string>& options) {
  ReceiveState state;
  state.prefix = option(options, "--prefix", "RT.");
  const std::string done_channel = option(options, "--done", "RT_DONE");
  const auto deadline = after(std::stod(option(options, "--timeout", "20")));
  // LCM subscribes by regular expression: escape the prefix's punctuation.
  std::string pattern;
  for (char c : state.prefix) {
    if (!std::isalnum(static_cast<unsigned char>(c))) pattern += '\\';
    pattern += c;
  }
  lcm.subscribeFunction(pattern + ".*", &on_received, &state);
  while (state.intact.size() < catalogue_samples().size() && Clock::now() < deadline) {
    lcm.handleTimeout(100);
  }
  for (int i = 0; i < kDonePublishCount; ++i) {
    lcm.publish(done_channel, "", 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (const SampleType& sample : catalogue_samples()) {
    if (state.intact.count(sample.name) == 0) {
      std::fprintf(stderr, "receive: no intact %s\n", sample.name.c_str());
    }
  }
  std::printf("receive: %zu of %zu types intact, %d corrupt messages\n", state.intact.size(),
              catalogue_samples().size(), state.corrupt);
  return state.intact.size() == catalogue_samples().size() && state.corrupt == 0 ? 0 : 1;
}

int check_log(const std::map<std::string, std::string>& options) {
  const std::string prefix = option(options, "--prefix", "RT.");
  const std::string path = option(options, "--log", "");
  lcm::LogFile log(path, "r");
  if (!log.good()) {
    std::fprintf(stderr, "check-log: cannot read %s\n", path.c_str());
    return 1;
  }
  std::map<std::string, int> intact;
  int corrupt = 0;
  for (const lcm::LogEvent* event = log.readNextEvent(); event != nullptr;
       event = log.readNextEvent()) {
    if (event->channel.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string name = event->channel.substr(prefix.size());
    const SampleType* sample = find_sample(name);
    const std::string problem =
        sample == nullptr ? "is not a catalogue type"
                          : check_intact(*sample, static_cast<const uint8_t*>(event->data),
                                         static_cast<size_t>(event->datalen));
    if (!problem.empty()) {
      std::fprintf(stderr, "check-log: event %lld on %s %s\n",
                   static_cast<long long>(event->eventnum), event->channel.c_str(),
                   problem.c_str());
      ++corrupt;
      continue;
    }
    ++intact[name];
  }
  bool complete = true;
  for (const SampleType& sample : catalogue_samples()) {
    if (intact[sample.name] == 0) {
      std::fprintf(stderr, "check-log: no %s in %s\n", sample.name.c_str(), path.c_str());
      complete = false;
    }
  }
  std::printf("check-log: %zu types, %d corrupt events\n", intact.size(), corrupt);
  return complete && corrupt == 0 ? 0 : 1;
}

int stream(lcm::LCM& lcm, const std::map<std::string, std::string>& options) {
  const SampleType* sample = find_sample(option(options, "--type", "joint_state_t"));
  if (sample == nullptr) {
    std::fprintf(stderr, "stream: unknown --type\n");
    return 2;
  }
  const std::string channel = option(options, "--channel", "ARDOP_JOINT_STATE");
  const double rate_hz = std::stod(option(options, "--rate", "50"));
  const auto end = after(std::stod(option(options, "--duration", "3")));
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
  int sent = 0;
  // Absolute deadlines, so the published rate is exact on average.
  for (auto next = Clock::now(); next < end; next += period) {
    std::this_thread::sleep_until(next);
    lcm.publish(channel, sample->encoded.data(), static_cast<unsigned>(sample->encoded.size()));
    ++sent;
  }
  std::printf("stream: %d %s on %s\n", sent, sample->name.c_str(), channel.c_str());
  return 0;
}

int garbage(lcm::LCM& lcm, const std::map<std::string, std::string>& options) {
  const std::string channel = option(options, "--channel", "GARBAGE");
  const int count = std::stoi(option(options, "--count", "20"));
  const std::string fingerprint_of = option(options, "--fingerprint-of", "");
  std::mt19937 random(kGarbageSeed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> length(0, 200);
  for (int i = 0; i < count; ++i) {
    std::vector<uint8_t> data(static_cast<size_t>(length(random)));
    for (uint8_t& b : data) b = static_cast<uint8_t>(byte(random));
    if (!fingerprint_of.empty()) {
      // A known fingerprint followed by random bytes: the body must fail to decode.
      const SampleType* sample = find_sample(fingerprint_of);
      if (sample == nullptr) return 2;
      data.insert(data.begin(), sample->encoded.begin(), sample->encoded.begin() + 8);
    }
    lcm.publish(channel, data.data(), static_cast<unsigned>(data.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::printf("garbage: %d messages on %s\n", count, channel.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s publish|receive|check-log|stream|garbage [--option value]...\n",
                 argv[0]);
    return 2;
  }
  const std::string mode = argv[1];
  const auto options = parse_options(argc, argv);
  if (mode == "check-log") return check_log(options);
  lcm::LCM lcm;
  if (!lcm.good()) {
    std::fprintf(stderr, "%s: LCM did not start (run inside tools/netns-run)\n", argv[0]);
    return 1;
  }
  if (mode == "publish") return publish(lcm, options);
  if (mode == "receive") return receive(lcm, options);
  if (mode == "stream") return stream(lcm, options);
  if (mode == "garbage") return garbage(lcm, options);
  std::fprintf(stderr, "%s: unknown mode %s\n", argv[0], mode.c_str());
  return 2;
}
