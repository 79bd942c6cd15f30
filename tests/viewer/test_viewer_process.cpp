// ardop-view as a process on an isolated bus (run by test_viewer_process.sh
// inside tools/netns-run): the WebSocket protocol driven directly (state in,
// messages out), bad input of every kind refused and counted with the bus and
// other pages unaffected, non-local connections refused by default, the token
// of --bind, and a log replayed by lcm-logplayer shown with the log's time.
#include <netinet/in.h>
#include <sys/socket.h>

#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>

#include "ardop/arm_request_t.hpp"
#include "ardop/controller_status_t.hpp"
#include "ardop/detections_t.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/heartbeat_t.hpp"
#include "ardop/image_t.hpp"
#include "ardop/joint_trajectory_t.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/plan_request_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/sim_ground_truth_t.hpp"
#include "ardop/viewer/viewer_state.hpp"
#include "viewer_test_util.hpp"

using namespace ardop;
using namespace viewer_test;
using ardop::viewer::testing::http_get;
using ardop::viewer::testing::sleep_s;
using ardop::viewer::testing::WsClient;
using nlohmann::json;

namespace {

const RobotDescription& robot() {
  static const RobotDescription description = load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  return description;
}

Eigen::Vector3d position_of(const json& pose) {
  return Eigen::Vector3d(pose[0].get<double>(), pose[1].get<double>(), pose[2].get<double>());
}

Eigen::Quaterniond rotation_of(const json& pose) {
  return Eigen::Quaterniond(pose[3].get<double>(), pose[4].get<double>(), pose[5].get<double>(),
                            pose[6].get<double>());
}

// The waits below for a page message or a bus message are generous (10 s):
// they end as soon as it is there; only a hung viewer reaches them.
// Publishes msg until the page gets a message of this type for which accept()
// holds (the bus is UDP: the first copy may come before the page is attached).
template <class Msg, class Accept>
std::optional<json> publish_until(lcm::LCM& lcm, const char* channel, const Msg& msg,
                                  WsClient& client, const std::string& type, Accept accept) {
  const double deadline = monotonic_s() + 8.0;
  while (monotonic_s() < deadline) {
    lcm.publish(channel, &msg);
    const double until = monotonic_s() + 0.5;
    while (monotonic_s() < until) {
      auto message = client.receive_type(type, until - monotonic_s());
      if (message && accept(*message)) return message;
    }
  }
  return std::nullopt;
}

// The next binary message of this kind (kBinary*).
std::optional<std::string> receive_binary(WsClient& client, uint32_t kind, double timeout_s) {
  const double deadline = monotonic_s() + timeout_s;
  while (monotonic_s() < deadline) {
    const auto message = client.receive(deadline - monotonic_s());
    if (!message) return std::nullopt;
    if (message->opcode != viewer::Opcode::kBinary || message->payload.size() < 4) continue;
    uint32_t got;
    std::memcpy(&got, message->payload.data(), 4);
    if (got == kind) return message->payload;
  }
  return std::nullopt;
}

uint32_t u32_at(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

json server_counters(WsClient& client) {
  const auto message = client.receive_type("server", 10.0);
  return message ? (*message)["counters"] : json();
}

}  // namespace

TEST(ViewerProcess, PageGetsTheSceneThenPosesOfEachJointState) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  WsClient client;
  ASSERT_EQ(client.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  const auto scene = client.receive_type("scene", 10.0);
  ASSERT_TRUE(scene);
  EXPECT_EQ((*scene)["version"], 1);
  std::vector<double> q(robot().joints.size(), 0.0);
  q[robot().find_joint("left_s1")] = 0.6;
  q[robot().find_joint("left_s2")] = -0.5;
  const int64_t utime = runtime::now_utime();
  const joint_state_t state = joint_state(robot(), q, utime);
  lcm.publish(runtime::channels::kJointState, &state);
  std::optional<json> poses;
  const double deadline = monotonic_s() + 5.0;
  while (monotonic_s() < deadline) {
    poses = client.receive_type("poses", 1.0);
    if (poses && (*poses)["utime"] == utime) break;
  }
  ASSERT_TRUE(poses && (*poses)["utime"] == utime);
  motion::ArmKinematics left(robot(), ArmSide::kLeft);
  motion::JointVector qa = motion::JointVector::Zero();
  qa[1] = 0.6;
  qa[2] = -0.5;
  const auto& p = (*poses)["p"]["/robot/left/eef"];
  const Eigen::Vector3d eef(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  EXPECT_LT((eef - left.forward(qa).translation()).norm(), 1e-4);
}

TEST(ViewerProcess, PageCommandsBecomeTheCheckedBusMessages) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  Collector<estop_t> estops(lcm, runtime::channels::kEstop);
  Collector<arm_request_t> arms(lcm, runtime::channels::kArm);
  Collector<plan_request_t> plans(lcm, runtime::channels::kPlanRequest);
  WsClient client;
  ASSERT_EQ(client.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  ASSERT_TRUE(client.receive_type("scene", 10.0));
  client.send_text(R"({"type":"estop"})");
  client.send_text(R"({"type":"arm","arm":true})");
  client.send_text(R"({"type":"plan","arm":"left","position":[0.3,0.38,-0.6],"execute":true})");
  client.send_text(R"({"type":"execute","request_id":12345})");
  ASSERT_TRUE(estops.wait(1, 10.0));
  EXPECT_TRUE(estops.messages[0].engaged);
  EXPECT_EQ(estops.messages[0].source, "ardop-view");
  ASSERT_TRUE(arms.wait(1, 10.0));
  EXPECT_TRUE(arms.messages[0].arm);
  ASSERT_TRUE(plans.wait(1, 10.0));
  EXPECT_FALSE(plans.messages[0].execute);
  EXPECT_DOUBLE_EQ(plans.messages[0].position[2], -0.6);
  // Four replies; the execute of a plan never shown is refused.
  int refused = 0;
  for (int i = 0; i < 4; ++i) {
    const auto reply = client.receive_type("reply", 10.0);
    ASSERT_TRUE(reply);
    if (!(*reply)["ok"].get<bool>()) {
      ++refused;
      EXPECT_EQ((*reply)["command"], "execute");
    }
  }
  EXPECT_EQ(refused, 1);
}

TEST(ViewerProcess, ForeignOriginsHostsAndTokensAreRefusedAndCounted) {
  auto viewer = start_viewer();
  {
    WsClient evil;
    EXPECT_EQ(evil.connect("127.0.0.1", 8765, "/ws", "http://evil.example"), 403);
  }
  {
    WsClient no_origin;
    EXPECT_EQ(no_origin.connect("127.0.0.1", 8765, "/ws", ""), 403);
  }
  {
    // DNS rebinding: the attacker's name resolves to us, Host and Origin agree.
    WsClient rebinding;
    EXPECT_EQ(rebinding.connect("127.0.0.1", 8765, "/ws", "http://attacker.example:8765",
                                "attacker.example:8765"),
              403);
  }
  EXPECT_EQ(http_get("127.0.0.1", 8765, "/", {"Host: attacker.example:8765"}).status, 403);
  EXPECT_EQ(http_get("127.0.0.1", 8765, "/").status, 200);
  EXPECT_EQ(http_get("127.0.0.1", 8765, "/three.min.js").status, 200);
  EXPECT_EQ(http_get("127.0.0.1", 8765, "/../../etc/passwd").status, 404);
  EXPECT_EQ(http_get("127.0.0.1", 8765, "/three.min.js/../../../etc/passwd").status, 404);
  // ssh -L 9000:localhost:8765: the page is served as localhost:9000.
  {
    WsClient forwarded;
    EXPECT_EQ(
        forwarded.connect("127.0.0.1", 8765, "/ws", "http://localhost:9000", "localhost:9000"),
        101);
  }
  WsClient good;
  ASSERT_EQ(good.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  const json counters = server_counters(good);
  EXPECT_EQ(counters["bad_origin"], 4);
}

TEST(ViewerProcess, MalformedOversizedAndFloodedInputIsRefusedAndTheBusUnaffected) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  Collector<arm_request_t> arms(lcm, runtime::channels::kArm);
  Collector<estop_t> estops(lcm, runtime::channels::kEstop);
  {
    WsClient unmasked;
    ASSERT_EQ(unmasked.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
    unmasked.send_raw(viewer::encode_frame(viewer::Opcode::kText, R"({"type":"estop"})", false));
    while (unmasked.receive(3.0)) {
    }
    EXPECT_TRUE(unmasked.closed());
    EXPECT_EQ(unmasked.close_code(), viewer::kCloseProtocolError);
  }
  {
    WsClient big;
    ASSERT_EQ(big.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
    big.send_text(std::string(100000, ' '));
    while (big.receive(3.0)) {
    }
    EXPECT_TRUE(big.closed());
    EXPECT_EQ(big.close_code(), viewer::kCloseTooBig);
  }
  WsClient chatty;
  ASSERT_EQ(chatty.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  chatty.send_text("not json");
  chatty.send_text(R"({"type":"arm","arm":"maybe"})");
  const auto reply = chatty.receive_type("reply", 10.0);
  ASSERT_TRUE(reply);
  EXPECT_FALSE((*reply)["ok"].get<bool>());
  // A flood of arm requests: only the burst passes; the e-stop in the middle
  // of it still does.
  for (int i = 0; i < 300; ++i) {
    chatty.send_text(R"({"type":"arm","arm":false})");
    if (i == 200) chatty.send_text(R"({"type":"estop"})");
  }
  ASSERT_TRUE(estops.wait(1, 10.0));
  drain(lcm, 0.5);
  EXPECT_GT(arms.messages.size(), 10u);
  EXPECT_LT(arms.messages.size(), 100u);
  // A client that vanishes without a close frame.
  {
    WsClient gone;
    ASSERT_EQ(gone.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
    ASSERT_TRUE(gone.receive_type("scene", 10.0));
    gone.close_abruptly();
  }
  sleep_s(0.3);
  // A fresh, well-behaved page still gets joint states at the bus rate.
  WsClient good;
  ASSERT_EQ(good.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  ASSERT_TRUE(good.receive_type("scene", 10.0));
  std::vector<double> q(robot().joints.size(), 0.1);
  int seen = 0;
  for (int i = 0; i < 20; ++i) {
    const joint_state_t state = joint_state(robot(), q, 1000 + i);
    lcm.publish(runtime::channels::kJointState, &state);
    // Generous: a pose comes within milliseconds; a busy machine may take longer.
    if (good.receive_type("poses", 10.0)) ++seen;
  }
  EXPECT_GE(seen, 18);
  const json counters = server_counters(good);
  EXPECT_GE(counters["malformed"].get<int>(), 2);
  EXPECT_EQ(counters["oversized"], 1);
  EXPECT_GT(counters["flood_dropped"].get<int>(), 100);
  EXPECT_GE(counters["vanished"].get<int>(), 1);
  EXPECT_TRUE(viewer->running());
}

TEST(ViewerProcess, NonLocalConnectionsAreRefusedByDefaultAndBindNeedsTheToken) {
  // A second address in this namespace stands for the LAN interface.
  ASSERT_EQ(std::system("ip addr add 10.77.0.1/32 dev lo 2>/dev/null || ip addr show dev lo | "
                        "grep -q 10.77.0.1"),
            0);
  {
    auto viewer = start_viewer();
    EXPECT_EQ(http_get("10.77.0.1", 8765, "/").status, 0);  // not listening there
    WsClient lan;
    EXPECT_EQ(lan.connect("10.77.0.1", 8765, "/ws", "http://10.77.0.1:8765"), 0);
  }
  auto viewer = start_viewer({"--bind", "10.77.0.1"}, "viewer-bind");
  ASSERT_TRUE(viewer->wait_for_log("?token=", 10.0));
  const std::string log = viewer->log();
  const size_t at = log.find("?token=") + 7;
  const std::string token = log.substr(at, 32);
  EXPECT_EQ(http_get("10.77.0.1", 8765, "/").status, 403);
  EXPECT_EQ(http_get("10.77.0.1", 8765, "/?token=wrong").status, 403);
  EXPECT_EQ(http_get("10.77.0.1", 8765, "/?token=" + token).status, 200);
  {
    WsClient no_token;
    EXPECT_EQ(no_token.connect("10.77.0.1", 8765, "/ws", "http://10.77.0.1:8765"), 403);
  }
  WsClient lan;
  ASSERT_EQ(lan.connect("10.77.0.1", 8765, "/ws?token=" + token, "http://10.77.0.1:8765"), 101);
  EXPECT_TRUE(lan.receive_type("scene", 10.0));
  EXPECT_GE(server_counters(lan)["bad_token"].get<int>(), 3);
}

TEST(ViewerProcess, ReplayedLogIsShownWithTheLogsTime) {
  auto viewer = start_viewer();
  // A short log recorded "a day ago", written with LCM's own log writer.
  const std::string path = temp_dir() + "/replay.lcmlog";
  const int64_t log_utime = runtime::now_utime() - int64_t(86400) * 1000000;
  {
    lcm::LogFile log(path, "w");
    ASSERT_TRUE(log.good());
    std::vector<double> q(robot().joints.size(), 0.0);
    for (int i = 0; i < 30; ++i) {
      q[robot().find_joint("right_s1")] = 0.02 * i;
      const joint_state_t msg = joint_state(robot(), q, log_utime + i * 20000);
      std::vector<uint8_t> bytes(msg.getEncodedSize());
      msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
      lcm::LogEvent event;
      event.eventnum = i;
      event.timestamp = log_utime + i * 20000;
      event.channel = runtime::channels::kJointState;
      event.datalen = static_cast<int32_t>(bytes.size());
      event.data = bytes.data();
      ASSERT_EQ(log.writeEvent(&event), 0);
    }
  }
  WsClient client;
  ASSERT_EQ(client.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  ASSERT_TRUE(client.receive_type("scene", 10.0));
  // At a quarter of the recorded speed (80 ms between messages, 8 pose periods
  // of the viewer): a busy machine that delays the player or the viewer by tens
  // of ms does not coalesce the replay into a handful of bursts.
  Child player({"lcm-logplayer", "--speed=0.25", path}, temp_dir() + "/logplayer.log");
  int64_t last = 0;
  int poses = 0;
  const double deadline = monotonic_s() + 30.0;
  while (monotonic_s() < deadline && last < log_utime + 29 * 20000) {
    const auto message = client.receive_type("poses", 1.0);
    if (!message) continue;
    ++poses;
    last = (*message)["utime"].get<int64_t>();
  }
  EXPECT_EQ(last, log_utime + 29 * 20000);
  EXPECT_GE(poses, 5);  // poses are newest-wins: a burst may be coalesced
  const auto clock = client.receive_type("clock", 10.0);
  ASSERT_TRUE(clock);
  EXPECT_EQ((*clock)["bus_utime"].get<int64_t>(), log_utime + 29 * 20000);
  EXPECT_GT((*clock)["wall_utime"].get<int64_t>() - (*clock)["bus_utime"].get<int64_t>(),
            int64_t(86000) * 1000000);
}

TEST(ViewerProcess, GroundTruthGhostFrustumThumbnailDetectionsStatusAndHealthReachThePage) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  WsClient client;
  ASSERT_EQ(client.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  const auto scene = client.receive_type("scene", 10.0);
  ASSERT_TRUE(scene);
  // The frustum object carries the described camera's intrinsics and range.
  bool frustum = false;
  for (const auto& object : (*scene)["objects"]) {
    if (object["path"] != "/robot/head/frustum") continue;
    frustum = true;
    EXPECT_DOUBLE_EQ(object["fx"].get<double>(), robot().camera.fx);
    EXPECT_EQ(object["width"].get<int>(), robot().camera.width);
    EXPECT_DOUBLE_EQ(object["far"].get<double>(), robot().camera.depth_max);
  }
  EXPECT_TRUE(frustum);

  // Measured joints: the head turned and tilted; the frustum follows the camera.
  std::vector<double> q(robot().joints.size(), 0.0);
  q[robot().find_joint("head_pan")] = 0.3;
  q[robot().find_joint("head_tilt")] = -0.5;
  const joint_state_t state = joint_state(robot(), q, 4242);
  const auto poses = publish_until(lcm, runtime::channels::kJointState, state, client, "poses",
                                   [](const json& m) { return m["utime"] == 4242; });
  ASSERT_TRUE(poses);
  const Eigen::Isometry3d camera =
      motion::HeadKinematics(robot()).base_from_camera_optical(0.3, -0.5);
  const json& f = (*poses)["p"]["/robot/head/frustum"];
  EXPECT_LT((position_of(f) - camera.translation()).norm(), 1e-4);
  EXPECT_LT(rotation_of(f).angularDistance(Eigen::Quaterniond(camera.linear())), 1e-3);

  // The simulator's true joints: a ghost arm where they put it, apart from the measured one.
  sim_ground_truth_t truth{};
  truth.utime = 4243;
  truth.num_joints = 2;
  truth.joint_name = {"left_s1", "left_s3"};
  truth.joint_position = {0.8, -0.4};
  truth.num_objects = 1;
  truth.object_name = {"ball"};
  truth.object_position = {{{0.28, 0.36, -0.73}}};
  truth.object_orientation = {{{1, 0, 0, 0}}};
  const auto ghost = publish_until(lcm, runtime::channels::kSimGroundTruth, truth, client, "poses",
                                   [](const json& m) { return m["set"] == "ghost"; });
  ASSERT_TRUE(ghost);
  motion::JointVector true_left = motion::JointVector::Zero();
  true_left[1] = 0.8;
  true_left[3] = -0.4;
  const motion::ArmKinematics left(robot(), ArmSide::kLeft);
  const auto capsules = motion::arm_capsules(left, motion::robot_body(robot()), true_left);
  const Eigen::Vector3d true_forearm = 0.5 * (capsules[2].a + capsules[2].b);
  EXPECT_LT((position_of((*ghost)["p"]["/ghost/left/forearm"]) - true_forearm).norm(), 1e-4);
  EXPECT_GT((position_of((*poses)["p"]["/robot/left/forearm"]) - true_forearm).norm(), 0.02);
  ASSERT_EQ((*ghost)["objects"].size(), 1u);
  EXPECT_EQ((*ghost)["objects"][0]["name"], "ball");
  EXPECT_DOUBLE_EQ((*ghost)["objects"][0]["position"][1].get<double>(), 0.36);
  // A ground truth with a NaN joint is dropped and counted; the ghost stays.
  truth.joint_position = {std::nan(""), 0.0};
  lcm.publish(runtime::channels::kSimGroundTruth, &truth);

  // A raw 640 x 480 colour image becomes a 160 x 120 thumbnail of the same colours.
  image_t image{};
  image.frame = "kinect_optical";
  image.width = 640;
  image.height = 480;
  image.row_stride = 640 * 3;
  image.pixel_format = image_t::FORMAT_RGB8;
  image.compression = image_t::COMPRESSION_NONE;
  image.data.resize(640 * 480 * 3);
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      uint8_t* px = &image.data[(y * 640 + x) * 3];
      px[0] = x < 320 ? 200 : 10;  // left half red, right half blue
      px[2] = x < 320 ? 10 : 220;
    }
  }
  image.size = static_cast<int32_t>(image.data.size());
  std::optional<std::string> thumbnail;
  for (int attempt = 0; attempt < 10 && !thumbnail; ++attempt) {
    lcm.publish(runtime::channels::kKinectRgb, &image);
    thumbnail = receive_binary(client, viewer::kBinaryThumbnail, 0.8);
  }
  ASSERT_TRUE(thumbnail);
  EXPECT_EQ(u32_at(*thumbnail, 4), viewer::kThumbnailRgb);
  ASSERT_EQ(u32_at(*thumbnail, 8), 160u);
  ASSERT_EQ(u32_at(*thumbnail, 12), 120u);
  ASSERT_EQ(thumbnail->size(), 16u + 160 * 120 * 3);
  EXPECT_EQ(uint8_t((*thumbnail)[16 + (60 * 160 + 10) * 3]), 200);       // red at the left
  EXPECT_EQ(uint8_t((*thumbnail)[16 + (60 * 160 + 150) * 3 + 2]), 220);  // blue at the right

  // Detections with their covariance: the page's ellipsoid axes are the sigmas.
  detections_t detections{};
  detections.utime = 4244;
  detections.frame = "base";
  detections.num_detections = 1;
  detections.class_name = {"ball"};
  detections.confidence = {0.9f};
  detections.bbox = {{{1, 2, 3, 4}}};
  detections.position = {{{0.28, 0.36, -0.73}}};
  detections.covariance = {{{9e-4, 0, 0, 0, 1e-4, 0, 0, 0, 4e-4}}};
  detections.size = {{{0.06, 0.06, 0.06}}};
  detections.cell = {-1};
  const auto found = publish_until(lcm, runtime::channels::kDetections, detections, client,
                                   "detections", [](const json& m) { return m["utime"] == 4244; });
  ASSERT_TRUE(found);
  ASSERT_EQ((*found)["items"].size(), 1u);
  const json& item = (*found)["items"][0];
  EXPECT_EQ(item["label"], "ball");
  std::vector<double> sigma = item["sigma"].get<std::vector<double>>();
  std::sort(sigma.begin(), sigma.end());
  EXPECT_NEAR(sigma[0], 0.01, 1e-9);
  EXPECT_NEAR(sigma[1], 0.02, 1e-9);
  EXPECT_NEAR(sigma[2], 0.03, 1e-9);

  // The controller's mode, faults and jitter.
  controller_status_t status{};
  status.utime = 4245;
  status.mode = controller_status_t::MODE_FAULT;
  status.faults = controller_status_t::FAULT_SERIAL_LINK | controller_status_t::FAULT_OVERRUN;
  status.fault_text = "no reply from the board";
  status.period_target_s = 0.01;
  status.period_mean_s = 0.01;
  status.period_max_s = 0.0121;
  status.period_jitter_p99_us = 850.0;
  status.period_jitter_max_us = 2100.0;
  const auto controller =
      publish_until(lcm, runtime::channels::kControllerStatus, status, client, "controller",
                    [](const json& m) { return m["utime"] == 4245; });
  ASSERT_TRUE(controller);
  EXPECT_EQ((*controller)["mode_name"], "fault");
  EXPECT_EQ((*controller)["faults"], json::array({"serial link", "overrun"}));
  EXPECT_DOUBLE_EQ((*controller)["jitter_p99_us"].get<double>(), 850.0);

  // Another process's heartbeat: its row in the health table, with its errors.
  heartbeat_t beat{};
  beat.process = "ardop-test-process";
  beat.hostname = "robot";
  beat.pid = 77;
  beat.state = heartbeat_t::STATE_DEGRADED;
  beat.status_text = "testing";
  beat.num_channels = 1;
  beat.channel = {"ARDOP_JOINT_STATE"};
  beat.received = {10};
  beat.decode_errors = {3};
  beat.dropped = {1};
  beat.published = {0};
  const auto health =
      publish_until(lcm, runtime::channels::kHealth, beat, client, "health", [](const json& m) {
        for (const auto& p : m["processes"]) {
          if (p["process"] == "ardop-test-process") return true;
        }
        return false;
      });
  ASSERT_TRUE(health);
  for (const auto& p : (*health)["processes"]) {
    if (p["process"] != "ardop-test-process") continue;
    EXPECT_EQ(p["state"].get<int>(), int(heartbeat_t::STATE_DEGRADED));
    EXPECT_EQ(p["decode_errors"], 3);
    EXPECT_EQ(p["dropped"], 1);
  }
  // The NaN ground truth was refused and counted.
  const auto server = client.receive_type("server", 10.0);
  ASSERT_TRUE(server);
  EXPECT_GE((*server)["rejected"].value("SIM_GROUND_TRUTH", 0), 1);
}

TEST(ViewerProcess, PlanFromThePageIsShownAndExecutedOnlyOnceWhenArmed) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  Collector<plan_request_t> requests(lcm, runtime::channels::kPlanRequest);
  Collector<joint_trajectory_t> trajectories(lcm, runtime::channels::kTrajectory);
  WsClient client;
  ASSERT_EQ(client.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  ASSERT_TRUE(client.receive_type("scene", 10.0));
  client.send_text(R"({"type":"plan","arm":"left","position":[0.3,0.36,-0.65]})");
  ASSERT_TRUE(requests.wait(1, 10.0));
  const plan_request_t request = requests.messages[0];
  EXPECT_FALSE(request.execute);
  EXPECT_EQ(int(request.arm), int(plan_request_t::ARM_LEFT));

  // The planner's answer (as ardop-motion sends it): a left-arm trajectory from zero.
  plan_response_t response{};
  response.utime = runtime::now_utime();
  response.request_id = request.request_id;
  response.error_code = plan_response_t::OK;
  joint_trajectory_t& t = response.trajectory;
  t.trajectory_id = 9001;
  for (int i = 0; i < 6; ++i) t.joint_names.push_back("left_s" + std::to_string(i));
  t.num_joints = 6;
  t.num_points = 2;
  t.time_from_start = {0.0, 1.5};
  t.positions = {std::vector<double>(6, 0.0), {0.2, 0.9, -0.5, 0.0, 0.3, 0.0}};
  t.velocities = {std::vector<double>(6, 0.0), std::vector<double>(6, 0.0)};
  const auto plan = publish_until(lcm, runtime::channels::kPlanResponse, response, client, "plan",
                                  [](const json& m) { return m["trajectory_id"] == 9001; });
  ASSERT_TRUE(plan);
  EXPECT_TRUE((*plan)["executable"].get<bool>());
  EXPECT_FALSE((*plan)["executed"].get<bool>());
  ASSERT_EQ((*plan)["path"]["left"].size(), 120u);
  EXPECT_EQ((*plan)["samples"].size(), 60u);
  const std::string execute =
      R"({"type":"execute","request_id":)" + std::to_string(request.request_id) + "}";

  // Not armed: refused, nothing on the bus.
  client.send_text(execute);
  auto reply = client.receive_type("reply", 10.0);
  ASSERT_TRUE(reply);
  EXPECT_FALSE((*reply)["ok"].get<bool>());
  drain(lcm, 0.3);
  EXPECT_TRUE(trajectories.messages.empty());

  // Armed and holding at the plan's start: sent once, then refused.
  controller_status_t status{};
  status.mode = controller_status_t::MODE_HOLDING;
  status.armed = true;
  status.period_target_s = status.period_mean_s = status.period_max_s = 0.01;
  lcm.publish(runtime::channels::kControllerStatus, &status);
  ASSERT_TRUE(client.receive_type("controller", 10.0));
  const joint_state_t state =
      joint_state(robot(), std::vector<double>(robot().joints.size(), 0.0), 5);
  lcm.publish(runtime::channels::kJointState, &state);
  ASSERT_TRUE(client.receive_type("poses", 10.0));
  client.send_text(execute);
  reply = client.receive_type("reply", 10.0);
  ASSERT_TRUE(reply);
  EXPECT_TRUE((*reply)["ok"].get<bool>()) << reply->dump();
  ASSERT_TRUE(trajectories.wait(1, 10.0));
  EXPECT_EQ(trajectories.messages[0].trajectory_id, 9001);
  EXPECT_EQ(trajectories.messages[0].positions, t.positions);
  client.send_text(execute);
  reply = client.receive_type("reply", 10.0);
  ASSERT_TRUE(reply);
  EXPECT_FALSE((*reply)["ok"].get<bool>());
  drain(lcm, 0.3);
  EXPECT_EQ(trajectories.messages.size(), 1u);
}
