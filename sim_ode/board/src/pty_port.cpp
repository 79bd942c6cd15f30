// PtyPort: posix_openpt in raw mode, both sides held open.
#include "ardop/sim/pty_port.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace ardop::sim {
namespace {

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error("pty: " + what + ": " + std::strerror(errno));
}

}  // namespace

PtyPort::PtyPort() {
  master_ = posix_openpt(O_RDWR | O_NOCTTY);
  if (master_ < 0) fail("posix_openpt");
  if (grantpt(master_) != 0 || unlockpt(master_) != 0) fail("grantpt/unlockpt");
  const char* name = ptsname(master_);
  if (name == nullptr) fail("ptsname");
  path_ = name;
  slave_ = open(path_.c_str(), O_RDWR | O_NOCTTY);
  if (slave_ < 0) fail("open " + path_);
  termios tio{};
  if (tcgetattr(slave_, &tio) != 0) fail("tcgetattr");
  cfmakeraw(&tio);
  if (tcsetattr(slave_, TCSANOW, &tio) != 0) fail("tcsetattr");
  const int flags = fcntl(master_, F_GETFL);
  if (flags < 0 || fcntl(master_, F_SETFL, flags | O_NONBLOCK) != 0) fail("O_NONBLOCK");
}

PtyPort::~PtyPort() {
  if (slave_ >= 0) close(slave_);
  if (master_ >= 0) close(master_);
}

std::vector<uint8_t> PtyPort::read_available() {
  std::vector<uint8_t> bytes;
  uint8_t buffer[4096];
  for (;;) {
    const ssize_t n = ::read(master_, buffer, sizeof(buffer));
    if (n <= 0) break;  // EAGAIN: nothing more now
    bytes.insert(bytes.end(), buffer, buffer + n);
  }
  return bytes;
}

void PtyPort::write(const std::vector<uint8_t>& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_, bytes.data() + done, bytes.size() - done);
    if (n <= 0) break;
    done += static_cast<size_t>(n);
  }
  dropped_ += static_cast<int64_t>(bytes.size() - done);
}

void write_pty_link(const std::string& link_path, const std::string& target) {
  const std::string temp = link_path + ".tmp";
  ::unlink(temp.c_str());
  if (::symlink(target.c_str(), temp.c_str()) != 0 ||
      ::rename(temp.c_str(), link_path.c_str()) != 0) {
    throw std::runtime_error("--pty-link " + link_path + ": " + std::strerror(errno));
  }
}

}  // namespace ardop::sim
