// Shared by the ardop-view process and browser tests (run on an isolated bus
// by their scripts): start ardop-view, publish and collect bus messages.
#pragma once

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <vector>

#include "ardop/joint_state_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/viewer/testing.hpp"

namespace viewer_test {

using ardop::viewer::testing::Child;
using ardop::viewer::testing::monotonic_s;

inline std::string temp_dir() {
  static std::string dir = [] {
    char pattern[] = "/tmp/ardop-view-test-XXXXXX";
    return std::string(mkdtemp(pattern));
  }();
  return dir;
}

// ardop-view with extra arguments, once it serves.
inline std::unique_ptr<Child> start_viewer(const std::vector<std::string>& extra = {},
                                           const std::string& name = "viewer") {
  std::vector<std::string> argv = {ARDOP_VIEW_BINARY, "--port", "8765"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  static int started = 0;  // a log of its own, so an earlier run's lines do not count
  auto child = std::make_unique<Child>(
      argv, temp_dir() + "/" + name + "-" + std::to_string(++started) + ".log");
  EXPECT_TRUE(child->wait_for_log("running", 30.0)) << child->log();
  return child;
}

// Collects every message of type Msg on a channel.
template <class Msg>
class Collector {
 public:
  Collector(lcm::LCM& lcm, const std::string& channel) : lcm_(lcm) {
    subscription_ = lcm_.subscribeFunction(
        channel,
        +[](const lcm::ReceiveBuffer* buffer, const std::string&, Collector* self) {
          Msg msg;
          if (msg.decode(buffer->data, 0, buffer->data_size) == int(buffer->data_size)) {
            self->messages.push_back(msg);
          }
        },
        this);
  }
  ~Collector() { lcm_.unsubscribe(subscription_); }
  // Handles the bus until count messages arrived or timeout_s passed.
  bool wait(size_t count, double timeout_s) {
    const double deadline = monotonic_s() + timeout_s;
    while (messages.size() < count && monotonic_s() < deadline) lcm_.handleTimeout(20);
    return messages.size() >= count;
  }
  std::vector<Msg> messages;

 private:
  lcm::LCM& lcm_;
  lcm::Subscription* subscription_ = nullptr;
};

inline void drain(lcm::LCM& lcm, double seconds) {
  const double deadline = monotonic_s() + seconds;
  while (monotonic_s() < deadline) lcm.handleTimeout(10);
}

inline ardop::joint_state_t joint_state(const ardop::RobotDescription& robot,
                                        const std::vector<double>& q, int64_t utime) {
  ardop::joint_state_t msg;
  msg.utime = utime;
  for (size_t i = 0; i < robot.joints.size(); ++i) {
    msg.name.push_back(robot.joints[i].name);
    msg.position.push_back(q[i]);
    msg.velocity.push_back(0.0);
    msg.effort.push_back(0.0);
  }
  msg.num_joints = static_cast<int32_t>(msg.name.size());
  return msg;
}

constexpr const char* kOrigin = "http://127.0.0.1:8765";

}  // namespace viewer_test
