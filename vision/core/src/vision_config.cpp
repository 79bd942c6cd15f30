// Strict loader of config/vision.yaml: each section is read through a Reader
// that records the keys it consumed, so missing, malformed and unknown keys all
// produce one error naming the file and the key path.
#include "ardop/vision/vision_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

namespace ardop::vision {
namespace {

class Reader {
 public:
  Reader(const YAML::Node& node, std::string path, const std::string& source)
      : node_(node), path_(std::move(path)), source_(source) {
    if (!node_.IsMap()) fail("", "must be a mapping");
  }
  ~Reader() noexcept(false) {
    if (std::uncaught_exceptions() > 0) return;
    for (const auto& item : node_) {
      const std::string key = item.first.as<std::string>();
      if (!used_.count(key)) fail(key, "unknown key");
    }
  }
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    std::string where = path_.empty() ? key : (key.empty() ? path_ : path_ + "." + key);
    throw VisionConfigError(source_ + ": " + where + ": " + problem);
  }
  YAML::Node get(const std::string& key) {
    used_.insert(key);
    YAML::Node value = node_[key];
    if (!value) fail(key, "missing");
    return value;
  }
  double number(const std::string& key, double min, double max) {
    YAML::Node value = get(key);
    double x = 0;
    try {
      x = value.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "not a number");
    }
    if (!std::isfinite(x) || x < min || x > max) {
      std::ostringstream s;
      s << x << " outside [" << min << ", " << max << "]";
      fail(key, s.str());
    }
    return x;
  }
  bool boolean(const std::string& key) {
    YAML::Node value = get(key);
    try {
      return value.as<bool>();
    } catch (const YAML::Exception&) {
      fail(key, "not true/false");
    }
  }
  std::string text(const std::string& key) {
    YAML::Node value = get(key);
    if (!value.IsScalar()) fail(key, "not a string");
    return value.as<std::string>();
  }
  Eigen::Vector3d vector3(const std::string& key) {
    YAML::Node value = get(key);
    if (!value.IsSequence() || value.size() != 3) fail(key, "not a list of 3 numbers");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
      try {
        v[i] = value[i].as<double>();
      } catch (const YAML::Exception&) {
        fail(key, "not a list of 3 numbers");
      }
      if (!std::isfinite(v[i])) fail(key, "not finite");
    }
    return v;
  }
  HsvRange hsv() {
    HsvRange range;
    const Eigen::Vector3d lo = vector3("hsv_min"), hi = vector3("hsv_max");
    const std::array<int, 3> top{179, 255, 255};
    for (int i = 0; i < 3; ++i) {
      range.min[i] = static_cast<int>(lo[i]);
      range.max[i] = static_cast<int>(hi[i]);
      if (range.min[i] < 0 || range.max[i] > top[i] || range.min[i] > range.max[i]) {
        fail("hsv_min", "HSV range must satisfy 0 <= min <= max <= (179, 255, 255)");
      }
    }
    return range;
  }
  Reader sub(const std::string& key) { return Reader(get(key), join(key), source_); }
  std::string join(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const std::string& source() const { return source_; }

 private:
  YAML::Node node_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> used_;
};

constexpr double kBig = 1e6;

}  // namespace

VisionConfig parse_vision_config(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw VisionConfigError(source_name + ": not valid YAML: " + e.what());
  }
  VisionConfig config;
  config.source_path = source_name;
  Reader top(root, "", source_name);
  if (top.number("format_version", 1, 1) != 1) top.fail("format_version", "must be 1");
  {
    Reader m = top.sub("map");
    MapConfig& map = config.map;
    map.resolution_m = m.number("resolution", 0.001, 1.0);
    map.max_range_m = m.number("max_range", 0.1, 20.0);
    map.bounds_min = m.vector3("bounds_min");
    map.bounds_max = m.vector3("bounds_max");
    if ((map.bounds_max - map.bounds_min).minCoeff() <= map.resolution_m) {
      m.fail("bounds_max", "must exceed bounds_min by more than one voxel on every axis");
    }
    map.prob_hit = m.number("prob_hit", 0.5001, 0.9999);
    map.prob_miss = m.number("prob_miss", 0.0001, 0.4999);
    map.clamping_min = m.number("clamping_min", 0.0001, 0.4999);
    map.clamping_max = m.number("clamping_max", 0.5001, 0.9999);
    map.exact_rays = m.boolean("exact_rays");
    map.publish_period_s = m.number("publish_period", 0.01, 3600);
    map.min_change_interval_s = m.number("min_change_interval", 0.0, 3600);
  }
  {
    Reader v = top.sub("table_view");
    config.table_view.pan_rad = v.number("pan", -M_PI, M_PI);
    config.table_view.tilt_rad = v.number("tilt", -M_PI / 2, M_PI / 2);
  }
  {
    Reader s = top.sub("self_filter");
    config.self_filter.padding_m = s.number("padding", 0.0, 0.5);
    config.self_filter.max_joint_state_gap_s = s.number("max_joint_state_gap", 0.001, 10);
    config.self_filter.max_wait_s = s.number("max_wait", 0.0, 10);
    config.self_filter.armed_settle_s = s.number("armed_settle", 0.0, 10);
  }
  {
    Reader n = top.sub("depth_noise");
    config.depth_noise.sigma_z_per_m2 = n.number("sigma_z_per_m2", 0.0, 1.0);
    config.depth_noise.sigma_pixel = n.number("sigma_pixel", 0.0, 10.0);
  }
  {
    Reader d = top.sub("detection");
    DetectionConfig& det = config.detection;
    det.min_area_px = d.number("min_area_px", 1, kBig);
    det.max_depth_rejection_m = d.number("max_depth_rejection", 0.001, 10);
    {
      Reader r = d.sub("ball");
      det.ball_radius_m = r.number("radius", 0.001, 1);
      det.ball = r.hsv();
    }
    {
      Reader r = d.sub("cup");
      det.cup_radius_m = r.number("radius", 0.001, 1);
      det.cup_wall_m = r.number("wall", 0.0, 1);
      if (det.cup_wall_m >= det.cup_radius_m) r.fail("wall", "must be less than the radius");
      det.cup = r.hsv();
    }
    {
      Reader r = d.sub("board");
      det.board_width_m = r.number("width", 0.01, 5);
      det.board_length_m = r.number("length", 0.01, 5);
      det.cell_width_m = r.number("cell_width", 0.001, 5);
      det.cell_length_m = r.number("cell_length", 0.001, 5);
      if (3 * det.cell_width_m > det.board_width_m || 3 * det.cell_length_m > det.board_length_m) {
        r.fail("cell_width", "three cells must fit on the board");
      }
      det.board = r.hsv();
    }
    {
      Reader r = d.sub("token_o");
      det.token_o_radius_m = r.number("radius", 0.001, 1);
      det.token_o = r.hsv();
    }
    {
      Reader r = d.sub("token_x");
      det.token_x_side_m = r.number("side", 0.001, 1);
      det.token_x = r.hsv();
    }
    {
      Reader r = d.sub("strip");
      det.strip_thickness_m = r.number("thickness", 0, 0.05);
      det.strip = r.hsv();
    }
    YAML::Node blobs = d.get("blobs");
    if (!blobs.IsSequence()) d.fail("blobs", "must be a list");
    for (size_t i = 0; i < blobs.size(); ++i) {
      Reader r(blobs[i], d.join("blobs[" + std::to_string(i) + "]"), source_name);
      NamedColour colour;
      colour.name = r.text("name");
      if (colour.name.empty()) r.fail("name", "empty");
      colour.hsv = r.hsv();
      det.blobs.push_back(colour);
    }
    {
      Reader r = d.sub("yolo");
      det.yolo.model = r.text("model");
      det.yolo.model_config = r.text("model_config");
      det.yolo.classes = r.text("classes");
      det.yolo.input_size = static_cast<int>(r.number("input_size", 32, 4096));
      if (det.yolo.input_size % 32 != 0) r.fail("input_size", "must be a multiple of 32");
      det.yolo.confidence = r.number("confidence", 0.0, 1.0);
      det.yolo.nms = r.number("nms", 0.0, 1.0);
    }
  }
  return config;
}

VisionConfig load_vision_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw VisionConfigError(path + ": cannot open the vision settings file");
  std::stringstream text;
  text << in.rdbuf();
  return parse_vision_config(text.str(), path);
}

std::string default_vision_config_path(const std::string& robot_description_path) {
  if (const char* env = std::getenv("ARDOP_VISION_CONFIG"); env && *env) return env;
  const size_t slash = robot_description_path.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : robot_description_path.substr(0, slash);
  return dir + "/vision.yaml";
}

}  // namespace ardop::vision
