// config/controller.yaml loader. See controller_params.hpp.
#include "controller_params.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>

#include "ardop/runtime/node.hpp"

namespace ardop::controller {
namespace {

double number(const YAML::Node& root, const std::string& path, const char* key, double lo,
              double hi) {
  const YAML::Node node = root[key];
  if (!node) throw runtime::StartupError(path + ": " + key + ": missing");
  double value = 0;
  try {
    value = node.as<double>();
  } catch (const YAML::Exception&) {
    throw runtime::StartupError(path + ": " + key + ": not a number");
  }
  if (!(value >= lo && value <= hi)) {
    throw runtime::StartupError(path + ": " + key + ": " + std::to_string(value) + " outside " +
                                std::to_string(lo) + ".." + std::to_string(hi));
  }
  return value;
}

bool boolean(const YAML::Node& root, const std::string& path, const char* key) {
  const YAML::Node node = root[key];
  if (!node) throw runtime::StartupError(path + ": " + key + ": missing");
  try {
    return node.as<bool>();
  } catch (const YAML::Exception&) {
    throw runtime::StartupError(path + ": " + key + ": not true or false");
  }
}

}  // namespace

std::string default_controller_config_path(const std::string& description_path) {
  const size_t slash = description_path.find_last_of('/');
  return (slash == std::string::npos ? std::string(".") : description_path.substr(0, slash)) +
         "/controller.yaml";
}

ControllerConfig load_controller_config(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw runtime::StartupError(path + ": cannot read the controller configuration (" +
                                std::string(e.what()) + ")");
  }
  if (number(root, path, "format_version", 1, 1) != 1) {
    throw runtime::StartupError(path + ": format_version: must be 1");
  }
  ControllerConfig config;
  config.params.period_s = 1.0 / number(root, path, "rate_hz", 1, 1000);
  config.params.start_tolerance_rad = number(root, path, "start_tolerance", 0.0, 0.5);
  config.params.max_input_age_s = number(root, path, "max_input_age", 0.01, 60);
  config.params.hold_before_disarm_s = number(root, path, "hold_before_disarm", 0.0, 10);
  config.params.status_fresh_s = number(root, path, "status_fresh", 0.005, 5.0);
  config.params.limit_tolerance = number(root, path, "limit_tolerance", 0.0, 0.5);
  config.params.low_voltage_v = number(root, path, "low_voltage", 0.0, 30.0);
  config.params.low_voltage_time_s = number(root, path, "low_voltage_time", 0.0, 60.0);
  config.reply_timeout_s = number(root, path, "reply_timeout", 0.001, 1.0);
  config.lockstep_reply_wait_s = number(root, path, "lockstep_reply_wait", 0.01, 60);
  config.reconnect_interval_s = number(root, path, "reconnect_interval", 0.01, 60);
  config.wake_ahead_s = number(root, path, "wake_ahead", 0.0, 0.002);
  const double cpu = number(root, path, "cpu", -1, 1023);
  if (cpu != std::floor(cpu)) throw runtime::StartupError(path + ": cpu: a whole number");
  config.cpu = static_cast<int>(cpu);
  config.wake_on_every_cpu = boolean(root, path, "wake_on_every_cpu");
  return config;
}

}  // namespace ardop::controller
