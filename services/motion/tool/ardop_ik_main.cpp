// ardop-ik: forward and inverse kinematics of an ARDOP arm on the command line,
// for checking the motion libraries by hand and from scripts (no LCM).
//
//   ardop-ik [--config FILE] fk --arm left|right q0 q1 q2 q3 q4 q5
//       -> x y z qw qx qy qz   (DH frame 6 in the base frame; m, unit quaternion)
//   ardop-ik [--config FILE] ik --arm left|right x y z qw qx qy qz [--seed q0..q5] [--all]
//       -> q0 .. q5 (rad) of the best branch, or every branch one a line with --all;
//          exit code 2 and one line on stderr if refused.
//   ardop-ik [--config FILE] -
//       reads such requests (without the program name) one a line on stdin and
//       answers each on one line: "error: ..." when refused, branches of --all
//       separated by " ; ".
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "ardop/description.hpp"
#include "ardop/motion/analytic_ik.hpp"
#include "ardop/motion/kinematics.hpp"

namespace {

using ardop::ArmSide;
using ardop::kArmJointCount;
using ardop::motion::AnalyticIk;
using ardop::motion::ArmKinematics;
using ardop::motion::IkResult;
using ardop::motion::IkSolutions;
using ardop::motion::JointVector;

constexpr int kExitRefused = 2;

const char* kUsage =
    "usage: ardop-ik [--config FILE] fk --arm left|right q0 q1 q2 q3 q4 q5\n"
    "       ardop-ik [--config FILE] ik --arm left|right x y z qw qx qy qz [--seed q0..q5] "
    "[--all]\n"
    "       ardop-ik [--config FILE] -     (requests one a line on stdin)\n"
    "Forward / inverse kinematics of DH frame 6 (Table 1a) in the base frame (neck base):\n"
    "metres, unit quaternion w x y z, joint angles in rad (the theta of Table 1a).\n"
    "--config FILE: robot description (default $ARDOP_CONFIG, else config/ardop.yaml).\n";

struct Arms {
  ArmKinematics left, right;
  AnalyticIk left_ik, right_ik;
  explicit Arms(const ardop::RobotDescription& robot)
      : left(robot, ArmSide::kLeft),
        right(robot, ArmSide::kRight),
        left_ik(left),
        right_ik(right) {}
};

std::string format_numbers(const double* values, int count) {
  std::string line;
  char buffer[32];
  for (int i = 0; i < count; ++i) {
    std::snprintf(buffer, sizeof buffer, "%.17g", values[i] == 0.0 ? 0.0 : values[i]);
    if (i) line += ' ';
    line += buffer;
  }
  return line;
}

bool parse_number(const std::string& text, double& out) {
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return !text.empty() && end == text.c_str() + text.size();
}

// Answers one request; false with `error` set when refused.
bool answer(const std::vector<std::string>& words, const Arms& arms, const std::string& separator,
            std::string& reply, std::string& error) {
  if (words.empty()) {
    error = "empty request (expected fk or ik)";
    return false;
  }
  const std::string& command = words[0];
  if (command != "fk" && command != "ik") {
    error = "unknown command '" + command + "' (expected fk or ik)";
    return false;
  }
  std::optional<ArmSide> side;
  std::vector<double> numbers, seed;
  bool all = false;
  for (size_t i = 1; i < words.size(); ++i) {
    const std::string& w = words[i];
    if (w == "--arm") {
      if (++i >= words.size()) {
        error = "--arm needs left or right";
        return false;
      }
      if (words[i] == "left") {
        side = ArmSide::kLeft;
      } else if (words[i] == "right") {
        side = ArmSide::kRight;
      } else {
        error = "--arm must be left or right, not '" + words[i] + "'";
        return false;
      }
    } else if (w == "--all" && command == "ik") {
      all = true;
    } else if (w == "--seed" && command == "ik") {
      for (int k = 0; k < kArmJointCount; ++k) {
        double v;
        if (++i >= words.size() || !parse_number(words[i], v)) {
          error = "--seed needs 6 joint angles (rad)";
          return false;
        }
        seed.push_back(v);
      }
    } else {
      double v;
      if (!parse_number(w, v)) {
        error = "not a number: '" + w + "'";
        return false;
      }
      numbers.push_back(v);
    }
  }
  if (!side) {
    error = "missing --arm left|right";
    return false;
  }
  const ArmKinematics& arm = *side == ArmSide::kLeft ? arms.left : arms.right;
  const AnalyticIk& ik = *side == ArmSide::kLeft ? arms.left_ik : arms.right_ik;

  if (command == "fk") {
    if (numbers.size() != kArmJointCount) {
      error = "fk needs 6 joint angles (rad)";
      return false;
    }
    const JointVector q = Eigen::Map<const JointVector>(numbers.data());
    if (!q.allFinite()) {
      error = "not finite: joint angles";
      return false;
    }
    const Eigen::Isometry3d pose = arm.forward(q);
    Eigen::Quaterniond r(pose.linear());
    if (r.w() < 0.0) r.coeffs() = -r.coeffs();
    const double out[7] = {pose.translation().x(),
                           pose.translation().y(),
                           pose.translation().z(),
                           r.w(),
                           r.x(),
                           r.y(),
                           r.z()};
    reply = format_numbers(out, 7);
    return true;
  }

  if (numbers.size() != 7) {
    error = "ik needs x y z qw qx qy qz";
    return false;
  }
  const Eigen::Vector3d position(numbers[0], numbers[1], numbers[2]);
  Eigen::Quaterniond rotation(numbers[3], numbers[4], numbers[5], numbers[6]);
  JointVector seed_q = JointVector::Zero();
  if (!seed.empty()) seed_q = Eigen::Map<const JointVector>(seed.data());
  IkSolutions solutions;
  IkResult result;
  if (!position.allFinite() || !rotation.coeffs().allFinite() || !seed_q.allFinite()) {
    result = IkResult::kNotFinite;
  } else if (std::fabs(rotation.norm() - 1.0) > 1e-6) {
    error = std::string(to_string(IkResult::kInvalidGoal)) + ": quaternion norm " +
            std::to_string(rotation.norm()) + " is not 1";
    return false;
  } else {
    Eigen::Isometry3d goal = Eigen::Isometry3d::Identity();
    goal.translation() = position;
    goal.linear() = rotation.normalized().toRotationMatrix();
    result = ik.solve_all(goal, seed_q, solutions);
  }
  if (result != IkResult::kOk) {
    error = to_string(result);
    if (result == IkResult::kUnreachable) error += ": the goal is outside the arm's workspace";
    if (result == IkResult::kJointLimits) error += ": every solution violates a joint limit";
    return false;
  }
  reply.clear();
  const int count = all ? solutions.count : 1;
  for (int k = 0; k < count; ++k) {
    if (k) reply += separator;
    reply += format_numbers(solutions.q[k].data(), kArmJointCount);
  }
  return true;
}

std::vector<std::string> split_words(const std::string& line) {
  std::vector<std::string> words;
  std::string word;
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == '\r') {
      if (!word.empty()) words.push_back(word);
      word.clear();
    } else {
      word += c;
    }
  }
  if (!word.empty()) words.push_back(word);
  return words;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string config = ardop::default_robot_description_path();
  size_t first = 0;
  while (first < args.size()) {
    if (args[first] == "--help" || args[first] == "-h") {
      std::cout << kUsage;
      return 0;
    }
    if (args[first] == "--config" && first + 1 < args.size()) {
      config = args[first + 1];
      first += 2;
    } else if (args[first].rfind("--config=", 0) == 0) {
      config = args[first].substr(9);
      first += 1;
    } else {
      break;
    }
  }
  if (first >= args.size()) {
    std::cerr << kUsage;
    return kExitRefused;
  }
  std::optional<Arms> arms;
  try {
    arms.emplace(ardop::load_robot_description(config));
  } catch (const std::exception& e) {
    std::cerr << "ardop-ik: " << e.what() << "\n";
    return 1;
  }

  if (args[first] == "-" && first + 1 == args.size()) {
    std::string line;
    while (std::getline(std::cin, line)) {
      const std::vector<std::string> words = split_words(line);
      if (words.empty()) continue;
      std::string reply, error;
      if (answer(words, *arms, " ; ", reply, error)) {
        std::cout << reply << "\n";
      } else {
        std::cout << "error: " << error << "\n";
      }
    }
    return 0;
  }
  const std::vector<std::string> words(args.begin() + first, args.end());
  std::string reply, error;
  if (!answer(words, *arms, "\n", reply, error)) {
    std::cerr << "ardop-ik: " << error << "\n";
    return kExitRefused;
  }
  std::cout << reply << "\n";
  return 0;
}
