// Request/response over the bus for services that answer with the request's
// id (ardop-motion's IK and planning): publish a request, keep the loop
// running, and take the response whose request_id matches. Responses to other
// clients' requests on the same channel are ignored.
//
//   RequestClient<ardop::plan_request_t, ardop::plan_response_t> planner(
//       node, channels::kPlanRequest, channels::kPlanResponse);
//   if (auto answer = planner.call(request, 5.0)) { ... }
#pragma once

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

  // The response to request, or nothing after timeout_s or when the node stops.
  std::optional<Response> call(const Request& request, double timeout_s) {
    answer_.reset();
    waiting_ = true;
    waiting_for_ = request.request_id;
    node_.publish(request_channel_, request);
    const auto deadline = Node::Clock::now() + std::chrono::duration_cast<Node::Clock::duration>(
                                                   std::chrono::duration<double>(timeout_s));
    while (!answer_ && Node::Clock::now() < deadline && node_.spin_once(0.05)) {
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
