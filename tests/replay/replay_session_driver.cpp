// replay_session_driver: the client that drives the short sessions the log
// replay tests replay (tests/data/record_*_session.sh run it next to
// ardop-sim --fast, ardop-controller and ardop-vision on an isolated bus).
//   --scenario vision: arm, point the head at the table (vision.yaml's
//     table_view, or with --aim-board SCENE at the centre of the scene's
//     Tic-Tac-Toe board), wait for --frames detections after it settled;
//   --scenario controller: arm, move the head by joint target, run a
//     two-joint trajectory on the left arm, send one trajectory the
//     controller must reject (out of limits), engage the e-stop (hold, then
//     disarm), release it, arm again, disarm.
// Exit 0 when the session ran as scripted, 1 otherwise (with the reason).
#include <cstdio>

#include "ardop/experiments/session.hpp"
#include "ardop/experiments/tictactoe_play.hpp"
#include "ardop/motion/kinematics.hpp"
#include "ardop/runtime/node.hpp"
#include "ardop/scene/scene.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::runtime;
using namespace ardop::experiments;

namespace {

// A rest-to-rest out-and-back move of the named joints by delta_rad over 2 s
// (cubic Hermite points at 0, 1, 2 s; peak acceleration 6 delta / s^2).
joint_trajectory_t out_and_back(const std::vector<std::string>& names,
                                const std::vector<double>& from_rad, double delta_rad) {
  joint_trajectory_t t;
  t.num_joints = static_cast<int32_t>(names.size());
  t.joint_names = names;
  t.num_points = 3;
  t.time_from_start = {0.0, 1.0, 2.0};
  for (int p = 0; p < 3; ++p) {
    std::vector<double> position = from_rad;
    if (p == 1)
      for (double& q : position) q += delta_rad;
    t.positions.push_back(position);
    t.velocities.push_back(std::vector<double>(names.size(), 0.0));
  }
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine cli("replay_session_driver",
                  "Drives the short sessions recorded for the log replay tests.");
  std::string scenario;
  int frames = 4;
  cli.add_option("--scenario", &scenario, "vision or controller");
  cli.add_option("--frames", &frames, "vision: detections to wait for once the head settled");
  std::string board_scene;
  cli.add_option("--aim-board", &board_scene,
                 "vision: SCENE whose board centre the head looks at (default: table_view)");
  return run_process(cli, argc, argv, [&](Node& node) {
    Session session(node, nullptr);
    std::string why;
    auto failed = [&](const char* step) {
      ARDOP_LOG_ERROR("%s: %s", step, why.c_str());
      return 1;
    };
    std::vector<std::string> processes{"ardop-controller"};
    if (scenario == "vision") processes.push_back("ardop-vision");
    if (scenario != "vision" && scenario != "controller") {
      throw StartupError("--scenario: vision or controller");
    }
    if (!session.wait_for_processes(processes, 60, &why)) return failed("processes");
    // Arm once the controller reports the board link up (an arm request
    // before its step saw the link is refused and re-sent a second later: a
    // longer log for nothing).
    if (!session.wait_until(
            [&] {
              return session.controller_status() &&
                     session.controller_status()->link_state == controller_status_t::LINK_UP;
            },
            20, &why)) {
      return failed("link");
    }
    if (!session.arm(20, &why)) return failed("arm");
    if (scenario == "vision") {
      const vision::VisionConfig config =
          vision::load_vision_config(vision::default_vision_config_path(cli.config_path()));
      double pan = config.table_view.pan_rad, tilt = config.table_view.tilt_rad;
      if (!board_scene.empty()) {
        const scene::Scene scene = scene::load_scene(board_scene);
        if (!scene.board) throw StartupError(board_scene + ": no board to aim at");
        const tictactoe::HeadAim aim = tictactoe::aim_head_at(motion::HeadKinematics(node.robot()),
                                                              scene.board->to_base({0, 0}));
        pan = aim.pan_rad;
        tilt = aim.tilt_rad;
      }
      if (!session.point_head(pan, tilt, 20, &why) || !session.pause(0.3, &why)) {
        return failed("head");
      }
      const int64_t settled = session.now_utime();
      int seen = 0;
      session.on_detections([&](const detections_t& d) { seen += d.utime > settled; });
      if (!session.wait_until([&] { return seen >= frames; }, 30, &why)) return failed("frames");
      std::printf("vision session: %d frames after the head settled\n", seen);
      return 0;
    }
    if (!session.point_head(0.3, -0.4, 20, &why)) return failed("head target");
    const std::vector<std::string> joints{"left_s0", "left_s3"};
    const std::vector<double> from = session.joint_positions(joints);
    if (from.size() != joints.size()) {
      why = "no joint state";
      return failed("trajectory");
    }
    const Execution run = session.execute(out_and_back(joints, from, 0.4), 20);
    if (!run.ok()) {
      why = to_string(run.state);
      return failed("trajectory");
    }
    joint_trajectory_t bad = out_and_back(joints, from, 3.0);  // beyond left_s3's pi/2
    const Execution refused = session.execute(bad, 5);
    if (refused.state != ExecutionState::kRejected) {
      why = std::string("out-of-limits trajectory not rejected: ") + to_string(refused.state);
      return failed("rejection");
    }
    session.estop(true, "replay session: e-stop test");
    if (!session.pause(0.8, &why)) return failed("e-stop");
    session.estop(false, "replay session: released");
    if (!session.pause(0.1, &why) || !session.arm(20, &why)) return failed("re-arm");
    session.disarm();
    if (!session.pause(0.2, &why)) return failed("disarm");
    std::printf("controller session: head target, trajectory, rejection, e-stop, re-arm done\n");
    return 0;
  });
}
