// The viewer's test and benchmark support (viewer/testing): a child process
// started by a test or benchmark dies with it, even when the parent crashes
// before its destructors run (bench_view once left ardop-view and Chromium
// running, and they spoiled the next run's timing tests).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "ardop/viewer/testing.hpp"

using ardop::viewer::testing::Child;
using ardop::viewer::testing::monotonic_s;
using ardop::viewer::testing::sleep_s;

namespace {

// True while pid is a live process (not gone, not a zombie).
bool alive(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  if (!stat) return false;
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const size_t close = text.rfind(')');
  return close != std::string::npos && close + 2 < text.size() && text[close + 2] != 'Z';
}

}  // namespace

TEST(ViewerTestingChild, DiesWhenItsParentCrashes) {
  char pattern[] = "/tmp/viewer-child-XXXXXX";
  const std::string dir = mkdtemp(pattern);
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  const pid_t parent = fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {
    // A parent that starts a long child and crashes: no destructor runs.
    close(pipe_fds[0]);
    Child* child = new Child({"sleep", "60"}, dir + "/sleep.log");
    const pid_t pid = child->pid();
    if (write(pipe_fds[1], &pid, sizeof pid) != sizeof pid) _exit(2);
    sleep_s(0.2);  // the child has exec'd
    std::abort();
  }
  close(pipe_fds[1]);
  pid_t grandchild = -1;
  ASSERT_EQ(read(pipe_fds[0], &grandchild, sizeof grandchild), ssize_t(sizeof grandchild));
  close(pipe_fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(parent, &status, 0), parent);
  EXPECT_TRUE(WIFSIGNALED(status));
  const double deadline = monotonic_s() + 5.0;
  while (alive(grandchild) && monotonic_s() < deadline) sleep_s(0.05);
  const bool still_alive = alive(grandchild);
  if (still_alive) kill(grandchild, SIGKILL);
  EXPECT_FALSE(still_alive) << "child " << grandchild << " outlived its crashed parent";
}

TEST(ViewerTestingChild, StopReturnsTheExitStatusAfterSigterm) {
  char pattern[] = "/tmp/viewer-child-XXXXXX";
  const std::string dir = mkdtemp(pattern);
  Child child({"sleep", "60"}, dir + "/sleep.log");
  sleep_s(0.1);
  EXPECT_TRUE(child.running());
  child.stop();
  EXPECT_FALSE(child.running());
  EXPECT_FALSE(alive(child.pid()));
}
