// The colours of config/vision.yaml against the world the simulator renders:
// every colour of every scene file (config/scenes/*.yaml), as the simulated
// Kinect shades it, falls in the HSV range of its own class and in the range
// of no other class that vision owns here (ball, cup, strip, the named
// blobs). The Tic-Tac-Toe board and tokens are checked by their own tests
// (their hues are shared with the ball and the cup by design: shape and place
// tell them apart), but the ball, cup and strip ranges must not catch them.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>

#include "ardop/scene/scene.hpp"
#include "ardop/vision/vision_config.hpp"

using namespace ardop;
using namespace ardop::vision;

namespace {

// The simulator's headlight shading (sim_ode/render/src/renderer.cpp) scales
// each channel by 0.35 + 0.65 cos(incidence) and rounds: every factor in
// [0.35, 1] can occur.
constexpr double kMinShade = 0.35;
// Colours the simulator draws that no scene file names: its background and the
// robot's aluminium, dark and grey parts (sim_ode/physics/src/world.cpp).
const std::vector<scene::Rgb> kSimulatorColours = {
    {48, 48, 56}, {185, 188, 192}, {45, 45, 50}, {90, 90, 100}};

struct Named {
  std::string owner;  // the class it must be seen as, "" for none of ours
  std::string what;   // for messages
  scene::Rgb rgb;
};

std::vector<Named> world_colours() {
  std::vector<Named> out;
  for (const auto& entry : std::filesystem::directory_iterator(ARDOP_SOURCE_DIR "/config/scenes")) {
    const scene::Scene s = scene::load_scene(entry.path().string());
    const std::string file = entry.path().filename().string();
    if (s.table) out.push_back({"", file + " table", s.table->colour});
    if (s.ball) out.push_back({"ball", file + " ball", s.ball->colour});
    if (s.cup) out.push_back({"cup", file + " cup", s.cup->colour});
    if (s.handover) out.push_back({"", file + " handover stand", s.handover->colour});
    if (s.strip) out.push_back({"strip", file + " strip", s.strip->colour});
    if (s.board) {
      out.push_back({"", file + " board", s.board->colour});
      out.push_back({"", file + " board lines", s.board->line_colour});
      out.push_back({"", file + " O token", s.tokens.o_colour});
      out.push_back({"", file + " X token", s.tokens.x_colour});
    }
    for (const scene::Box& b : s.boxes) out.push_back({"", file + " box " + b.name, b.colour});
  }
  for (const scene::Rgb& c : kSimulatorColours) out.push_back({"", "simulator's own", c});
  return out;
}

cv::Vec3b hsv_of(const scene::Rgb& rgb, double shade) {
  cv::Mat px(1, 1, CV_8UC3);
  for (int k = 0; k < 3; ++k)
    px.at<cv::Vec3b>(0, 0)[k] = cv::saturate_cast<uint8_t>(rgb[k] * shade);
  cv::Mat hsv;
  cv::cvtColor(px, hsv, cv::COLOR_RGB2HSV);
  return hsv.at<cv::Vec3b>(0, 0);
}

bool inside(const HsvRange& r, const cv::Vec3b& hsv) {
  for (int k = 0; k < 3; ++k)
    if (hsv[k] < r.min[k] || hsv[k] > r.max[k]) return false;
  return true;
}

std::map<std::string, HsvRange> our_classes(const VisionConfig& c) {
  std::map<std::string, HsvRange> out{
      {"ball", c.detection.ball}, {"cup", c.detection.cup}, {"strip", c.detection.strip}};
  for (const NamedColour& b : c.detection.blobs) out["blob:" + b.name] = b.hsv;
  return out;
}

}  // namespace

TEST(SceneColours, EveryObjectOfOursFallsInItsOwnRangeAtEveryShade) {
  const VisionConfig config = load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  const auto classes = our_classes(config);
  int checked = 0;
  for (const Named& n : world_colours()) {
    if (n.owner.empty()) continue;
    for (double shade = kMinShade; shade <= 1.0 + 1e-9; shade += 0.01) {
      const cv::Vec3b hsv = hsv_of(n.rgb, shade);
      EXPECT_TRUE(inside(classes.at(n.owner), hsv))
          << n.what << " at shade " << shade << ": HSV " << int(hsv[0]) << " " << int(hsv[1]) << " "
          << int(hsv[2]) << " outside the " << n.owner << " range";
      ++checked;
    }
  }
  EXPECT_GT(checked, 0);
}

TEST(SceneColours, NoOtherColourOfTheWorldFallsInOneOfOurRanges) {
  const VisionConfig config = load_vision_config(ARDOP_SOURCE_DIR "/config/vision.yaml");
  for (const auto& [cls, range] : our_classes(config)) {
    for (const Named& n : world_colours()) {
      if (n.owner == cls) continue;
      for (double shade = kMinShade; shade <= 1.0 + 1e-9; shade += 0.01) {
        const cv::Vec3b hsv = hsv_of(n.rgb, shade);
        EXPECT_FALSE(inside(range, hsv))
            << n.what << " at shade " << shade << ": HSV " << int(hsv[0]) << " " << int(hsv[1])
            << " " << int(hsv[2]) << " falls in the " << cls << " range";
      }
    }
  }
}
