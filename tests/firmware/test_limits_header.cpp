// The generated firmware limits header agrees with the robot description it was
// generated from: every pulse limit, home pulse, slew limit, baud and timeout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "ardop/description.hpp"
#include "ardop_limits.h"

TEST(LimitsHeader, MatchesTheRobotDescription) {
  const ardop::RobotDescription robot = ardop::load_robot_description(ARDOP_ROBOT_DESCRIPTION);
  const long min_ticks[] = ARDOP_LIMITS_MIN_TICKS;
  const long max_ticks[] = ARDOP_LIMITS_MAX_TICKS;
  const long home_ticks[] = ARDOP_LIMITS_HOME_TICKS;
  const long slew_ticks[] = ARDOP_LIMITS_SLEW_TICKS;
  ASSERT_EQ(robot.joints.size(), std::size(min_ticks));
  for (size_t ch = 0; ch < robot.joints.size(); ++ch) {
    const auto& joint = robot.joints[ch];
    const double a = joint.servo.pulse_us(joint.limits.min_position);
    const double b = joint.servo.pulse_us(joint.limits.max_position);
    const double lo_us = std::max(joint.servo.min_us, std::min(a, b));
    const double hi_us = std::min(joint.servo.max_us, std::max(a, b));
    // Inside the joint's range, by less than one 0.5 us tick.
    EXPECT_GE(min_ticks[ch] * 0.5, lo_us - 1e-9) << joint.name;
    EXPECT_LT(min_ticks[ch] * 0.5 - lo_us, 0.5) << joint.name;
    EXPECT_LE(max_ticks[ch] * 0.5, hi_us + 1e-9) << joint.name;
    EXPECT_LT(hi_us - max_ticks[ch] * 0.5, 0.5) << joint.name;
    EXPECT_NEAR(home_ticks[ch] * 0.5, joint.servo.zero_us, 0.5) << joint.name;
    // The slew limit never lets a pulse outrun the joint's velocity limit.
    const double slew_us_per_s = slew_ticks[ch] * 0.5 / robot.serial.servo_period;
    EXPECT_LE(slew_us_per_s, joint.limits.max_velocity * joint.servo.us_per_rad + 1e-9);
    EXPECT_GT(slew_us_per_s, 0.9 * joint.limits.max_velocity * joint.servo.us_per_rad);
  }
  EXPECT_EQ(ARDOP_LIMITS_BAUD, static_cast<unsigned long>(robot.serial.baud));
  EXPECT_EQ(ARDOP_LIMITS_WATCHDOG_MS, std::lround(robot.serial.link_watchdog * 1000));
  EXPECT_EQ(ARDOP_LIMITS_PERIOD_TICKS,
            static_cast<unsigned long>(std::lround(robot.serial.servo_period * 2e6)));
}
