// tamper_log IN OUT: a copy of an LCM log with one recorded output changed,
// for the replay tests' proof that a difference is found and named:
//   --shift-detection M  the first ARDOP_DETECTIONS message with a detection:
//                        its first detection's x position moved by M metres;
//   --bump-target N      the first SET_TARGETS frame of the controller trace
//                        written after the first ARM frame: channel
//                        --channel's target moved by N half-us;
//   --drop-trace-event K the K-th ARDOP_CONTROLLER_TRACE message (from 1) left out.
// Everything else is copied byte for byte. Exit 1 if nothing was changed.
#include <cstdio>
#include <lcm/lcm-cpp.hpp>

#include "ardop/controller_trace_t.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/protocol.h"
#include "ardop/runtime/command_line.hpp"

namespace {

template <class Msg>
std::vector<uint8_t> encode(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli("tamper_log",
                                  "Copies an LCM log with one recorded output changed.");
  double shift_m = 0;
  int bump = 0, channel = 14, drop = 0;
  cli.add_option("--shift-detection", &shift_m, "m added to the first detection's x");
  cli.add_option("--bump-target", &bump, "half-us added to one traced SET_TARGETS channel");
  cli.add_option("--channel", &channel, "the board channel --bump-target changes (0..15)");
  cli.add_option("--drop-trace-event", &drop, "the trace message (from 1) left out");
  cli.set_positional_usage("IN OUT", 2, 2);
  if (const auto code = cli.parse(argc, argv)) return *code;
  lcm::LogFile in(cli.positional()[0], "r");
  lcm::LogFile out(cli.positional()[1], "w");
  if (!in.good() || !out.good()) {
    std::fprintf(stderr, "tamper_log: cannot open the logs\n");
    return 2;
  }
  bool changed = false, seen_arm = false;
  int trace_index = 0;
  for (const lcm::LogEvent* e = in.readNextEvent(); e != nullptr; e = in.readNextEvent()) {
    lcm::LogEvent copy = *e;
    std::vector<uint8_t> bytes(static_cast<const uint8_t*>(e->data),
                               static_cast<const uint8_t*>(e->data) + e->datalen);
    if (!changed && shift_m != 0 && e->channel == "ARDOP_DETECTIONS") {
      ardop::detections_t msg;
      if (msg.decode(bytes.data(), 0, e->datalen) == e->datalen && msg.num_detections > 0) {
        msg.position[0][0] += shift_m;
        bytes = encode(msg);
        changed = true;
        std::printf("tamper_log: ARDOP_DETECTIONS of image %lld: %s x moved by %g m\n",
                    static_cast<long long>(msg.image_sequence), msg.class_name[0].c_str(), shift_m);
      }
    }
    if (e->channel == "ARDOP_CONTROLLER_TRACE") {
      ++trace_index;
      if (drop == trace_index) {
        std::printf("tamper_log: trace message %d left out\n", trace_index);
        changed = true;
        continue;
      }
      ardop::controller_trace_t msg;
      if (!changed && bump != 0 && msg.decode(bytes.data(), 0, e->datalen) == e->datalen &&
          msg.event == ardop::controller_trace_t::EVENT_FRAME_SENT) {
        if (msg.frame_type == ARDOP_MSG_ARM) seen_arm = true;
        if (seen_arm && msg.frame_type == ARDOP_MSG_SET_TARGETS && channel >= 0 &&
            channel < ARDOP_CHANNEL_COUNT) {
          ardop_frame_t frame{};
          frame.type = static_cast<uint8_t>(msg.frame_type);
          frame.len = static_cast<uint8_t>(msg.payload.size());
          std::copy(msg.payload.begin(), msg.payload.end(), frame.payload);
          ardop_set_targets_t targets;
          if (ardop_unpack_set_targets(&frame, &targets)) {
            targets.target_half_us[channel] =
                static_cast<uint16_t>(targets.target_half_us[channel] + bump);
            ardop_pack_set_targets(&targets, static_cast<uint8_t>(msg.frame_seq), &frame);
            msg.payload.assign(frame.payload, frame.payload + frame.len);
            bytes = encode(msg);
            changed = true;
            std::printf(
                "tamper_log: trace message %d (SET_TARGETS): channel %d moved by %d half-us\n",
                trace_index, channel, bump);
          }
        }
      }
    }
    copy.data = bytes.data();
    copy.datalen = static_cast<int32_t>(bytes.size());
    out.writeEvent(&copy);
  }
  if (!changed) std::fprintf(stderr, "tamper_log: nothing matched, nothing changed\n");
  return changed ? 0 : 1;
}
