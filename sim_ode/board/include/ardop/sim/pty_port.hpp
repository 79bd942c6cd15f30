// The pseudo-terminal ardop-sim offers in place of the board's /dev/ttyACM0:
// raw mode, non-blocking master side. The slave side is kept open by the
// simulator too, so a client that closes and reopens the port (the
// controller's reconnect) finds it still there. Start-up errors throw
// std::runtime_error with the failing call.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ardop::sim {

class PtyPort {
 public:
  PtyPort();
  ~PtyPort();
  PtyPort(const PtyPort&) = delete;
  PtyPort& operator=(const PtyPort&) = delete;

  const std::string& path() const { return path_; }  // e.g. /dev/pts/7
  int master_fd() const { return master_; }
  // Everything the client wrote so far (non-blocking; empty if nothing).
  std::vector<uint8_t> read_available();
  // Writes to the client; bytes that do not fit the pty buffer are dropped and counted.
  void write(const std::vector<uint8_t>& bytes);
  int64_t dropped_bytes() const { return dropped_; }

 private:
  int master_ = -1;
  int slave_ = -1;
  std::string path_;
  int64_t dropped_ = 0;
};

// Writes `target` as a symbolic link at link_path (replacing an old link), so
// a client can be started with a fixed --port. Throws std::runtime_error.
void write_pty_link(const std::string& link_path, const std::string& target);

}  // namespace ardop::sim
