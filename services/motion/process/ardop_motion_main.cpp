// ardop-motion: the motion service. Answers ARDOP_IK_REQUEST on
// ARDOP_IK_RESPONSE and ARDOP_PLAN_REQUEST on ARDOP_PLAN_RESPONSE (and, for an
// executed plan, sends the trajectory to the controller on ARDOP_TRAJECTORY);
// keeps the newest ARDOP_JOINT_STATE (seeds, start states) and ARDOP_OCTOMAP
// (obstacles). All the work is in MotionService; this file is the LCM wiring.
#include <chrono>

#include "ardop/motion/motion_service.hpp"
#include "ardop/runtime/node.hpp"

using namespace ardop;
using namespace ardop::runtime;

int main(int argc, char** argv) {
  CommandLine cli("ardop-motion", "Kinematics, IK and collision-aware planning service.");
  double time_budget_s = motion::PlannerParams{}.default_time_budget_s;
  double margin_m = motion::PlannerParams{}.margin_m;
  // A zero or negative budget, or a negative margin, would switch planning or
  // collision clearance off: refused at start (exit 2), never silently used.
  cli.add_option("--time-budget", &time_budget_s, "s, planning time when a request gives 0",
                 NumberRange::positive());
  cli.add_option("--margin", &margin_m, "m, clearance kept from the body and the OctoMap",
                 NumberRange::non_negative());
  return run_process(cli, argc, argv, [&](Node& node) {
    const RobotDescription& robot = node.robot();
    const motion::RobotBody body = motion::robot_body(robot);
    motion::MotionServiceParams params;
    params.planner.default_time_budget_s = time_budget_s;
    params.planner.margin_m = margin_m;
    motion::MotionService service(robot, body, params);

    Mailbox<octomap_t> octomaps;
    int logged_inputs = -1;  // which inputs the last logged status had (bit 0 joints, 1 map)
    auto update_status = [&] {
      std::string status = "ready; joint state: ";
      status += service.has_joint_state() ? "yes" : "not yet";
      status += "; octomap: ";
      status +=
          service.has_octomap() ? std::to_string(service.octomap_voxels()) + " voxels" : "none yet";
      // Logged when an input first arrives, not at every map's new voxel count.
      const int inputs = (service.has_joint_state() ? 1 : 0) | (service.has_octomap() ? 2 : 0);
      node.set_state(heartbeat_t::STATE_RUNNING, status, inputs != logged_inputs);
      logged_inputs = inputs;
    };
    auto take_octomap = [&] {
      octomap_t map;
      if (!octomaps.take(&map)) return;
      std::string error;
      bool taken = false;
      try {
        taken = service.on_octomap(map, error);
      } catch (const std::exception& e) {  // never die on input
        error = e.what();
      }
      if (!taken) ARDOP_LOG_WARN("ARDOP_OCTOMAP dropped: %s", error.c_str());
      update_status();
    };

    node.subscribe<joint_state_t>(channels::kJointState,
                                  [&](const joint_state_t& msg) { service.on_joint_state(msg); });
    node.subscribe<octomap_t>(channels::kOctomap, &octomaps);
    node.subscribe<ik_request_t>(channels::kIkRequest, [&](const ik_request_t& request) {
      ik_response_t response;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        response = service.answer_ik(request, node.clock().now_utime());
        response.solve_time_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      } catch (const std::exception& e) {  // never die on input
        response = ik_response_t{};
        response.request_id = request.request_id;
        response.error_code = ik_response_t::INTERNAL;
        response.error_message = e.what();
      }
      node.publish(channels::kIkResponse, response);
    });
    node.subscribe<plan_request_t>(channels::kPlanRequest, [&](const plan_request_t& request) {
      take_octomap();  // a map that came just before the request applies to it
      bool execute = false;
      plan_response_t response;
      const size_t stop_and_go_before = service.stop_and_go_count();
      try {
        response = service.answer_plan(request, node.clock().now_utime(), execute);
      } catch (const std::exception& e) {  // never die on input
        response = plan_response_t{};
        response.request_id = request.request_id;
        response.error_code = plan_response_t::INTERNAL;
        response.error_message = e.what();
        execute = false;
      }
      if (execute) node.publish(channels::kTrajectory, response.trajectory);
      node.publish(channels::kPlanResponse, response);
      if (response.error_code != plan_response_t::OK) {
        ARDOP_LOG_INFO("plan %lld refused (%d): %s", static_cast<long long>(request.request_id),
                       response.error_code, response.error_message.c_str());
      } else if (service.stop_and_go_count() != stop_and_go_before) {
        ARDOP_LOG_WARN(
            "plan %lld: no spline verified collision-free; timed stopping at every "
            "waypoint (%.2f s; %zu such plans so far)",
            static_cast<long long>(request.request_id), response.duration_s,
            service.stop_and_go_count());
      }
    });
    node.every(0.05, take_octomap);
    update_status();
    return node.spin();
  });
}
