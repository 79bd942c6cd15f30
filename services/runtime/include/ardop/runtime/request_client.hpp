// Request/response over the bus for services that answer with the request's
// id (ardop-motion's IK and planning): publish a request, keep the loop
// running, and take the response whose request_id matches. Responses to other
// clients' requests on the same channel are ignored. Timeouts are on the
// runtime clock (simulated time under --sim-time).
//
//   RequestClient<ardop::plan_request_t, ardop::plan_response_t> planner(
//       node, channels::kPlanRequest, channels::kPlanResponse);
//   if (auto answer = planner.call(request, 5.0)) { ... }
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include "ardop/runtime/node.hpp"

namespace ardop::runtime {

template <class Request, class Response>
class RequestClient {
 public:
  RequestClient(Node& node, std::string request_channel, const std::string& response_channel)
      : node_(node), request_channel_(std::move(request_channel)) {
    node_.subscribe<Response>(response_channel, [this](const Response& response) {
      if (waiting_ && response.request_id == waiting_for_) answer_ = response;
    });
  }

  // The response to request, or nothing after timeout_s of the runtime clock
  // or when the node stops. Under --sim-time that is simulated seconds,
  // counted from the first SIM_CLOCK if none came yet: a simulator that stops
  // publishing SIM_CLOCK leaves the call waiting until the node stops. While
  // waiting, the node's timers run and, in lock-step, the timeout is announced
  // as a deadline (SIM_SYNC), so simulated time stops exactly there.
  std::optional<Response> call(const Request& request, double timeout_s) {
    answer_.reset();
    waiting_ = true;
    waiting_for_ = request.request_id;
    node_.publish(request_channel_, request);
    RuntimeClock& clock = node_.clock();
    const int64_t timeout_ns = std::llround(timeout_s * 1e9);
    int64_t deadline_ns = INT64_MAX;  // set once the clock has time
    while (!answer_ && !node_.stopping()) {
      if (deadline_ns == INT64_MAX && clock.has_time()) {
        deadline_ns = clock.timer_now_ns() + timeout_ns;
      }
      if (clock.has_time() && clock.timer_now_ns() >= deadline_ns) break;
      double wait_s = 0.05;
      if (!clock.simulated()) {
        wait_s =
            std::clamp(static_cast<double>(deadline_ns - clock.timer_now_ns()) * 1e-9, 0.0, 0.05);
      }
      node_.poll_input(wait_s);
      if (answer_) break;
      node_.run_due_timers();
      node_.sync_lockstep(deadline_ns);
    }
    waiting_ = false;
    return answer_;
  }

 private:
  Node& node_;
  std::string request_channel_;
  bool waiting_ = false;
  int64_t waiting_for_ = 0;
  std::optional<Response> answer_;
};

}  // namespace ardop::runtime
