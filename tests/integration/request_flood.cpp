// request_flood: sends --count IK requests to ardop-motion as fast as --rate
// allows, collects the answers, then reads ardop-motion's next heartbeat and
// prints the accounting every loss must fit into:
//   sent = motion received + motion kernel_drops   (lost on the way in is counted)
//   motion answered (published) = answers received + our kernel_drops
// Exit 0 when both hold, 1 otherwise. For tests/integration/test_request_accounting.sh.
#include <cstdio>
#include <string>

#include "ardop/heartbeat_t.hpp"
#include "ardop/ik_request_t.hpp"
#include "ardop/ik_response_t.hpp"
#include "ardop/runtime/node.hpp"

using ardop::runtime::Node;

namespace {

int64_t counter_of(const ardop::heartbeat_t& beat, const std::string& channel,
                   const std::vector<int64_t>& values) {
  for (int i = 0; i < beat.num_channels; ++i) {
    if (beat.channel[i] == channel) return values[static_cast<size_t>(i)];
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli("request_flood", "Flood ardop-motion with IK requests.");
  int count = 10000;
  double rate_hz = 10000.0;
  double settle_s = 60.0;
  cli.add_option("--count", &count, "requests to send");
  cli.add_option("--rate", &rate_hz, "requests per second");
  cli.add_option("--settle", &settle_s,
                 "s at most to wait until the answers and a fresh heartbeat add up");
  return ardop::runtime::run_process(cli, argc, argv, [&](Node& node) {
    int64_t answers = 0;
    node.subscribe<ardop::ik_response_t>(ardop::runtime::channels::kIkResponse,
                                         [&](const ardop::ik_response_t&) { ++answers; });
    ardop::heartbeat_t motion_beat;
    bool have_beat = false;
    node.subscribe<ardop::heartbeat_t>(ardop::runtime::channels::kHealth,
                                       [&](const ardop::heartbeat_t& beat) {
                                         if (beat.process != "ardop-motion") return;
                                         motion_beat = beat;
                                         have_beat = true;
                                       });
    ardop::ik_request_t request{};
    request.arm = ardop::ik_request_t::ARM_LEFT;
    request.goal_type = ardop::ik_request_t::GOAL_POSITION_APPROACH;
    // A point in front of the left shoulder, gripper pointing down.
    const double position[3] = {0.30, 0.30, -0.72};
    for (int k = 0; k < 3; ++k) request.position[k] = position[k];
    request.orientation[0] = 1.0;
    request.approach[2] = -1.0;
    int sent = 0;
    const auto start = Node::Clock::now();
    while (sent < count && !node.stopping()) {
      const double due_s = sent / rate_hz;
      const double elapsed_s = std::chrono::duration<double>(Node::Clock::now() - start).count();
      if (elapsed_s >= due_s) {
        request.utime = ardop::runtime::now_utime();
        request.request_id = sent + 1;
        node.publish(ardop::runtime::channels::kIkRequest, request);
        ++sent;
      } else {
        node.spin_once(0.0);
      }
    }
    const auto flood_end = Node::Clock::now();
    const double flood_s = std::chrono::duration<double>(flood_end - start).count();
    // Answers drain, then a heartbeat from after the flood carries the final
    // counters. On a busy machine ardop-motion may still be working through
    // its backlog after any fixed pause: wait until the counts add up, up to
    // --settle (generous: only a loss without a counter never adds up).
    int64_t received = 0, answered = 0, motion_drops = 0, own_drops = 0;
    bool in_accounted = false, out_accounted = false;
    auto account = [&] {
      received =
          counter_of(motion_beat, ardop::runtime::channels::kIkRequest, motion_beat.received);
      answered =
          counter_of(motion_beat, ardop::runtime::channels::kIkResponse, motion_beat.published);
      motion_drops = motion_beat.kernel_drops;
      own_drops = node.kernel_drops();
      in_accounted = have_beat && received + motion_drops == sent;
      out_accounted = have_beat && answers + own_drops == answered;
      return in_accounted && out_accounted;
    };
    const auto settle_end = flood_end + std::chrono::duration_cast<Node::Clock::duration>(
                                            std::chrono::duration<double>(settle_s));
    while (!account() && Node::Clock::now() < settle_end && node.spin_once(0.05)) {
    }
    if (!have_beat) {
      std::printf("request_flood: no heartbeat from ardop-motion\n");
      return 1;
    }
    std::printf(
        "request_flood: sent %d in %.2f s; ardop-motion received %lld, kernel dropped %lld, "
        "answered %lld; answers received %lld, our kernel dropped %lld\n",
        sent, flood_s, static_cast<long long>(received), static_cast<long long>(motion_drops),
        static_cast<long long>(answered), static_cast<long long>(answers),
        static_cast<long long>(own_drops));
    if (!in_accounted) std::printf("request_flood: FAIL: requests lost without a counter\n");
    if (!out_accounted) std::printf("request_flood: FAIL: answers lost without a counter\n");
    return in_accounted && out_accounted ? 0 : 1;
  });
}
