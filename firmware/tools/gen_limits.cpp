// Generates firmware/ardop_limits.h from the robot description at build time, so the
// firmware's pulse limits, slew limits, baud rate and watchdog timeout are never typed
// twice. Usage: ardop_gen_limits [--baud N] <ardop.yaml> <out.h> [source files hashed
// into the build id...]; --baud builds a variant at another link speed (the benchmark's
// 115200 baud firmware). Exits non-zero with a message naming the key on anything the
// board cannot do (wrong channel order, a period the 16-bit timers cannot count).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/protocol.h"
#include "board_mega2560.h"

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ardop::DescriptionError(path + ": cannot read");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string list(const std::vector<long>& values) {
  std::string out = "{";
  for (size_t i = 0; i < values.size(); ++i) {
    out += (i ? ", " : "") + std::to_string(values[i]);
  }
  return out + "}";
}

}  // namespace

int main(int argc, char** argv) {
  long baud_override = 0;
  if (argc > 2 && std::string(argv[1]) == "--baud") {
    baud_override = std::atol(argv[2]);
    argv += 2;
    argc -= 2;
  }
  if (argc < 3) {
    std::cerr << "usage: ardop_gen_limits [--baud N] <ardop.yaml> <out.h> [sources...]\n";
    return 2;
  }
  try {
    ardop::RobotDescription robot = ardop::load_robot_description(argv[1]);
    if (baud_override != 0) robot.serial.baud = static_cast<int>(baud_override);
    if (robot.joints.size() != ARDOP_CHANNEL_COUNT) {
      throw ardop::DescriptionError(robot.source_path + ": joints: the board has " +
                                    std::to_string(ARDOP_CHANNEL_COUNT) + " channels");
    }
    const double ticks_per_us = ARDOP_BOARD_TICKS_PER_US;
    const double period_us = robot.serial.servo_period * 1e6;
    const long period_ticks = std::lround(period_us * ticks_per_us);
    if (period_ticks < 10000 || period_ticks > 65536) {
      throw ardop::DescriptionError(robot.source_path +
                                    ": serial.servo_period: the 16-bit timers count 5..32 ms");
    }
    std::vector<long> min_ticks, max_ticks, home_ticks, slew_ticks;
    for (size_t ch = 0; ch < robot.joints.size(); ++ch) {
      const ardop::JointDescription& joint = robot.joints[ch];
      if (joint.servo.channel != static_cast<int>(ch)) {
        throw ardop::DescriptionError(robot.source_path + ": joints[" + std::to_string(ch) +
                                      "].channel: joints must be listed in channel order");
      }
      // The pulse range is the servo's own range cut down to the joint's position limits.
      const double a = joint.servo.pulse_us(joint.limits.min_position);
      const double b = joint.servo.pulse_us(joint.limits.max_position);
      const double lo = std::max(joint.servo.min_us, std::min(a, b));
      const double hi = std::min(joint.servo.max_us, std::max(a, b));
      const long lo_ticks = std::lround(std::ceil(lo * ticks_per_us - 1e-6));
      const long hi_ticks = std::lround(std::floor(hi * ticks_per_us + 1e-6));
      if (lo_ticks >= hi_ticks || lo_ticks < 1 || hi_ticks * 4 > period_ticks) {
        throw ardop::DescriptionError(robot.source_path + ": joints[" + std::to_string(ch) + "] (" +
                                      joint.name + "): empty or too long pulse range");
      }
      min_ticks.push_back(lo_ticks);
      max_ticks.push_back(hi_ticks);
      home_ticks.push_back(
          std::clamp(std::lround(joint.servo.zero_us * ticks_per_us), lo_ticks, hi_ticks));
      // Slew: the joint's velocity limit turned into pulse change per servo period.
      const double slew = joint.limits.max_velocity * joint.servo.us_per_rad *
                          robot.serial.servo_period * ticks_per_us;
      slew_ticks.push_back(std::max(1L, static_cast<long>(std::floor(slew))));
    }
    const long watchdog_ms = std::lround(robot.serial.link_watchdog * 1000.0);
    if (watchdog_ms < 1 || watchdog_ms > static_cast<long>(ARDOP_WATCHDOG_MAX_MS)) {
      throw ardop::DescriptionError(robot.source_path + ": serial.link_watchdog: 0.001.." +
                                    std::to_string(ARDOP_WATCHDOG_MAX_MS / 1000) + " s");
    }
    if (robot.serial.baud < 2400 || robot.serial.baud > 2000000) {
      throw ardop::DescriptionError(robot.source_path + ": serial.baud: 2400..2000000");
    }

    // Build id: CRC-32C over the description text and every firmware source given.
    std::string hashed = robot.yaml_text;
    for (int i = 3; i < argc; ++i) hashed += read_file(argv[i]);
    const uint32_t build_id =
        ardop_crc32c(reinterpret_cast<const uint8_t*>(hashed.data()), hashed.size());

    std::ostringstream h;
    h << "/* GENERATED by firmware/tools/gen_limits.cpp from " << robot.source_path
      << ".\n * Do not edit: change the robot description instead. Pulse values are in\n"
      << " * 0.5 us timer ticks. */\n"
      << "#ifndef ARDOP_LIMITS_H\n#define ARDOP_LIMITS_H\n\n"
      << "#define ARDOP_LIMITS_BAUD " << robot.serial.baud << "UL\n"
      << "#define ARDOP_LIMITS_WATCHDOG_MS " << watchdog_ms << "\n"
      << "#define ARDOP_LIMITS_PERIOD_TICKS " << period_ticks << "UL\n"
      << "#define ARDOP_LIMITS_MAX_PULSE_TICKS "
      << *std::max_element(max_ticks.begin(), max_ticks.end()) << "\n"
      << "#define ARDOP_LIMITS_MIN_TICKS " << list(min_ticks) << "\n"
      << "#define ARDOP_LIMITS_MAX_TICKS " << list(max_ticks) << "\n"
      << "#define ARDOP_LIMITS_HOME_TICKS " << list(home_ticks) << "\n"
      << "#define ARDOP_LIMITS_SLEW_TICKS " << list(slew_ticks) << "\n";
    char id[16];
    std::snprintf(id, sizeof(id), "0x%08XUL", static_cast<unsigned>(build_id));
    h << "#define ARDOP_LIMITS_BUILD_ID " << id << "\n\n#endif /* ARDOP_LIMITS_H */\n";

    const std::string out_path = argv[2];
    const std::string text = h.str();
    // Leave an unchanged header untouched so the firmware does not rebuild for nothing.
    std::ifstream existing(out_path, std::ios::binary);
    if (existing) {
      std::ostringstream old;
      old << existing.rdbuf();
      if (old.str() == text) return 0;
    }
    std::ofstream out(out_path, std::ios::binary);
    out << text;
    if (!out) throw ardop::DescriptionError(out_path + ": cannot write");
  } catch (const std::exception& e) {
    std::cerr << "ardop_gen_limits: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
