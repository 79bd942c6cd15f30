// ardop-view: the robot, its map, its detections and its plans in a browser.
// Subscribes to the bus, keeps a ViewerState and serves its page protocol over
// ViewerServer (HTTP + WebSocket on 127.0.0.1 by default). Page commands are
// checked by ViewerState and published as ordinary bus messages. This file is
// only the wiring: one poll loop over the LCM socket and the server's sockets.
#include <poll.h>

#include <cerrno>
#include <cstring>

#include "ardop/runtime/node.hpp"
#include "ardop/viewer/server.hpp"
#include "ardop/viewer/viewer_state.hpp"

using namespace ardop;
using namespace ardop::runtime;
using ardop::viewer::PageMessage;

namespace {

constexpr double kMinPosePeriod_s = 0.01;   // at most 100 pose messages/s per set
constexpr double kThumbnailPeriod_s = 0.5;  // KINECT_RGB thumbnails at 2 Hz
constexpr double kMaxPollWait_s = 0.05;     // s, the loop's longest sleep

double monotonic_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine cli("ardop-view",
                  "Browser view of the robot, its map, detections and plans, with e-stop.");
  std::string bind_address;
  int port = 8765;
  std::string web_root = ARDOP_VIEWER_WEB_DIR;
  std::string three_dir = ARDOP_THREE_DIR;
  cli.add_option("--bind", &bind_address,
                 "address to serve on besides loopback use (e.g. 192.168.1.10); requires the "
                 "token printed at start. Default: 127.0.0.1 only");
  cli.add_option("--port", &port, "TCP port of the page (0: any free port)");
  cli.add_option("--web-root", &web_root, "folder of index.html, viewer.js, viewer.css");
  cli.add_option("--three-dir", &three_dir, "folder of three.min.js (Debian libjs-three)");
  return run_process(cli, argc, argv, [&](Node& node) {
    viewer::ViewerState state(node.robot(), node.name());
    viewer::ViewerServer server;
    viewer::ServerOptions options;
    options.port = port;
    options.web_root = web_root;
    options.three_dir = three_dir;
    if (!bind_address.empty()) {
      options.bind_address = bind_address;
      options.loopback_only = false;
      options.token = viewer::random_token();
    }
    std::string error;
    if (!server.start(options, &error)) throw StartupError(error);
    std::string host = options.bind_address;
    if (host.find(':') != std::string::npos) host = "[" + host + "]";
    if (options.token.empty()) {
      ARDOP_LOG_INFO(
          "serving http://%s:%d/ (this machine only; from another: ssh -L %d:localhost:%d "
          "<robot> and open http://localhost:%d/)",
          host.c_str(), server.port(), server.port(), server.port(), server.port());
    } else {
      ARDOP_LOG_INFO("serving http://%s:%d/?token=%s (the token is required)", host.c_str(),
                     server.port(), options.token.c_str());
    }

    const auto warn = [](const char* channel, const std::string& why) {
      ARDOP_LOG_WARN("%s dropped: %s", channel, why.c_str());
    };
    // Poses: newest wins, at most one message per kMinPosePeriod_s.
    struct PendingPoses {
      PageMessage message;
      bool pending = false;
      double sent_s = -1.0;
    };
    PendingPoses robot_poses, ghost_poses;
    const auto offer_poses = [&](PendingPoses& p, PageMessage message) {
      p.message = std::move(message);
      p.pending = true;
      const double now = monotonic_s();
      if (now - p.sent_s >= kMinPosePeriod_s) {
        server.broadcast(p.message, true);
        p.pending = false;
        p.sent_s = now;
      }
    };

    node.subscribe<robot_description_t>(
        channels::kRobotDescription, [&](const robot_description_t& msg) {
          std::vector<PageMessage> out;
          if (!state.on_description(msg, &out, &error)) {
            return warn(channels::kRobotDescription, error);
          }
          if (!out.empty()) {
            ARDOP_LOG_INFO("robot description of %s adopted", msg.process.c_str());
          }
          for (const PageMessage& m : out) server.broadcast(m, false);
        });
    node.subscribe<joint_state_t>(channels::kJointState, [&](const joint_state_t& msg) {
      PageMessage out;
      if (!state.on_joint_state(msg, monotonic_s(), &out, &error)) {
        return warn(channels::kJointState, error);
      }
      offer_poses(robot_poses, std::move(out));
    });
    node.subscribe<sim_ground_truth_t>(channels::kSimGroundTruth,
                                       [&](const sim_ground_truth_t& msg) {
                                         PageMessage out;
                                         if (!state.on_ground_truth(msg, &out, &error))
                                           return warn(channels::kSimGroundTruth, error);
                                         offer_poses(ghost_poses, std::move(out));
                                       });
    node.subscribe<octomap_t>(channels::kOctomap, [&](const octomap_t& msg) {
      PageMessage out;
      if (!state.on_octomap(msg, &out, &error)) return warn(channels::kOctomap, error);
      server.broadcast(out, false);
    });
    node.subscribe<detections_t>(channels::kDetections, [&](const detections_t& msg) {
      PageMessage out;
      if (!state.on_detections(msg, &out, &error)) return warn(channels::kDetections, error);
      server.broadcast(out, true);
    });
    double thumbnail_s = -1.0;
    node.subscribe<image_t>(channels::kKinectRgb, [&](const image_t& msg) {
      const double now = monotonic_s();
      if (now - thumbnail_s < kThumbnailPeriod_s) return;
      PageMessage out;
      if (!state.on_image(msg, &out, &error)) return warn(channels::kKinectRgb, error);
      thumbnail_s = now;
      server.broadcast(out, true);
    });
    node.subscribe<plan_response_t>(channels::kPlanResponse, [&](const plan_response_t& msg) {
      PageMessage out;
      if (!state.on_plan_response(msg, &out, &error)) return warn(channels::kPlanResponse, error);
      if (!out.data.empty()) server.broadcast(out, false);
    });
    node.subscribe<joint_trajectory_t>(channels::kTrajectory, [&](const joint_trajectory_t& msg) {
      PageMessage out;
      if (!state.on_trajectory(msg, &out, &error)) return warn(channels::kTrajectory, error);
      server.broadcast(out, false);
    });
    node.subscribe<controller_status_t>(
        channels::kControllerStatus, [&](const controller_status_t& msg) {
          PageMessage out;
          if (!state.on_controller_status(msg, monotonic_s(), &out, &error)) {
            return warn(channels::kControllerStatus, error);
          }
          server.broadcast(out, false);
        });
    node.subscribe<heartbeat_t>(
        channels::kHealth, [&](const heartbeat_t& msg) { state.on_heartbeat(msg, monotonic_s()); });

    server.on_open([&](int client) {
      ARDOP_LOG_INFO("page %d connected (%zu open)", client, server.client_count());
      for (const PageMessage& m : state.snapshot(now_utime())) server.send(client, m);
      server.send(client, state.health_message(monotonic_s()));
    });
    server.on_text([&](int client, const std::string& text) {
      const viewer::CommandOutcome outcome = state.handle_command(text, monotonic_s(), now_utime());
      if (outcome.estop) {
        node.publish(channels::kEstop, *outcome.estop);
        ARDOP_LOG_WARN("page %d: e-stop %s", client,
                       outcome.estop->engaged ? "ENGAGED" : "released");
      }
      if (outcome.arm) {
        node.publish(channels::kArm, *outcome.arm);
        ARDOP_LOG_INFO("page %d: %s request", client, outcome.arm->arm ? "arm" : "disarm");
      }
      if (outcome.plan_request) node.publish(channels::kPlanRequest, *outcome.plan_request);
      if (outcome.trajectory) {
        node.publish(channels::kTrajectory, *outcome.trajectory);
        ARDOP_LOG_INFO("page %d: trajectory %lld executed", client,
                       static_cast<long long>(outcome.trajectory->trajectory_id));
      }
      if (!outcome.accepted)
        ARDOP_LOG_INFO("page %d: command refused: %s", client, outcome.reply.c_str());
      server.send(client, {false, outcome.reply});
    });

    node.every(1.0, [&] {
      const double now = monotonic_s();
      server.broadcast(state.health_message(now), true);
      std::string rejected = "{";
      for (const auto& [channel, count] : state.rejected()) {
        if (rejected.size() > 1) rejected += ",";
        rejected += "\"" + channel + "\":" + std::to_string(count);
      }
      rejected += "}";
      server.broadcast({false, "{\"type\":\"server\",\"counters\":" + server.counters_json() +
                                   ",\"rejected\":" + rejected + "}"},
                       true);
      const viewer::ServerCounters& k = server.counters();
      char status[512];
      std::snprintf(status, sizeof status,
                    "port %d; pages %zu; voxels %zu; refused: non-local %lld, token %lld, origin "
                    "%lld, malformed %lld, oversized %lld, flood %lld, vanished %lld, slow %lld; "
                    "commands %lld",
                    server.port(), server.client_count(), state.voxel_count(),
                    static_cast<long long>(k.non_local_refused),
                    static_cast<long long>(k.bad_token), static_cast<long long>(k.bad_origin),
                    static_cast<long long>(k.malformed), static_cast<long long>(k.oversized),
                    static_cast<long long>(k.flood_dropped), static_cast<long long>(k.vanished),
                    static_cast<long long>(k.slow_closed), static_cast<long long>(k.commands));
      node.set_state(heartbeat_t::STATE_RUNNING, status);
    });
    node.every(0.5, [&] { server.broadcast(state.clock_message(now_utime()), true); });

    ARDOP_LOG_INFO("running");
    std::vector<pollfd> fds;
    while (!node.stopping()) {
      double wait_s = kMaxPollWait_s;
      const double now = monotonic_s();
      for (PendingPoses* p : {&robot_poses, &ghost_poses}) {
        if (!p->pending) continue;
        const double due = p->sent_s + kMinPosePeriod_s - now;
        if (due <= 0) {
          server.broadcast(p->message, true);
          p->pending = false;
          p->sent_s = now;
        } else {
          wait_s = std::min(wait_s, due);
        }
      }
      fds.clear();
      fds.push_back({node.lcm().getFileno(), POLLIN, 0});
      server.fill_pollfds(&fds);
      const int ready = ::poll(fds.data(), fds.size(), static_cast<int>(wait_s * 1000) + 1);
      if (ready < 0 && errno != EINTR)
        throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
      if (ready > 0) server.handle(fds, monotonic_s());
      server.tick(monotonic_s());
      // LCM messages and the node's timers (heartbeat); returns at once when
      // the LCM socket is ready, else after at most 1 ms.
      if (!node.spin_once(0.0)) break;
    }
    server.close_all();
    return 0;
  });
}
