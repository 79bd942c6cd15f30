// replay_motion LOG: the log-replay regression check of the motion service.
// It reads a recorded session with LCM's own log reader, checks that the log
// is self-describing (it carries the robot description) and complete (every
// IK and plan request was answered exactly once), then sends each recorded
// request again to the ardop-motion running on the bus and compares the new
// answer with the recorded one: same error code, same number of solutions or
// points, every point's time and joint positions within 1e-9 (s, rad): the
// planner is seeded, so a fresh service plans the same. Exit 0 only if all agree.
#include <cmath>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <optional>
#include <string>

#include "ardop/ik_request_t.hpp"
#include "ardop/ik_response_t.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/robot_description_t.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/runtime/request_client.hpp"

namespace {

using ardop::runtime::Node;
namespace channels = ardop::runtime::channels;
constexpr double kJointTolerance_rad = 1e-9;
constexpr double kTimeTolerance_s = 1e-9;

template <class Msg>
bool decode(const lcm::LogEvent& event, Msg* msg) {
  return msg->decode(event.data, 0, event.datalen) == event.datalen;
}

struct Recorded {
  std::map<int64_t, ardop::ik_request_t> ik_requests;
  std::map<int64_t, ardop::ik_response_t> ik_responses;
  std::map<int64_t, ardop::plan_request_t> plan_requests;
  std::map<int64_t, ardop::plan_response_t> plan_responses;
  int descriptions = 0;
  int duplicate_responses = 0;
  int malformed = 0;
};

Recorded read_log(const std::string& path, const ardop::RobotDescription& robot) {
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error(path + ": cannot open the log");
  Recorded r;
  for (const lcm::LogEvent* event = log.readNextEvent(); event != nullptr;
       event = log.readNextEvent()) {
    bool ok = true;
    if (event->channel == channels::kRobotDescription) {
      ardop::robot_description_t msg;
      ok = decode(*event, &msg);
      // The description travels with the log and parses to the robot we run.
      if (ok &&
          ardop::parse_robot_description(msg.yaml_text, path).lengths.L1 == robot.lengths.L1) {
        ++r.descriptions;
      }
    } else if (event->channel == channels::kIkRequest) {
      ardop::ik_request_t msg;
      if ((ok = decode(*event, &msg))) r.ik_requests[msg.request_id] = msg;
    } else if (event->channel == channels::kIkResponse) {
      ardop::ik_response_t msg;
      if ((ok = decode(*event, &msg))) {
        r.duplicate_responses += r.ik_responses.count(msg.request_id);
        r.ik_responses[msg.request_id] = msg;
      }
    } else if (event->channel == channels::kPlanRequest) {
      ardop::plan_request_t msg;
      if ((ok = decode(*event, &msg))) r.plan_requests[msg.request_id] = msg;
    } else if (event->channel == channels::kPlanResponse) {
      ardop::plan_response_t msg;
      if ((ok = decode(*event, &msg))) {
        r.duplicate_responses += r.plan_responses.count(msg.request_id);
        r.plan_responses[msg.request_id] = msg;
      }
    }
    if (!ok) ++r.malformed;
  }
  return r;
}

// Same code, and (the planner being seeded, see PlannerParams::random_seed)
// the same trajectory: point count, times and positions within tolerance.
bool same_plan(const ardop::plan_response_t& a, const ardop::plan_response_t& b, std::string* why) {
  if (a.error_code != b.error_code) {
    *why = "error code " + std::to_string(a.error_code) + " became " + std::to_string(b.error_code);
    return false;
  }
  const auto& ta = a.trajectory;
  const auto& tb = b.trajectory;
  if (ta.num_joints != tb.num_joints || ta.num_points != tb.num_points) {
    *why = "trajectory of " + std::to_string(ta.num_points) + " points x " +
           std::to_string(ta.num_joints) + " joints became " + std::to_string(tb.num_points) +
           " x " + std::to_string(tb.num_joints);
    return false;
  }
  for (int k = 0; k < ta.num_points; ++k) {
    if (std::fabs(ta.time_from_start[k] - tb.time_from_start[k]) > kTimeTolerance_s) {
      *why = "time_from_start[" + std::to_string(k) + "] " + std::to_string(ta.time_from_start[k]) +
             " became " + std::to_string(tb.time_from_start[k]);
      return false;
    }
    for (int j = 0; j < ta.num_joints; ++j) {
      if (std::fabs(ta.positions[k][j] - tb.positions[k][j]) > kJointTolerance_rad) {
        *why = "positions[" + std::to_string(k) + "] of " + ta.joint_names[j] + " " +
               std::to_string(ta.positions[k][j]) + " became " + std::to_string(tb.positions[k][j]);
        return false;
      }
    }
  }
  return true;
}

bool same_ik(const ardop::ik_response_t& a, const ardop::ik_response_t& b, std::string* why) {
  if (a.error_code != b.error_code || a.num_solutions != b.num_solutions) {
    *why = "error code or solution count changed";
    return false;
  }
  for (int i = 0; i < a.num_solutions; ++i) {
    for (int j = 0; j < 6; ++j) {
      if (std::fabs(a.solutions[i][j] - b.solutions[i][j]) > kJointTolerance_rad) {
        *why = "solution " + std::to_string(i) + " changed";
        return false;
      }
    }
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli("replay_motion",
                                  "Re-asks ardop-motion every request of a log; compares answers.");
  double timeout_s = 5.0;
  cli.add_option("--timeout", &timeout_s, "s to wait for each answer");
  cli.set_positional_usage("LOG", 1, 1);
  return ardop::runtime::run_process(cli, argc, argv, [&](Node& node) {
    const std::string path = cli.positional()[0];
    const Recorded recorded = read_log(path, node.robot());
    std::printf("%s: %zu IK and %zu plan requests, %zu and %zu answers, %d descriptions\n",
                path.c_str(), recorded.ik_requests.size(), recorded.plan_requests.size(),
                recorded.ik_responses.size(), recorded.plan_responses.size(),
                recorded.descriptions);
    int failures = 0;
    auto fail = [&](const std::string& what) {
      std::printf("FAIL: %s\n", what.c_str());
      ++failures;
    };
    if (recorded.descriptions == 0) fail("the log carries no robot description");
    if (recorded.malformed > 0) fail(std::to_string(recorded.malformed) + " malformed messages");
    if (recorded.duplicate_responses > 0) fail("requests answered more than once");
    if (recorded.plan_requests.empty() && recorded.ik_requests.empty()) fail("no requests");

    ardop::runtime::RequestClient<ardop::plan_request_t, ardop::plan_response_t> planner(
        node, channels::kPlanRequest, channels::kPlanResponse);
    ardop::runtime::RequestClient<ardop::ik_request_t, ardop::ik_response_t> solver(
        node, channels::kIkRequest, channels::kIkResponse);
    int compared = 0;
    for (const auto& [id, request] : recorded.plan_requests) {
      const auto old_answer = recorded.plan_responses.find(id);
      if (old_answer == recorded.plan_responses.end()) {
        fail("plan request " + std::to_string(id) + " was never answered");
        continue;
      }
      ardop::plan_request_t again = request;
      again.execute = false;  // a replay must never move anything
      const auto answer = planner.call(again, timeout_s);
      std::string why;
      if (!answer) {
        fail("plan request " + std::to_string(id) + ": no answer now");
      } else if (!same_plan(old_answer->second, *answer, &why)) {
        fail("plan request " + std::to_string(id) + ": " + why);
      }
      ++compared;
    }
    for (const auto& [id, request] : recorded.ik_requests) {
      const auto old_answer = recorded.ik_responses.find(id);
      if (old_answer == recorded.ik_responses.end()) {
        fail("IK request " + std::to_string(id) + " was never answered");
        continue;
      }
      const auto answer = solver.call(request, timeout_s);
      std::string why;
      if (!answer) {
        fail("IK request " + std::to_string(id) + ": no answer now");
      } else if (!same_ik(old_answer->second, *answer, &why)) {
        fail("IK request " + std::to_string(id) + ": " + why);
      }
      ++compared;
    }
    std::printf("%d answers compared, %d failed\n", compared, failures);
    return failures == 0 ? 0 : 1;
  });
}
