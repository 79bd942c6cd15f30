// Launch profiles: the shipped profiles parse, every key is validated with a
// message naming the file and key, --only selects by name or binary, and
// ${...} variables expand or are refused.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "ardop/launch/profile.hpp"

namespace {

using namespace ardop::launch;

std::string read_source_file(const std::string& relative) {
  std::ifstream file(std::string(ARDOP_SOURCE_DIR) + "/" + relative);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

std::string error_of(const std::string& yaml) {
  try {
    parse_profile(yaml, "p.yaml", "p");
  } catch (const ProfileError& e) {
    return e.what();
  }
  return "";
}

TEST(LaunchProfile, ShippedProfilesParseAndNeverRestartTheControllerBlindly) {
  for (const char* name : {"sim", "robot", "motion", "board"}) {
    const std::string path = std::string("config/launch/") + name + ".yaml";
    const Profile profile = parse_profile(read_source_file(path), path, name);
    EXPECT_FALSE(profile.processes.empty()) << name;
    EXPECT_TRUE(profile.record) << name;
    for (const auto& spec : profile.processes) {
      if (spec.binary == "ardop-controller") {
        EXPECT_TRUE(spec.restart == RestartPolicy::kManual || spec.restart == RestartPolicy::kNever)
            << name << ": the controller must come back disarmed, by hand";
      }
    }
  }
}

TEST(LaunchProfile, ReadsEveryKey) {
  const Profile profile = parse_profile(R"(
description: test
record: false
processes:
  - name: sim
    binary: ardop-sim
    args: [--pty-link, "${run_dir}/servo.pty"]
    restart: never
    ready: "file:${run_dir}/servo.pty"
    ready_timeout_s: 3
  - name: view
    binary: ardop-view
    optional: true
    restart: always
    ready: heartbeat
    backoff_initial_s: 0.25
    backoff_max_s: 4
    healthy_after_s: 20
    stop_timeout_s: 1.5
)",
                                        "p.yaml", "p");
  EXPECT_EQ(profile.name, "p");
  EXPECT_FALSE(profile.record);
  ASSERT_EQ(profile.processes.size(), 2u);
  const auto& sim = profile.processes[0];
  EXPECT_EQ(sim.args, (std::vector<std::string>{"--pty-link", "${run_dir}/servo.pty"}));
  EXPECT_EQ(sim.restart, RestartPolicy::kNever);
  EXPECT_EQ(sim.ready, Readiness::kFile);
  EXPECT_EQ(sim.ready_file, "${run_dir}/servo.pty");
  EXPECT_DOUBLE_EQ(sim.ready_timeout_s, 3);
  EXPECT_FALSE(sim.optional);
  const auto& view = profile.processes[1];
  EXPECT_TRUE(view.optional);
  EXPECT_EQ(view.restart, RestartPolicy::kAlways);
  EXPECT_EQ(view.ready, Readiness::kHeartbeat);
  EXPECT_DOUBLE_EQ(view.backoff.initial_s, 0.25);
  EXPECT_DOUBLE_EQ(view.backoff.max_s, 4);
  EXPECT_DOUBLE_EQ(view.backoff.healthy_after_s, 20);
  EXPECT_DOUBLE_EQ(view.stop_timeout_s, 1.5);
}

TEST(LaunchProfile, DefaultsAreOnFailureWithHalfSecondBackoff) {
  const Profile profile =
      parse_profile("processes:\n  - {name: motion, binary: ardop-motion}\n", "p.yaml", "p");
  ASSERT_EQ(profile.processes.size(), 1u);
  EXPECT_EQ(profile.processes[0].restart, RestartPolicy::kOnFailure);
  EXPECT_DOUBLE_EQ(profile.processes[0].backoff.initial_s, 0.5);
  EXPECT_EQ(profile.processes[0].ready, Readiness::kNone);
  EXPECT_TRUE(parse_profile("", "p.yaml", "p").processes.empty());
}

TEST(LaunchProfile, BadEntriesNameFileAndKey) {
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b, restart: sometimes}")
                .find("p.yaml: processes.a.restart: 'sometimes' is not a policy"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b, restrat: never}")
                .find("p.yaml: processes[0].restrat: unknown key"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b}\n  - {name: a, binary: c}")
                .find("'a' is used twice"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {binary: b}").find("processes[0].name: missing"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a}").find("processes[0].binary: missing"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: 'a b', binary: c}").find("must be letters"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b, backoff_initial_s: -1}")
                .find("processes.a.backoff_initial_s: must be > 0 s"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b, backoff_max_s: nan}").find("> 0 s"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b, backoff_initial_s: 5, backoff_max_s: 1}")
                .find("must be >= backoff_initial_s"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b, optional: maybe}")
                .find("must be true or false"),
            std::string::npos);
  EXPECT_NE(error_of("processes:\n  - {name: a, binary: b, ready: soon}")
                .find("is not none, heartbeat or file:PATH"),
            std::string::npos);
  EXPECT_NE(error_of("processes: [").find("p.yaml: not valid YAML"), std::string::npos);
  EXPECT_NE(error_of("processes: 3").find("processes: must be a list"), std::string::npos);
}

TEST(LaunchProfile, OnlySelectsByNameOrBinaryInProfileOrder) {
  const Profile profile = parse_profile(
      "processes:\n  - {name: sim, binary: ardop-sim}\n  - {name: controller, binary: "
      "ardop-controller}\n  - {name: motion, binary: ardop-motion}\n",
      "p.yaml", "p");
  const Profile selected = select_processes(profile, {"motion", "ardop-sim"});
  ASSERT_EQ(selected.processes.size(), 2u);
  EXPECT_EQ(selected.processes[0].name, "sim");
  EXPECT_EQ(selected.processes[1].name, "motion");
  try {
    select_processes(profile, {"vision"});
    FAIL() << "an unknown name was accepted";
  } catch (const ProfileError& e) {
    EXPECT_NE(std::string(e.what()).find("--only vision: profile p has no such process (it has: "
                                         "sim (ardop-sim), controller (ardop-controller)"),
              std::string::npos)
        << e.what();
  }
}

TEST(LaunchProfile, VariablesExpandAndUnknownOnesAreRefused) {
  const std::vector<Variable> variables = {{"run_dir", "/logs/x"}, {"source_dir", "/src"}};
  EXPECT_EQ(expand_variables("${run_dir}/servo.pty", variables), "/logs/x/servo.pty");
  EXPECT_EQ(expand_variables("a${source_dir}b${run_dir}", variables), "a/srcb/logs/x");
  EXPECT_EQ(expand_variables("plain", variables), "plain");
  EXPECT_THROW(expand_variables("${home}/x", variables), ProfileError);
  EXPECT_THROW(expand_variables("${run_dir", variables), ProfileError);
}

TEST(LaunchProfile, FileArgumentsBecomeTheFilesFirstLine) {
  auto reader = [](const std::string& path, std::string* line) {
    if (path != "/run/servo.pty") return false;
    *line = "/dev/pts/7";
    return true;
  };
  EXPECT_EQ(resolve_argument("@file:/run/servo.pty", reader), "/dev/pts/7");
  EXPECT_EQ(resolve_argument("--port", reader), "--port");
  EXPECT_EQ(resolve_argument("x@file:/run/servo.pty", reader), "x@file:/run/servo.pty");
  try {
    resolve_argument("@file:/run/other", reader);
    FAIL() << "a missing file was accepted";
  } catch (const ProfileError& e) {
    EXPECT_NE(std::string(e.what()).find("/run/other is missing or empty"), std::string::npos);
  }
  auto empty = [](const std::string&, std::string* line) {
    line->clear();
    return true;
  };
  EXPECT_THROW(resolve_argument("@file:/run/servo.pty", empty), ProfileError);
}

}  // namespace
