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
//       separated by " ; "; exit code 2 if any request was refused.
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
    "       ardop-ik [--config FILE] -     (requests one a line on stdin; exit 2 if any "
    "is refused)\n"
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

// One request as read from its words.
struct Request {
  std::string command;  // "fk" or "ik"
  ArmSide side = ArmSide::kLeft;
  std::vector<double> numbers;  // fk: 6 joint angles; ik: x y z qw qx qy qz
  std::vector<double> seed;     // ik --seed: 6 joint angles, or empty
  bool all = false;             // ik --all: every branch
};

// Reads the words of a request; false with `error` set when they are malformed.
bool parse_request(const std::vector<std::string>& words, Request& request, std::string& error) {
  if (words.empty()) {
    error = "empty request (expected fk or ik)";
    return false;
  }
  request.command = words[0];
  if (request.command != "fk" && request.command != "ik") {
    error = "unknown command '" + request.command + "' (expected fk or ik)";
    return false;
  }
  const bool ik = request.command == "ik";
  bool has_arm = false;
  for (size_t i = 1; i < words.size(); ++i) {
    const std::string& w = words[i];
    if (w == "--arm") {
      if (++i >= words.size()) {
        error = "--arm needs left or right";
        return false;
      }
      if (words[i] != "left" && words[i] != "right") {
        error = "--arm must be left or right, not '" + words[i] + "'";
        return false;
      }
      request.side = words[i] == "left" ? ArmSide::kLeft : ArmSide::kRight;
      has_arm = true;
    } else if (w == "--all" && ik) {
      request.all = true;
    } else if (w == "--seed" && ik) {
      for (int k = 0; k < kArmJointCount; ++k) {
        double v;
        if (++i >= words.size() || !parse_number(words[i], v)) {
          error = "--seed needs 6 joint angles (rad)";
          return false;
        }
        request.seed.push_back(v);
      }
    } else {
      double v;
      if (!parse_number(w, v)) {
        error = "not a number: '" + w + "'";
        return false;
      }
      request.numbers.push_back(v);
    }
  }
  if (!has_arm) {
    error = "missing --arm left|right";
    return false;
  }
  const size_t expected = ik ? 7 : kArmJointCount;
  if (request.numbers.size() != expected) {
    error = ik ? "ik needs x y z qw qx qy qz" : "fk needs 6 joint angles (rad)";
    return false;
  }
  return true;
}

// x y z qw qx qy qz of frame 6 at the request's joint angles.
bool answer_fk(const Request& request, const ArmKinematics& arm, std::string& reply,
               std::string& error) {
  const JointVector q = Eigen::Map<const JointVector>(request.numbers.data());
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

// The best branch (or every branch) reaching the request's pose.
bool answer_ik(const Request& request, const AnalyticIk& ik, const std::string& separator,
               std::string& reply, std::string& error) {
  const std::vector<double>& n = request.numbers;
  const Eigen::Vector3d position(n[0], n[1], n[2]);
  const Eigen::Quaterniond rotation(n[3], n[4], n[5], n[6]);
  JointVector seed_q = JointVector::Zero();
  if (!request.seed.empty()) seed_q = Eigen::Map<const JointVector>(request.seed.data());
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
  const int count = request.all ? solutions.count : 1;
  for (int k = 0; k < count; ++k) {
    if (k) reply += separator;
    reply += format_numbers(solutions.q[k].data(), kArmJointCount);
  }
  return true;
}

// Answers one request; false with `error` set when refused.
bool answer(const std::vector<std::string>& words, const Arms& arms, const std::string& separator,
            std::string& reply, std::string& error) {
  Request request;
  if (!parse_request(words, request, error)) return false;
  const bool left = request.side == ArmSide::kLeft;
  if (request.command == "fk")
    return answer_fk(request, left ? arms.left : arms.right, reply, error);
  return answer_ik(request, left ? arms.left_ik : arms.right_ik, separator, reply, error);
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
    // Every request is answered; the exit code says whether any was refused.
    std::string line;
    int refused = 0;
    while (std::getline(std::cin, line)) {
      const std::vector<std::string> words = split_words(line);
      if (words.empty()) continue;
      std::string reply, error;
      if (answer(words, *arms, " ; ", reply, error)) {
        std::cout << reply << "\n";
      } else {
        std::cout << "error: " << error << "\n";
        ++refused;
      }
    }
    if (refused > 0) std::cerr << "ardop-ik: " << refused << " request(s) refused\n";
    return refused > 0 ? kExitRefused : 0;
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
