// ardop-camera-capture: the images ardop-calibrate-camera needs, from the bus.
// Every --every seconds it saves the newest KINECT_RGB frame as
// DIR/shot_NNN.png and appends "file utime pan tilt" to DIR/shots.txt, the
// head's pan and tilt (rad) taken from the ARDOP_JOINT_STATE nearest the
// image's time (nan when none is within 0.1 s: no controller running).
// After --count shots it exits 0. Move the chessboard (or the head) between
// shots; the log line of each shot says when to.
#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "ardop/calibrate/calibration.hpp"
#include "ardop/joint_state_t.hpp"
#include "ardop/runtime/node.hpp"

using namespace ardop;
using namespace ardop::runtime;

namespace {
constexpr int64_t kMaxJointStateAge_us = 100'000;  // head angles older than this are unknown
}

int main(int argc, char** argv) {
  CommandLine cli("ardop-camera-capture",
                  "Saves KINECT_RGB frames as PNG (and the head's pan and tilt) for "
                  "ardop-calibrate-camera.");
  std::string dir = "camera-shots";
  int count = 20;
  double every_s = 2.0;
  cli.add_option("--dir", &dir, "directory of the shots (made if missing)");
  cli.add_option("--count", &count, "shots to take, then exit 0");
  cli.add_option("--every", &every_s, "s between shots", NumberRange::positive());
  return run_process(cli, argc, argv, [&](Node& node) {
    if (count < 1) throw StartupError("--count: >= 1");
    const int pan_id = node.robot().head_joint_ids[0], tilt_id = node.robot().head_joint_ids[1];
    const std::string pan_name = node.robot().joints[pan_id].name;
    const std::string tilt_name = node.robot().joints[tilt_id].name;

    Mailbox<image_t> rgb;
    node.subscribe(channels::kKinectRgb, &rgb);
    int64_t head_utime = 0;
    double pan = NAN, tilt = NAN;
    node.subscribe<joint_state_t>(channels::kJointState, [&](const joint_state_t& msg) {
      for (int i = 0; i < msg.num_joints; ++i) {
        if (msg.name[i] == pan_name) pan = msg.position[i];
        if (msg.name[i] == tilt_name) tilt = msg.position[i];
      }
      head_utime = msg.utime;
    });
    int taken = 0;
    int64_t bad_frames = 0;
    double next_shot_s = 0;
    node.set_state(heartbeat_t::STATE_RUNNING, "waiting for KINECT_RGB");
    ARDOP_LOG_INFO("taking %d shots into %s/, one every %.1f s: move the chessboard between them",
                   count, dir.c_str(), every_s);
    node.every(0.05, [&] {
      image_t image;
      if (node.uptime_s() < next_shot_s || !rgb.take(&image)) return;
      cv::Mat bgr;
      std::string why;
      if (!calibrate::decode_colour_image(image, &bgr, &why)) {
        if (bad_frames++ == 0) ARDOP_LOG_WARN("KINECT_RGB frame not usable: %s", why.c_str());
        return;
      }
      if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
        ARDOP_LOG_ERROR("cannot make %s: %s", dir.c_str(), std::strerror(errno));
        node.stop();
        return;
      }
      char name[32];
      std::snprintf(name, sizeof(name), "shot_%03d.png", taken);
      const std::string path = dir + "/" + name;
      if (!cv::imwrite(path, bgr)) {
        ARDOP_LOG_ERROR("cannot write %s", path.c_str());
        node.stop();
        return;
      }
      const bool head_known = std::llabs(head_utime - image.utime) <= kMaxJointStateAge_us;
      std::ofstream(dir + "/shots.txt", std::ios::app)
          << name << " " << image.utime << " " << (head_known ? pan : NAN) << " "
          << (head_known ? tilt : NAN) << "\n";
      ++taken;
      next_shot_s = node.uptime_s() + every_s;
      ARDOP_LOG_INFO("shot %d/%d: %s, head pan %.3f tilt %.3f rad%s", taken, count, path.c_str(),
                     head_known ? pan : NAN, head_known ? tilt : NAN,
                     taken < count ? "; move the board" : "");
      node.set_state(heartbeat_t::STATE_RUNNING,
                     std::to_string(taken) + " of " + std::to_string(count) + " shots");
      if (taken >= count) node.stop();
    });
    return node.spin();
  });
}
