// The process runtime on LCM's memq:// bus (one process, no network): checked
// decoding, newest-wins mailboxes, heartbeat counters, description publishing,
// timers and stopping.
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <vector>

#include "ardop/arm_request_t.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/robot_description_t.hpp"
#include "ardop/runtime/node.hpp"

namespace {

using ardop::runtime::CommandLine;
using ardop::runtime::Mailbox;
using ardop::runtime::Node;

std::unique_ptr<Node> make_node() {
  static CommandLine cli("ardop-test", "A test.");
  std::string url = "--lcm-url=memq://";
  std::string config = std::string("--config=") + ARDOP_ROBOT_DESCRIPTION;
  char* argv[] = {const_cast<char*>("ardop-test"), url.data(), config.data()};
  EXPECT_EQ(cli.parse(3, argv), std::nullopt);
  return std::make_unique<Node>(cli);
}

ardop::joint_state_t joint_state(double position) {
  ardop::joint_state_t msg;
  msg.utime = ardop::runtime::now_utime();
  msg.num_joints = 1;
  msg.name = {"left_s0"};
  msg.position = {position};
  msg.velocity = {0.0};
  msg.effort = {0.0};
  return msg;
}

// Spins for `seconds` of wall time and at least kMinSpins times: a thread
// starved for the whole window (a busy machine) still handles what is queued
// and runs the timers that came due.
void spin_for(Node& node, double seconds) {
  constexpr int kMinSpins = 5;
  const auto end = Node::Clock::now() + std::chrono::duration_cast<Node::Clock::duration>(
                                            std::chrono::duration<double>(seconds));
  for (int spins = 0; spins < kMinSpins || Node::Clock::now() < end; ++spins) node.spin_once(0.01);
}

// Spins until done() holds, up to 30 s (generous: only a hang takes that long).
bool spin_until(Node& node, const std::function<bool()>& done) {
  const auto end = Node::Clock::now() + std::chrono::seconds(30);
  while (!done() && Node::Clock::now() < end) node.spin_once(0.01);
  return done();
}

TEST(Mailbox, NewestWinsAndOverwritesAreCounted) {
  Mailbox<int> box;
  int value = 0;
  EXPECT_FALSE(box.take(&value));
  box.put(1);
  box.put(2);
  box.put(3);
  EXPECT_TRUE(box.take(&value));
  EXPECT_EQ(value, 3);
  EXPECT_FALSE(box.take(&value));
  EXPECT_EQ(box.overwritten(), 2);
}

TEST(Node, DeliversWellFormedMessages) {
  auto node = make_node();
  std::vector<double> seen;
  node->subscribe<ardop::joint_state_t>(
      "ARDOP_JOINT_STATE", [&](const ardop::joint_state_t& m) { seen.push_back(m.position[0]); });
  node->publish("ARDOP_JOINT_STATE", joint_state(0.5));
  node->publish("ARDOP_JOINT_STATE", joint_state(-0.25));
  spin_for(*node, 0.05);
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_DOUBLE_EQ(seen[0], 0.5);
  EXPECT_DOUBLE_EQ(seen[1], -0.25);
  EXPECT_EQ(node->counters().at("ARDOP_JOINT_STATE").received, 2);
  EXPECT_EQ(node->counters().at("ARDOP_JOINT_STATE").decode_errors, 0);
}

TEST(Node, CountsAndDropsGarbageTruncatedAndWrongTypeMessages) {
  auto node = make_node();
  int delivered = 0;
  node->subscribe<ardop::joint_state_t>("ARDOP_JOINT_STATE",
                                        [&](const ardop::joint_state_t&) { ++delivered; });
  const std::string garbage = "definitely not a joint state";
  node->lcm().publish("ARDOP_JOINT_STATE", garbage.data(), garbage.size());
  // A valid message cut short, and one with trailing bytes.
  const ardop::joint_state_t good = joint_state(1.0);
  std::vector<uint8_t> bytes(good.getEncodedSize() + 3);
  good.encode(bytes.data(), 0, good.getEncodedSize());
  node->lcm().publish("ARDOP_JOINT_STATE", bytes.data(), good.getEncodedSize() - 5);
  node->lcm().publish("ARDOP_JOINT_STATE", bytes.data(), bytes.size());
  ardop::arm_request_t wrong_type;
  wrong_type.utime = 1;
  wrong_type.arm = true;
  wrong_type.source = "test";
  node->publish("ARDOP_JOINT_STATE", wrong_type);
  node->publish("ARDOP_JOINT_STATE", good);
  testing::internal::CaptureStderr();
  spin_for(*node, 0.05);
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_EQ(delivered, 1);
  EXPECT_EQ(node->counters().at("ARDOP_JOINT_STATE").received, 5);
  EXPECT_EQ(node->counters().at("ARDOP_JOINT_STATE").decode_errors, 4);
  // Logged, but at most once per second per channel.
  EXPECT_NE(log.find("ARDOP_JOINT_STATE: dropped"), std::string::npos) << log;
  EXPECT_EQ(log.find("dropped"), log.rfind("dropped")) << log;
}

TEST(Node, RawSubscriptionsCountPerChannelAndTheirRefusals) {
  auto node = make_node();
  std::vector<std::string> seen;
  node->subscribe_raw("TEST_.*", [&](const lcm::ReceiveBuffer& buffer, const std::string& channel) {
    seen.push_back(channel);
    return buffer.data_size > 1;  // a one-byte message is "malformed"
  });
  const std::string two = "ab", one = "a";
  node->lcm().publish("TEST_A", two.data(), two.size());
  node->lcm().publish("TEST_B", one.data(), one.size());
  node->lcm().publish("OTHER", two.data(), two.size());
  testing::internal::CaptureStderr();
  spin_for(*node, 0.05);
  testing::internal::GetCapturedStderr();
  EXPECT_EQ(seen, (std::vector<std::string>{"TEST_A", "TEST_B"}));
  EXPECT_EQ(node->counters().at("TEST_A").received, 1);
  EXPECT_EQ(node->counters().at("TEST_A").decode_errors, 0);
  EXPECT_EQ(node->counters().at("TEST_B").decode_errors, 1);
  EXPECT_EQ(node->counters().count("TEST_.*"), 0u);  // patterns are not channels
}

TEST(Node, HeartbeatReportsCountersIncludingMailboxDrops) {
  auto node = make_node();
  Mailbox<ardop::joint_state_t> box;
  node->subscribe("ARDOP_JOINT_STATE", &box);
  std::vector<ardop::heartbeat_t> beats;
  node->subscribe<ardop::heartbeat_t>("ARDOP_HEALTH",
                                      [&](const ardop::heartbeat_t& b) { beats.push_back(b); });
  for (int i = 0; i < 4; ++i) node->publish("ARDOP_JOINT_STATE", joint_state(i));
  const std::string junk = "xx";
  node->lcm().publish("ARDOP_JOINT_STATE", junk.data(), junk.size());
  testing::internal::CaptureStderr();
  // The first beat at start, the second after 1 s.
  const bool second_beat = spin_until(*node, [&] { return beats.size() >= 2; });
  testing::internal::GetCapturedStderr();
  ASSERT_TRUE(second_beat);
  const ardop::heartbeat_t& beat = beats.back();
  EXPECT_EQ(beat.process, "ardop-test");
  EXPECT_EQ(beat.state,
            int8_t{ardop::heartbeat_t::STATE_RUNNING});  // copy: LCM consts have no definition
  bool found = false;
  for (int i = 0; i < beat.num_channels; ++i) {
    if (beat.channel[i] != "ARDOP_JOINT_STATE") continue;
    found = true;
    EXPECT_EQ(beat.received[i], 5);
    EXPECT_EQ(beat.decode_errors[i], 1);
    EXPECT_EQ(beat.dropped[i], 3);  // four arrived, none taken: three overwritten
  }
  EXPECT_TRUE(found);
  ardop::joint_state_t newest;
  ASSERT_TRUE(box.take(&newest));
  EXPECT_DOUBLE_EQ(newest.position[0], 3.0);
}

TEST(Node, ABurstOfDecodeErrorsIsReportedWholeWithinASecond) {
  auto node = make_node();
  node->subscribe<ardop::joint_state_t>("ARDOP_JOINT_STATE", [](const ardop::joint_state_t&) {});
  const std::string junk = "xx";
  testing::internal::CaptureStderr();
  for (int i = 0; i < 6; ++i) node->lcm().publish("ARDOP_JOINT_STATE", junk.data(), junk.size());
  spin_for(*node, 1.6);
  const std::string log = testing::internal::GetCapturedStderr();
  // The first is logged at once, the other five by the once-a-second summary.
  EXPECT_NE(log.find("dropped 1 malformed or wrong-type message(s) (2 bytes last), 1 since start"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("dropped 5 malformed or wrong-type message(s) (2 bytes last), 6 since start"),
            std::string::npos)
      << log;
}

TEST(Node, ABurstLargerThanLcmsDefaultQueueIsDeliveredWhole) {
  auto node = make_node();
  int delivered = 0;
  node->subscribe<ardop::joint_state_t>("ARDOP_JOINT_STATE",
                                        [&](const ardop::joint_state_t&) { ++delivered; });
  // LCM queues 30 messages per subscription unless told otherwise.
  for (int i = 0; i < 500; ++i) node->publish("ARDOP_JOINT_STATE", joint_state(i));
  spin_for(*node, 0.1);
  EXPECT_EQ(delivered, 500);
}

TEST(Node, HeartbeatCountsWhatTheProcessPublished) {
  auto node = make_node();
  std::vector<ardop::heartbeat_t> beats;
  node->subscribe<ardop::heartbeat_t>("ARDOP_HEALTH",
                                      [&](const ardop::heartbeat_t& b) { beats.push_back(b); });
  for (int i = 0; i < 3; ++i) node->publish("ARDOP_JOINT_STATE", joint_state(i));
  ASSERT_TRUE(spin_until(*node, [&] { return beats.size() >= 2; }));  // the second after 1 s
  const ardop::heartbeat_t& beat = beats.back();
  ASSERT_EQ(beat.published.size(), beat.channel.size());
  bool found = false;
  for (int i = 0; i < beat.num_channels; ++i) {
    if (beat.channel[i] != "ARDOP_JOINT_STATE") continue;
    found = true;
    EXPECT_EQ(beat.published[i], 3);
    EXPECT_EQ(beat.received[i], 0);  // published, not subscribed
  }
  EXPECT_TRUE(found);
  EXPECT_EQ(beat.kernel_drops, 0);  // memq:// has no socket to overflow
}

TEST(Node, PublishesTheRobotDescriptionItLoaded) {
  auto node = make_node();
  std::vector<ardop::robot_description_t> seen;
  node->subscribe<ardop::robot_description_t>(
      "ARDOP_ROBOT_DESCRIPTION", [&](const ardop::robot_description_t& m) { seen.push_back(m); });
  spin_for(*node, 0.05);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].yaml_text, node->robot().yaml_text);
  EXPECT_EQ(seen[0].source_path, ARDOP_ROBOT_DESCRIPTION);
  EXPECT_EQ(ardop::parse_robot_description(seen[0].yaml_text, "bus").lengths.L2,
            node->robot().lengths.L2);
}

TEST(Node, TimersKeepTheirPeriodAndStopEndsSpin) {
  auto node = make_node();
  int ticks = 0;
  node->every(0.02, [&] {
    if (++ticks == 10) node->stop();
  });
  const auto start = Node::Clock::now();
  EXPECT_EQ(node->spin(), 0);
  const double elapsed = std::chrono::duration<double>(Node::Clock::now() - start).count();
  EXPECT_EQ(ticks, 10);
  // Ten ticks on absolute deadlines starting now: nine periods at least.
  EXPECT_GE(elapsed, 9 * 0.02 - 1e-3);
}

}  // namespace
