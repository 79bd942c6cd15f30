// The ardop-ik command-line tool in the forms of issue 3: fk prints the pose,
// ik prints the best branch or every branch, refusals exit 2 with one line on
// stderr, and `ardop-ik -` answers one line per request read from stdin.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "ardop/motion/analytic_ik.hpp"
#include "motion_test_util.hpp"

namespace ardop::motion {
namespace {

using test::robot;

struct ToolRun {
  int exit_code;
  std::string out, err;
};

// Runs the tool with args (and optional stdin text), capturing stdout and stderr.
ToolRun run(const std::string& args, const std::string& input = "") {
  // This process's own names: test runs of other build trees share /tmp.
  const std::string dir = ::testing::TempDir() + "/ik_tool_" + std::to_string(getpid());
  const std::string in = dir + "_in.txt", out = dir + "_out.txt", err = dir + "_err.txt";
  std::ofstream(in) << input;
  const std::string command =
      std::string(ARDOP_IK_TOOL) + " " + args + " <" + in + " >" + out + " 2>" + err;
  const int status = std::system(command.c_str());
  auto slurp = [](const std::string& path) {
    std::ifstream f(path);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  ToolRun result{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
  for (const std::string& path : {in, out, err}) std::remove(path.c_str());
  return result;
}

std::vector<double> numbers(const std::string& line) {
  std::istringstream s(line);
  std::vector<double> v;
  double x;
  while (s >> x) v.push_back(x);
  return v;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream s(text);
  std::string line;
  while (std::getline(s, line)) out.push_back(line);
  return out;
}

TEST(IkTool, FkPrintsPositionAndUnitQuaternionOfFrame6) {
  const ToolRun r = run("fk --arm left 0.1 -0.5 -0.4 0.3 0.6 -0.2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<double> v = numbers(r.out);
  ASSERT_EQ(v.size(), 7u);
  JointVector q;
  q << 0.1, -0.5, -0.4, 0.3, 0.6, -0.2;
  const Eigen::Isometry3d pose = ArmKinematics(robot(), ArmSide::kLeft).forward(q);
  EXPECT_LT((Eigen::Vector3d(v[0], v[1], v[2]) - pose.translation()).norm(), 1e-12);
  const Eigen::Quaterniond printed(v[3], v[4], v[5], v[6]);
  EXPECT_NEAR(printed.norm(), 1.0, 1e-12);
  EXPECT_LT(printed.angularDistance(Eigen::Quaterniond(pose.linear())), 1e-9);
}

TEST(IkTool, IkRoundTripsAndListsEveryBranchWithAll) {
  const ToolRun fk = run("fk --arm right -0.2 -0.6 -0.5 0.1 0.4 0.3");
  ASSERT_EQ(fk.exit_code, 0);
  const std::string pose = fk.out.substr(0, fk.out.find('\n'));
  const ToolRun best = run("ik --arm right " + pose + " --seed -0.2 -0.6 -0.5 0.1 0.4 0.3");
  ASSERT_EQ(best.exit_code, 0) << best.err;
  const std::vector<double> q = numbers(best.out);
  ASSERT_EQ(q.size(), 6u);
  const std::vector<double> expected = {-0.2, -0.6, -0.5, 0.1, 0.4, 0.3};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(q[i], expected[i], 1e-9);
  const ToolRun all = run("ik --arm right " + pose + " --all");
  ASSERT_EQ(all.exit_code, 0);
  EXPECT_GE(lines(all.out).size(), 1u);
  for (const std::string& line : lines(all.out)) EXPECT_EQ(numbers(line).size(), 6u);
}

TEST(IkTool, RefusalExitsTwoWithOneLineSayingWhy) {
  ToolRun r = run("ik --arm left 2 0 0 1 0 0 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  ASSERT_EQ(lines(r.err).size(), 1u);
  EXPECT_NE(r.err.find("unreachable"), std::string::npos) << r.err;
  r = run("ik --arm left nan 0 0 1 0 0 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not finite"), std::string::npos) << r.err;
  // The arm straight up: theta1 = pi on every branch.
  const ToolRun up = run("fk --arm left 0 3.141592653589793 0 0 0 0");
  r = run("ik --arm left " + up.out.substr(0, up.out.find('\n')));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("joint limits"), std::string::npos) << r.err;
}

TEST(IkTool, StdinModeAnswersEachRequestOnOneLine) {
  const ToolRun r = run("-",
                        "fk --arm left 0 0 0 0 0 0\n"
                        "ik --arm left 2 0 0 1 0 0 0\n"
                        "bogus\n"
                        "ik --arm left 0 0.38 -1.01 0 1 0 0 --all\n");
  // Every line is answered, and the exit code tells a script that some failed.
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("2 request(s) refused"), std::string::npos) << r.err;
  const std::vector<std::string> out = lines(r.out);
  ASSERT_EQ(out.size(), 4u) << r.out;
  EXPECT_EQ(numbers(out[0]).size(), 7u);
  EXPECT_EQ(out[1].rfind("error: unreachable", 0), 0u) << out[1];
  EXPECT_EQ(out[2].rfind("error: ", 0), 0u) << out[2];
  EXPECT_EQ(out[3].find("error"), std::string::npos) << out[3];
}

TEST(IkTool, StdinModeExitsZeroWhenEveryRequestIsAnswered) {
  const ToolRun r = run("-", "fk --arm left 0 0 0 0 0 0\n\nfk --arm right 0 0 0 0 0 0\n");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(lines(r.out).size(), 2u) << r.out;
}

TEST(IkTool, ConfigOptionSelectsTheDescription) {
  const ToolRun ok =
      run("--config " + std::string(ARDOP_ROBOT_DESCRIPTION) + " fk --arm left 0 0 0 0 0 0");
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  const ToolRun missing = run("--config /nonexistent/robot.yaml fk --arm left 0 0 0 0 0 0");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("/nonexistent/robot.yaml"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace ardop::motion
