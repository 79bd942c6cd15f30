// The supervisor's decisions: which exits restart, the doubling backoff with
// its cap and reset after a healthy run, exit descriptions and status lines.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "ardop/launch/supervision.hpp"

namespace {

using namespace ardop::launch;

ExitStatus exited(int code) {
  return ExitStatus{false, code};
}
ExitStatus killed(int signal_number) {
  return ExitStatus{true, signal_number};
}

TEST(Supervision, PoliciesDecideWhatFollowsAnExit) {
  EXPECT_EQ(decide_after_exit(RestartPolicy::kOnFailure, exited(1)), AfterExit::kRestart);
  EXPECT_EQ(decide_after_exit(RestartPolicy::kOnFailure, killed(SIGKILL)), AfterExit::kRestart);
  EXPECT_EQ(decide_after_exit(RestartPolicy::kOnFailure, exited(0)), AfterExit::kLeaveDown);
  EXPECT_EQ(decide_after_exit(RestartPolicy::kAlways, exited(0)), AfterExit::kRestart);
  // The controller's policies: never restarted by the launcher, whatever the exit.
  for (const auto status : {exited(0), exited(1), killed(SIGSEGV)}) {
    EXPECT_EQ(decide_after_exit(RestartPolicy::kManual, status), AfterExit::kLeaveDown);
    EXPECT_EQ(decide_after_exit(RestartPolicy::kNever, status), AfterExit::kStopProfile);
  }
}

TEST(Supervision, BackoffDoublesToItsCapAndResetsAfterAHealthyRun) {
  Backoff params;
  params.initial_s = 0.5;
  params.max_s = 3.0;
  params.healthy_after_s = 10.0;
  RestartBackoff backoff(params);
  EXPECT_DOUBLE_EQ(backoff.delay_after_run(0.1), 0.5);
  EXPECT_DOUBLE_EQ(backoff.delay_after_run(0.1), 1.0);
  EXPECT_DOUBLE_EQ(backoff.delay_after_run(0.1), 2.0);
  EXPECT_DOUBLE_EQ(backoff.delay_after_run(0.1), 3.0);
  EXPECT_DOUBLE_EQ(backoff.delay_after_run(9.9), 3.0);
  EXPECT_DOUBLE_EQ(backoff.delay_after_run(10.0), 0.5);  // it had been running fine
  EXPECT_DOUBLE_EQ(backoff.delay_after_run(0.1), 1.0);
}

TEST(Supervision, ExitStatusFromRealChildren) {
  const pid_t child = fork();
  if (child == 0) _exit(3);
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_EQ(exit_status_from_wait(status).describe(), "exited with status 3");
  EXPECT_TRUE(exit_status_from_wait(status).failed());

  const pid_t sleeper = fork();
  if (sleeper == 0) {
    pause();
    _exit(0);
  }
  kill(sleeper, SIGKILL);
  waitpid(sleeper, &status, 0);
  EXPECT_EQ(exit_status_from_wait(status).describe(), "killed by signal 9 (SIGKILL)");
  EXPECT_FALSE(exited(0).failed());
}

TEST(Supervision, StatusLineShowsPhaseRestartsAndHeartbeat) {
  ProcessStatus status;
  status.name = "motion";
  status.phase = ProcessStatus::Phase::kRunning;
  status.pid = 1234;
  status.restarts = 2;
  status.heartbeat_age_s = 0.42;
  status.heartbeat_state = 1;
  status.heartbeat_text = "ready";
  EXPECT_EQ(
      format_status_line(status, 10),
      "motion      running     pid 1234     restarts 2  heartbeat 0.4 s ago: running (ready)");
  status.phase = ProcessStatus::Phase::kRestarting;
  status.restart_in_s = 1.5;
  status.last_exit = "killed by signal 9 (SIGKILL)";
  status.heartbeat_age_s = -1;
  EXPECT_EQ(format_status_line(status, 10),
            "motion      restarting  in  1.5 s    restarts 2  heartbeat none  last: killed by "
            "signal 9 (SIGKILL)");
  EXPECT_STREQ(heartbeat_state_name(4), "fault");
}

}  // namespace
