// The process runtime every ARDOP process is built on. A Node owns the LCM
// instance, the loaded robot description and the event loop; it gives:
//  - checked subscriptions: every decode must consume the whole buffer and
//    match the type's fingerprint; a malformed message is counted, logged at
//    most once per second per channel, dropped, and never fatal;
//  - newest-wins mailboxes for control inputs, counting what they overwrite;
//  - a 1 Hz heartbeat on ARDOP_HEALTH with per-channel received, decode-error
//    and dropped counts, and the robot description on ARDOP_ROBOT_DESCRIPTION
//    every 5 s, so every log carries the configuration it was made with;
//  - timers with absolute deadlines on the runtime clock (clock.hpp: wall, or
//    SIM_CLOCK with --sim-time), and a loop that sleeps in poll() on the LCM
//    file descriptor until the next message or deadline (no busy-spinning);
//  - the lock-step participant side of simulated time: once every timer due
//    at the SIM_CLOCK time has run, one SIM_SYNC (sync_lockstep());
//  - clean shutdown on SIGINT/SIGTERM.
// A fixed-rate control loop uses ControlLoop (control_loop.hpp) instead of spin().
//
//   int main(int argc, char** argv) {
//     CommandLine cli("ardop-foo", "What it does.");
//     return run_process(cli, argc, argv, [](Node& node) {
//       node.subscribe<ardop::joint_state_t>("ARDOP_JOINT_STATE", [&](const auto& msg) {...});
//       node.every(0.1, [&] { ... });
//       return node.spin();
//     });
//   }
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/heartbeat_t.hpp"
#include "ardop/runtime/clock.hpp"
#include "ardop/runtime/command_line.hpp"
#include "ardop/runtime/log.hpp"

namespace ardop::runtime {

// The channel names of the message catalogue (docs/architecture.md).
namespace channels {
inline constexpr const char* kJointState = "ARDOP_JOINT_STATE";
inline constexpr const char* kTrajectory = "ARDOP_TRAJECTORY";
inline constexpr const char* kJointTarget = "ARDOP_JOINT_TARGET";
inline constexpr const char* kControllerStatus = "ARDOP_CONTROLLER_STATUS";
inline constexpr const char* kEstop = "ARDOP_ESTOP";
inline constexpr const char* kArm = "ARDOP_ARM";
inline constexpr const char* kIkRequest = "ARDOP_IK_REQUEST";
inline constexpr const char* kIkResponse = "ARDOP_IK_RESPONSE";
inline constexpr const char* kPlanRequest = "ARDOP_PLAN_REQUEST";
inline constexpr const char* kPlanResponse = "ARDOP_PLAN_RESPONSE";
inline constexpr const char* kKinectDepth = "KINECT_DEPTH";
inline constexpr const char* kKinectRgb = "KINECT_RGB";
inline constexpr const char* kKinectInfo = "KINECT_INFO";
inline constexpr const char* kOctomap = "ARDOP_OCTOMAP";
inline constexpr const char* kDetections = "ARDOP_DETECTIONS";
inline constexpr const char* kHealth = "ARDOP_HEALTH";
inline constexpr const char* kRobotDescription = "ARDOP_ROBOT_DESCRIPTION";
inline constexpr const char* kSimGroundTruth = "SIM_GROUND_TRUTH";
inline constexpr const char* kSimClock = "SIM_CLOCK";
inline constexpr const char* kSimSync = "SIM_SYNC";
inline constexpr const char* kSimCommand = "SIM_COMMAND";
}  // namespace channels

// A fatal start-up problem, reported as one line by run_process.
class StartupError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Newest wins: a control input that is not consumed before the next one
// arrives is replaced, and the replacement is counted as dropped.
// Single-threaded: LCM handlers run inside Node::spin().
template <class T>
class Mailbox {
 public:
  void put(const T& value) {
    if (full_) ++overwritten_;
    value_ = value;
    full_ = true;
  }
  // Moves the newest value out; false if nothing arrived since the last take.
  bool take(T* out) {
    if (!full_) return false;
    *out = std::move(value_);
    full_ = false;
    return true;
  }
  bool empty() const { return !full_; }
  int64_t overwritten() const { return overwritten_; }

 private:
  T value_{};
  bool full_ = false;
  int64_t overwritten_ = 0;
};

struct ChannelCounters {
  int64_t received = 0;
  int64_t decode_errors = 0;
  int64_t published = 0;             // messages this process sent on the channel
  std::function<int64_t()> dropped;  // from the channel's mailbox, if any
};

class Node {
 public:
  using Clock = std::chrono::steady_clock;

  // Loads the robot description (--config) and starts LCM (--lcm-url); throws
  // StartupError or DescriptionError with a one-line explanation and fix.
  Node(const CommandLine& cli);
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  const std::string& name() const { return name_; }
  const RobotDescription& robot() const { return robot_; }
  lcm::LCM& lcm() { return *lcm_; }

  // Calls handler(msg) for every well-formed message of type Msg on channel.
  template <class Msg>
  void subscribe(const std::string& channel, std::function<void(const Msg&)> handler);
  // Puts every well-formed message into box (newest wins); box must outlive the node.
  template <class Msg>
  void subscribe(const std::string& channel, Mailbox<Msg>* box);
  // Raw bytes of every message on the channels matching the regular expression;
  // the handler returns false for a message it could not decode, which is then
  // counted and logged like any other decode error.
  using RawHandler = std::function<bool(const lcm::ReceiveBuffer&, const std::string& channel)>;
  void subscribe_raw(const std::string& channel_regex, RawHandler handler);

  template <class Msg>
  void publish(const std::string& channel, const Msg& msg) {
    lcm_->publish(channel, &msg);
    count_published(channel);
  }

  // Calls fn every period_s seconds of the runtime clock on absolute deadlines
  // (missed ones are skipped, not bunched). Under --sim-time the first call is
  // at the first SIM_CLOCK.
  void every(double period_s, std::function<void()> fn);

  RuntimeClock& clock() { return runtime_clock(); }

  // Building blocks of spin_once() for loops of their own (ControlLoop):
  // waits at most timeout_s (0: does not block) for bus input or a signal and
  // handles every message that is ready (bounded per call).
  void poll_input(double timeout_s);
  // The descriptor a SIGINT/SIGTERM makes readable (for loops that poll
  // descriptors of their own; poll_input() drains it).
  int wake_fd() const;
  // Runs every timer whose deadline has come on the runtime clock.
  void run_due_timers();
  // The earliest timer deadline, runtime-clock timer ns (INT64_MAX if none).
  int64_t next_timer_deadline_ns() const;
  // Lock-step participant: under --sim-time, when the latest SIM_CLOCK asked
  // for lock-step and no SIM_SYNC answered it yet, publishes SIM_SYNC with
  // done_utime = the clock's time and next_deadline_utime = the earlier of the
  // timers' next deadline and other_deadline_ns. Call it only once everything
  // due at that time is done. Returns true if it published.
  bool sync_lockstep(int64_t other_deadline_ns = INT64_MAX);
  int64_t sim_syncs_sent() const { return sim_syncs_sent_; }

  // What the heartbeat reports (heartbeat_t::STATE_*), with one line of status;
  // a change is logged unless log_change is false (a status of live figures,
  // refreshed every second, would fill the log).
  void set_state(int8_t state, const std::string& status_text, bool log_change = true);

  // Runs the loop until stop() or SIGINT/SIGTERM; returns the exit code (0).
  int spin();
  // Handles what is ready and due now, waiting at most timeout_s; false once stopping.
  bool spin_once(double timeout_s);
  void stop() { stop_requested_ = true; }
  // True once stop() was called or SIGINT/SIGTERM arrived.
  bool stopping() const;
  // The last heartbeat (state STOPPING) and log line; run_process calls it after body.
  void shut_down();

  double uptime_s() const;
  const std::map<std::string, ChannelCounters, std::less<>>& counters() const { return counters_; }
  // UDP datagrams the kernel dropped on this process's sockets since start
  // (receive buffer full): the loss LCM itself cannot see.
  int64_t kernel_drops() const;

 private:
  struct Timer {
    int64_t period_ns;
    int64_t deadline_ns;  // runtime-clock timer ns; kUnset until the clock has time
    std::function<void()> fn;
  };
  struct Subscriber {
    Node* node;
    std::string channel;
    RawHandler decode_and_handle;  // false: malformed
    Clock::time_point last_error_log{};
    int64_t errors_since_log = 0;  // decode errors not yet reported in a log line
    uint32_t last_error_bytes = 0;
  };
  static void on_message(const lcm::ReceiveBuffer* buffer, const std::string& channel,
                         Subscriber* subscriber);

  void count_published(const std::string& channel);
  void report_decode_errors();
  void publish_heartbeat();
  void publish_description();

  std::string name_;
  RobotDescription robot_;
  std::unique_ptr<lcm::LCM> lcm_;
  Clock::time_point start_;
  std::vector<Timer> timers_;
  std::vector<std::unique_ptr<Subscriber>> subscribers_;
  std::map<std::string, ChannelCounters, std::less<>> counters_;
  int8_t state_ = heartbeat_t::STATE_STARTING;
  std::string status_text_;
  std::atomic<bool> stop_requested_{false};  // set from any thread (a control loop's tick)
  int64_t last_synced_utime_ = -1;
  int64_t sim_syncs_sent_ = 0;
};

// Parses the command line, builds the Node and runs body(node). Start-up
// errors (bad option, bad description, no LCM) become one line on stderr and
// exit code 2 (usage) or 1; an exception escaping body is logged, exit code 1.
int run_process(CommandLine& cli, int argc, char** argv, const std::function<int(Node&)>& body);

template <class Msg>
void Node::subscribe(const std::string& channel, std::function<void(const Msg&)> handler) {
  subscribe_raw(channel, [handler](const lcm::ReceiveBuffer& buffer, const std::string&) {
    Msg msg;
    if (msg.decode(buffer.data, 0, buffer.data_size) != static_cast<int>(buffer.data_size)) {
      return false;
    }
    handler(msg);
    return true;
  });
}

template <class Msg>
void Node::subscribe(const std::string& channel, Mailbox<Msg>* box) {
  subscribe<Msg>(channel, [box](const Msg& msg) { box->put(msg); });
  counters_[channel].dropped = [box] { return box->overwritten(); };
}

}  // namespace ardop::runtime
