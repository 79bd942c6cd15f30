// The serial port's reader thread on a real pseudo-terminal: bytes written by
// the other side come out in order with their arrival time and make the wake
// descriptor readable; a re-attach discards what the old port left; the other
// side going away is reported once.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <string>

#include "ardop/controller/serial_reader.hpp"
#include "ardop/runtime/clock.hpp"

namespace {

using ardop::controller::SerialReader;

struct Pty {
  int master = -1, slave = -1;
  Pty() {
    master = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    grantpt(master);
    unlockpt(master);
    slave = ::open(ptsname(master), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    termios tio{};
    tcgetattr(slave, &tio);
    cfmakeraw(&tio);
    tcsetattr(slave, TCSANOW, &tio);
  }
  ~Pty() {
    if (master >= 0) close(master);
    if (slave >= 0) close(slave);
  }
};

bool wait_readable(int fd, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  return poll(&p, 1, timeout_ms) > 0;
}

// Everything popped until `size` bytes came or 5 s passed.
std::string take(SerialReader& reader, size_t size, int64_t* first_arrival_ns = nullptr) {
  std::string got;
  SerialReader::Chunk chunk;
  const int64_t end = ardop::runtime::monotonic_ns() + 5000000000LL;
  while (got.size() < size && ardop::runtime::monotonic_ns() < end) {
    if (!wait_readable(reader.wake_fd(), 100)) continue;
    while (reader.pop(&chunk)) {
      if (got.empty() && first_arrival_ns) *first_arrival_ns = chunk.arrival_mono_ns;
      got.append(reinterpret_cast<const char*>(chunk.bytes), chunk.size);
    }
  }
  return got;
}

TEST(SerialReader, DeliversBytesInOrderWithTheirArrivalTime) {
  Pty pty;
  SerialReader reader;
  reader.attach(pty.slave);
  const int64_t before = ardop::runtime::monotonic_ns();
  std::string sent;
  for (int i = 0; i < 3000; ++i) sent.push_back(static_cast<char>(i * 7));
  ASSERT_EQ(write(pty.master, sent.data(), sent.size()), static_cast<ssize_t>(sent.size()));
  int64_t arrival = 0;
  EXPECT_EQ(take(reader, sent.size(), &arrival), sent);
  EXPECT_GE(arrival, before);
  EXPECT_LE(arrival, ardop::runtime::monotonic_ns());
  EXPECT_FALSE(reader.take_error());
  EXPECT_EQ(reader.overflows(), 0);
  // Drained: nothing left, the wake descriptor is clear.
  SerialReader::Chunk chunk;
  EXPECT_FALSE(reader.pop(&chunk));
  EXPECT_FALSE(wait_readable(reader.wake_fd(), 0));
}

TEST(SerialReader, ReattachDiscardsTheOldPortsBytes) {
  Pty old_port, new_port;
  SerialReader reader;
  reader.attach(old_port.slave);
  ASSERT_EQ(write(old_port.master, "old", 3), 3);
  ASSERT_TRUE(wait_readable(reader.wake_fd(), 5000));  // read, not yet popped
  reader.attach(new_port.slave);
  ASSERT_EQ(write(new_port.master, "new", 3), 3);
  EXPECT_EQ(take(reader, 3), "new");
}

TEST(SerialReader, TheOtherSideGoingAwayIsReportedOnce) {
  Pty pty;
  SerialReader reader;
  reader.attach(pty.slave);
  close(pty.master);
  pty.master = -1;
  bool reported = false;
  for (int i = 0; i < 50 && !reported; ++i) {
    wait_readable(reader.wake_fd(), 100);
    SerialReader::Chunk chunk;
    while (reader.pop(&chunk)) {
    }
    reported = reader.take_error();
  }
  EXPECT_TRUE(reported);
  EXPECT_FALSE(reader.take_error());
  // A new port clears it.
  Pty next;
  reader.attach(next.slave);
  EXPECT_FALSE(reader.take_error());
}

}  // namespace
