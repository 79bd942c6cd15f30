// ardop-view as a process on an isolated bus (run by test_viewer_process.sh
// inside tools/netns-run): the WebSocket protocol driven directly (state in,
// messages out), bad input of every kind refused and counted with the bus and
// other pages unaffected, non-local connections refused by default, the token
// of --bind, and a log replayed by lcm-logplayer shown with the log's time.
#include <netinet/in.h>
#include <sys/socket.h>

#include <cstdlib>
#include <nlohmann/json.hpp>

#include "ardop/arm_request_t.hpp"
#include "ardop/estop_t.hpp"
#include "ardop/motion/collision.hpp"
#include "ardop/plan_request_t.hpp"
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

json server_counters(WsClient& client) {
  const auto message = client.receive_type("server", 3.0);
  return message ? (*message)["counters"] : json();
}

}  // namespace

TEST(ViewerProcess, PageGetsTheSceneThenPosesOfEachJointState) {
  auto viewer = start_viewer();
  lcm::LCM lcm;
  WsClient client;
  ASSERT_EQ(client.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  const auto scene = client.receive_type("scene", 5.0);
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
  ASSERT_TRUE(client.receive_type("scene", 5.0));
  client.send_text(R"({"type":"estop"})");
  client.send_text(R"({"type":"arm","arm":true})");
  client.send_text(R"({"type":"plan","arm":"left","position":[0.3,0.38,-0.6],"execute":true})");
  client.send_text(R"({"type":"execute","request_id":12345})");
  ASSERT_TRUE(estops.wait(1, 3.0));
  EXPECT_TRUE(estops.messages[0].engaged);
  EXPECT_EQ(estops.messages[0].source, "ardop-view");
  ASSERT_TRUE(arms.wait(1, 3.0));
  EXPECT_TRUE(arms.messages[0].arm);
  ASSERT_TRUE(plans.wait(1, 3.0));
  EXPECT_FALSE(plans.messages[0].execute);
  EXPECT_DOUBLE_EQ(plans.messages[0].position[2], -0.6);
  // Four replies; the execute of a plan never shown is refused.
  int refused = 0;
  for (int i = 0; i < 4; ++i) {
    const auto reply = client.receive_type("reply", 3.0);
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
  const auto reply = chatty.receive_type("reply", 3.0);
  ASSERT_TRUE(reply);
  EXPECT_FALSE((*reply)["ok"].get<bool>());
  // A flood of arm requests: only the burst passes; the e-stop in the middle
  // of it still does.
  for (int i = 0; i < 300; ++i) {
    chatty.send_text(R"({"type":"arm","arm":false})");
    if (i == 200) chatty.send_text(R"({"type":"estop"})");
  }
  ASSERT_TRUE(estops.wait(1, 3.0));
  drain(lcm, 0.5);
  EXPECT_GT(arms.messages.size(), 10u);
  EXPECT_LT(arms.messages.size(), 100u);
  // A client that vanishes without a close frame.
  {
    WsClient gone;
    ASSERT_EQ(gone.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
    ASSERT_TRUE(gone.receive_type("scene", 3.0));
    gone.close_abruptly();
  }
  sleep_s(0.3);
  // A fresh, well-behaved page still gets joint states at the bus rate.
  WsClient good;
  ASSERT_EQ(good.connect("127.0.0.1", 8765, "/ws", kOrigin), 101);
  ASSERT_TRUE(good.receive_type("scene", 3.0));
  std::vector<double> q(robot().joints.size(), 0.1);
  int seen = 0;
  for (int i = 0; i < 20; ++i) {
    const joint_state_t state = joint_state(robot(), q, 1000 + i);
    lcm.publish(runtime::channels::kJointState, &state);
    if (good.receive_type("poses", 1.0)) ++seen;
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
  ASSERT_TRUE(viewer->wait_for_log("?token=", 5.0));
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
  EXPECT_TRUE(lan.receive_type("scene", 3.0));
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
  ASSERT_TRUE(client.receive_type("scene", 3.0));
  Child player({"lcm-logplayer", path}, temp_dir() + "/logplayer.log");
  int64_t last = 0;
  int poses = 0;
  const double deadline = monotonic_s() + 10.0;
  while (monotonic_s() < deadline && last < log_utime + 29 * 20000) {
    const auto message = client.receive_type("poses", 1.0);
    if (!message) continue;
    ++poses;
    last = (*message)["utime"].get<int64_t>();
  }
  EXPECT_EQ(last, log_utime + 29 * 20000);
  EXPECT_GE(poses, 5);  // poses are newest-wins: a burst may be coalesced
  const auto clock = client.receive_type("clock", 3.0);
  ASSERT_TRUE(clock);
  EXPECT_EQ((*clock)["bus_utime"].get<int64_t>(), log_utime + 29 * 20000);
  EXPECT_GT((*clock)["wall_utime"].get<int64_t>() - (*clock)["bus_utime"].get<int64_t>(),
            int64_t(86000) * 1000000);
}
