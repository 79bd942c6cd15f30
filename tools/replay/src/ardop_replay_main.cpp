// ardop-replay LOG: the log-replay regression check of one process.
//
// Bus mode (default): it reads a recorded LCM log (lcm::LogFile), sends the
// messages of the --inputs channels to the bus in the log's order, waits
// after each for the answers the log recorded after it on the --outputs
// channels, and compares every answer field by field (decoded from the
// message catalogue) with the recorded one, within --tolerance. Run it on an
// isolated bus (tools/netns-run) with a fresh instance of the process under
// test; it refuses to send motion commands (ARDOP_TRAJECTORY,
// ARDOP_JOINT_TARGET, ARDOP_ARM) unless --allow-motion-commands is given.
//
//   ardop-replay tests/data/motion_session.lcm
//     --inputs ARDOP_JOINT_STATE,ARDOP_IK_REQUEST,ARDOP_PLAN_REQUEST
//     --outputs ARDOP_IK_RESPONSE,ARDOP_PLAN_RESPONSE --tolerance utime=ignore
//
// Core mode (--core vision|controller): no bus at all; the log's inputs are
// given to that process's library core in this process, in the log's order
// and on its clock (vision_replay.hpp, controller_replay.hpp), and its
// outputs compared with the log's: ardop-vision's detections and map,
// ardop-controller's serial frames (from a log recorded with --trace).
//
//   ardop-replay tests/data/vision_session.lcm --core vision
//   ardop-replay tests/data/controller_session.lcm --core controller
//
// Either way it prints the channel, log time, message number and field of
// the first difference with both values, the number of differing messages
// per channel, and exits 0 only if everything agreed (1: differences; core
// mode: 2 when the log or a configuration cannot be read).
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <set>

#include "ardop/replay/compare.hpp"
#include "ardop/replay/controller_replay.hpp"
#include "ardop/replay/report.hpp"
#include "ardop/replay/vision_replay.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/spy/catalogue.hpp"
#include "ardop_limits.h"
#include "controller_params.hpp"

namespace {

using namespace ardop;
using ardop::runtime::Node;

std::vector<replay::Event> read_log(const std::string& path) {
  try {
    return replay::read_log(path);
  } catch (const std::runtime_error& e) {
    throw runtime::StartupError(e.what());
  }
}

struct CoreOptions {
  std::string core;
  std::string vision_config;
  std::string controller_config;
  double min_map_agreement = 1.0;
  int pulse_tolerance = 0;
  bool any_firmware = false;
  std::string clock = "auto";
};

// --core: the replay of one process's library core, without a bus.
int replay_core(const runtime::CommandLine& cli, const CoreOptions& o,
                const std::string& tolerance_text, double default_abs) {
  try {
    const std::string path = cli.positional()[0];
    const std::vector<replay::Event> log = replay::read_log(path);
    if (log.empty()) throw std::runtime_error(path + ": the log is empty");
    const RobotDescription robot = load_robot_description(cli.config_path());
    replay::Report report(log.front().log_utime, stdout);
    if (o.core == "vision") {
      const std::string config_path = o.vision_config.empty()
                                          ? vision::default_vision_config_path(cli.config_path())
                                          : o.vision_config;
      const vision::VisionConfig config = vision::load_vision_config(config_path);
      replay::VisionReplayOptions options;
      if (!tolerance_text.empty() || default_abs != 0) {
        options.detection_tolerances = replay::Tolerances::parse(tolerance_text, default_abs);
      }
      options.min_map_agreement = o.min_map_agreement;
      if (o.clock == "sim") {
        options.clock = replay::VisionReplayOptions::Clock::kSim;
      } else if (o.clock == "log") {
        options.clock = replay::VisionReplayOptions::Clock::kLog;
      } else if (o.clock != "auto") {
        std::fprintf(stderr, "ardop-replay: --clock: auto, sim or log, not '%s'\n",
                     o.clock.c_str());
        return 2;
      }
      std::printf("%s: ardop-vision core (%s); detections: %s; map: occupied voxels agree >= %g\n",
                  path.c_str(), config_path.c_str(),
                  options.detection_tolerances.describe().c_str(), options.min_map_agreement);
      const size_t slash = config_path.find_last_of('/');
      const replay::VisionReplayStats stats = replay::replay_vision(
          log, robot, config, slash == std::string::npos ? "." : config_path.substr(0, slash),
          options, &report);
      std::printf(
          "vision: %zu inputs fed on the %s clock, %zu frames mapped, %zu maps compared "
          "(lowest agreement %.4f)\n",
          stats.inputs_fed, stats.clock_from_sim ? "SIM_CLOCK" : "logger's", stats.frames_mapped,
          stats.maps_compared, stats.worst_map_agreement);
      std::string classes;
      for (const auto& [name, count] : stats.detections_by_class) {
        classes += (classes.empty() ? "" : ", ") + name + " " + std::to_string(count);
      }
      std::printf("vision: detections %s; board found in %zu frames\n",
                  classes.empty() ? "none" : classes.c_str(), stats.board_frames);
    } else if (o.core == "controller") {
      const std::string config_path =
          o.controller_config.empty()
              ? controller::default_controller_config_path(robot.source_path)
              : o.controller_config;
      const controller::ControllerConfig config = controller::load_controller_config(config_path);
      replay::ControllerReplayOptions options;
      options.params = config.params;
      options.reply_timeout_s = config.reply_timeout_s;
      options.expected_build_id = ARDOP_LIMITS_BUILD_ID;
      options.check_build_id = !o.any_firmware;
      options.pulse_tolerance_half_us = o.pulse_tolerance;
      std::printf("%s: ardop-controller core (%s); frames: ARM exact, SET_TARGETS %s\n",
                  path.c_str(), config_path.c_str(),
                  o.pulse_tolerance == 0
                      ? "byte-exact"
                      : ("within " + std::to_string(o.pulse_tolerance) + " half-us").c_str());
      const replay::ControllerReplayStats stats =
          replay::replay_controller(log, robot, options, &report);
      std::printf(
          "controller: %zu trace events, %zu ticks, %zu inputs, %zu frames compared, "
          "largest pulse difference %d half-us\n",
          stats.trace_events, stats.ticks, stats.inputs, stats.frames_compared,
          stats.max_pulse_error_half_us);
      for (const auto& [channel, count] : stats.inputs_not_taken) {
        std::printf("controller: %zu logged %s message(s) never taken by the controller\n", count,
                    channel.c_str());
      }
    } else {
      std::fprintf(stderr, "ardop-replay: --core: vision or controller, not '%s'\n",
                   o.core.c_str());
      return 2;
    }
    report.summary(stdout);
    return report.failures() == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ardop-replay: error: %s\n", e.what());
    return 2;
  }
}

}  // namespace

int main(int argc, char** argv) {
  runtime::CommandLine cli("ardop-replay",
                           "Feeds a log's input channels to the running process under test and "
                           "compares what it publishes with the log.");
  cli.set_positional_usage("LOG", 1, 1);
  std::string inputs_text, outputs_text, tolerance_text;
  double default_abs = 0;
  double timeout_s = 10;
  double settle_s = 0.5;
  bool allow_motion = false;
  cli.add_option("--inputs", &inputs_text, "channels to send, in log order (a,b,...)");
  cli.add_option("--outputs", &outputs_text, "channels to compare (a,b,...)");
  cli.add_option("--tolerance", &tolerance_text, "FIELD=ignore|NUMBER,... per field");
  cli.add_option("--default-tolerance", &default_abs, "absolute tolerance of every other number");
  cli.add_option("--timeout", &timeout_s, "s to wait for the answers to one input");
  cli.add_option("--settle", &settle_s, "s to wait for unexpected extra answers at the end");
  cli.add_flag("--allow-motion-commands", &allow_motion,
               "also send ARDOP_TRAJECTORY, ARDOP_JOINT_TARGET and ARDOP_ARM");
  CoreOptions core;
  cli.add_option("--core", &core.core,
                 "vision or controller: replay that process's library core here, no bus "
                 "(--inputs/--outputs are then fixed)");
  cli.add_option("--vision-config", &core.vision_config,
                 "--core vision: vision settings (default: vision.yaml next to --config)");
  cli.add_option("--map-agreement", &core.min_map_agreement,
                 "--core vision: occupied-voxel agreement each map needs (1: the same voxels)",
                 runtime::NumberRange{0.0, 1.0});
  cli.add_option("--clock", &core.clock,
                 "--core vision: the clock ardop-vision ran on: sim (SIM_CLOCK: --sim-time), log "
                 "(the logger's timestamps: wall clock) or auto (sim if the log has SIM_CLOCK)");
  cli.add_option("--controller-config", &core.controller_config,
                 "--core controller: tunables (default: controller.yaml next to --config)");
  cli.add_option("--pulse-tolerance", &core.pulse_tolerance,
                 "--core controller: half-us per SET_TARGETS channel (0: byte-exact)");
  cli.add_flag("--any-firmware", &core.any_firmware,
               "--core controller: as ardop-controller --any-firmware");
  // The core replays touch no bus: they parse and run here, without a Node.
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--core" || arg.rfind("--core=", 0) == 0) {
      if (const auto exit_code = cli.parse(argc, argv)) return *exit_code;
      return replay_core(cli, core, tolerance_text, default_abs);
    }
  }
  return runtime::run_process(cli, argc, argv, [&](Node& node) {
    const auto inputs = ardop::runtime::split_list(inputs_text),
               outputs = ardop::runtime::split_list(outputs_text);
    if (inputs.empty() || outputs.empty()) {
      throw runtime::StartupError("--inputs and --outputs must each name at least one channel");
    }
    for (const auto& channel : inputs) {
      if (!allow_motion &&
          (channel == runtime::channels::kTrajectory ||
           channel == runtime::channels::kJointTarget || channel == runtime::channels::kArm)) {
        throw runtime::StartupError("--inputs " + channel +
                                    " would move a robot on this bus; pass "
                                    "--allow-motion-commands on an isolated bus only");
      }
    }
    const replay::Tolerances tolerances = replay::Tolerances::parse(tolerance_text, default_abs);
    const spy::Schema schema = spy::parse_schema(spy::embedded_catalogue());
    const std::string path = cli.positional()[0];
    const std::vector<replay::Event> log = read_log(path);
    const replay::Schedule schedule = replay::make_schedule(log, inputs, outputs);
    if (schedule.inputs.empty()) throw runtime::StartupError(path + ": no message on the inputs");
    size_t expected_total = 0;
    for (const auto& [channel, events] : schedule.outputs) expected_total += events.size();
    std::printf("%s: %zu inputs, %zu recorded outputs; tolerances: %s\n", path.c_str(),
                schedule.inputs.size(), expected_total, tolerances.describe().c_str());

    std::map<std::string, std::vector<std::vector<uint8_t>>> received;
    for (const auto& channel : outputs) {
      received[channel];
      node.subscribe_raw("^" + channel + "$",
                         [&received](const lcm::ReceiveBuffer& buffer, const std::string& ch) {
                           const auto* bytes = static_cast<const uint8_t*>(buffer.data);
                           received[ch].emplace_back(bytes, bytes + buffer.data_size);
                           return true;
                         });
    }
    node.set_state(heartbeat_t::STATE_RUNNING, "replaying " + path);

    replay::Report report(log.front().log_utime, stdout);  // log times from the log's start
    std::map<std::string, size_t> compared;
    // Compares every answer that arrived and has a recorded counterpart.
    auto compare_new = [&] {
      for (auto& [channel, messages] : received) {
        const auto& recorded = schedule.outputs.count(channel) != 0 ? schedule.outputs.at(channel)
                                                                    : std::vector<replay::Event>{};
        for (size_t& i = compared[channel]; i < messages.size() && i < recorded.size(); ++i) {
          report.compare(schema, channel, i, recorded[i], messages[i], tolerances);
        }
      }
    };

    for (const replay::Step& step : schedule.steps) {
      const replay::Event& input = schedule.inputs[step.input];
      node.lcm().publish(input.channel, input.data.data(),
                         static_cast<unsigned>(input.data.size()));
      const auto deadline = Node::Clock::now() + std::chrono::duration_cast<Node::Clock::duration>(
                                                     std::chrono::duration<double>(timeout_s));
      auto answered = [&] {
        for (const auto& [channel, count] : step.outputs_done) {
          if (received[channel].size() < count) return false;
        }
        return true;
      };
      // Drain once even when nothing is expected, so answers stay in order.
      node.spin_once(0.0);
      while (!answered() && Node::Clock::now() < deadline && node.spin_once(0.01)) {
      }
      if (node.stopping()) return 1;
      if (!answered()) {
        for (const auto& [channel, count] : step.outputs_done) {
          if (received[channel].size() >= count) continue;
          const size_t index = received[channel].size();
          char line[120];
          std::snprintf(line, sizeof line, ": no answer within %.1f s of input %zu (%s)", timeout_s,
                        step.input + 1, input.channel.c_str());
          report.difference(
              channel,
              report.where(channel, index, schedule.outputs.at(channel)[index].log_utime) + line);
          break;
        }
        break;  // the process under test is stuck or dead: later answers mean nothing
      }
      compare_new();
    }
    const auto settle_until =
        Node::Clock::now() +
        std::chrono::duration_cast<Node::Clock::duration>(std::chrono::duration<double>(settle_s));
    while (Node::Clock::now() < settle_until && node.spin_once(0.02)) {
    }
    compare_new();
    for (const auto& [channel, messages] : received) {
      const size_t recorded =
          schedule.outputs.count(channel) ? schedule.outputs.at(channel).size() : 0;
      if (messages.size() > recorded) {
        report.failure(channel + ": " + std::to_string(messages.size()) + " messages published, " +
                       std::to_string(recorded) + " recorded");
      }
      report.counts(channel, recorded, messages.size());
    }
    report.summary(stdout);
    return report.failures() == 0 ? 0 : 1;
  });
}
