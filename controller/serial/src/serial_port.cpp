// The termios and libserialport transports. See serial_port.hpp.
#include "ardop/controller/serial_port.hpp"

#include <fcntl.h>
#include <libserialport.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>

namespace ardop::controller {
namespace {

constexpr int kWriteWait_ms = 5;  // longest wait for room in the output buffer

speed_t termios_speed(int baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 500000:
      return B500000;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    default:
      return B0;
  }
}

class TermiosPort : public SerialPort {
 public:
  TermiosPort(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  ~TermiosPort() override { close(fd_); }
  bool write_all(const uint8_t* data, size_t size) override {
    size_t done = 0;
    while (done < size) {
      const ssize_t n = ::write(fd_, data + done, size - done);
      if (n > 0) {
        done += static_cast<size_t>(n);
        continue;
      }
      if (n < 0 && errno != EAGAIN && errno != EINTR) return false;
      pollfd p{fd_, POLLOUT, 0};
      if (poll(&p, 1, kWriteWait_ms) <= 0 || (p.revents & (POLLERR | POLLHUP))) return false;
    }
    return true;
  }
  int fd() const override { return fd_; }
  const std::string& path() const override { return path_; }
  const char* kind() const override { return "termios"; }

 private:
  int fd_;
  std::string path_;
};

class LibSerialPort : public SerialPort {
 public:
  LibSerialPort(sp_port* port, std::string path) : port_(port), path_(std::move(path)) {}
  ~LibSerialPort() override {
    sp_close(port_);
    sp_free_port(port_);
  }
  bool write_all(const uint8_t* data, size_t size) override {
    // Non-blocking writes and a bounded wait for room: libserialport's port
    // is a blocking descriptor, and a blocking write() waits inside the
    // kernel for the other side's room (measured 166 ms on the loaded
    // machine) whatever sp_blocking_write's timeout says.
    size_t done = 0;
    while (done < size) {
      const sp_return n = sp_nonblocking_write(port_, data + done, size - done);
      if (n < 0) return false;
      done += static_cast<size_t>(n);
      if (done == size) break;
      pollfd p{fd(), POLLOUT, 0};
      if (p.fd < 0 || poll(&p, 1, kWriteWait_ms) <= 0 || (p.revents & (POLLERR | POLLHUP))) {
        return false;
      }
    }
    return true;
  }
  int fd() const override {
    int fd = -1;
    return sp_get_port_handle(port_, &fd) == SP_OK ? fd : -1;
  }
  const std::string& path() const override { return path_; }
  const char* kind() const override { return "libserialport"; }

 private:
  sp_port* port_;
  std::string path_;
};

std::unique_ptr<SerialPort> open_termios(const std::string& path, int baud, std::string* error) {
  const speed_t speed = termios_speed(baud);
  if (speed == B0) {
    *error = "baud " + std::to_string(baud) + " is not a termios speed";
    return nullptr;
  }
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    *error = path + ": " + std::strerror(errno);
    return nullptr;
  }
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) {
    *error = path + ": not a terminal (" + std::strerror(errno) + ")";
    close(fd);
    return nullptr;
  }
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS);
  cfsetispeed(&tio, speed);
  cfsetospeed(&tio, speed);
  if (tcsetattr(fd, TCSANOW, &tio) != 0) {
    *error = path + ": cannot configure (" + std::strerror(errno) + ")";
    close(fd);
    return nullptr;
  }
  tcflush(fd, TCIOFLUSH);
  return std::make_unique<TermiosPort>(fd, path);
}

std::unique_ptr<SerialPort> open_libserialport(const std::string& path, int baud,
                                               std::string* error) {
  // libserialport looks the device up in sysfs by its /dev name: resolve a
  // symlink such as the udev rule's /dev/ardop-servo to /dev/ttyACM0 first.
  char resolved[PATH_MAX];
  if (realpath(path.c_str(), resolved) == nullptr) {
    *error = path + ": " + std::strerror(errno);
    return nullptr;
  }
  sp_port* port = nullptr;
  if (sp_get_port_by_name(resolved, &port) != SP_OK) {
    *error = path + " (" + resolved +
             "): libserialport does not know this device (not a serial port in sysfs; a "
             "pseudo-terminal needs --transport termios)";
    return nullptr;
  }
  const bool ok = sp_open(port, SP_MODE_READ_WRITE) == SP_OK;
  if (!ok || sp_set_baudrate(port, baud) != SP_OK || sp_set_bits(port, 8) != SP_OK ||
      sp_set_parity(port, SP_PARITY_NONE) != SP_OK || sp_set_stopbits(port, 1) != SP_OK ||
      sp_set_flowcontrol(port, SP_FLOWCONTROL_NONE) != SP_OK) {
    char* message = sp_last_error_message();
    *error = path + ": libserialport: " + (message ? message : "cannot open or configure");
    sp_free_error_message(message);
    if (ok) sp_close(port);
    sp_free_port(port);
    return nullptr;
  }
  sp_flush(port, SP_BUF_BOTH);
  return std::make_unique<LibSerialPort>(port, path);
}

}  // namespace

bool parse_transport(const std::string& text, Transport* out) {
  if (text == "auto")
    *out = Transport::kAuto;
  else if (text == "termios")
    *out = Transport::kTermios;
  else if (text == "libserialport")
    *out = Transport::kLibSerialPort;
  else
    return false;
  return true;
}

bool is_pseudo_terminal(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0 || !S_ISCHR(st.st_mode)) return false;
  const unsigned major_number = major(st.st_rdev);
  return major_number >= 136 && major_number <= 143;  // UNIX98 pty slaves
}

std::unique_ptr<SerialPort> open_serial_port(const std::string& path, int baud, Transport transport,
                                             std::string* error) {
  if (transport == Transport::kAuto) {
    transport = is_pseudo_terminal(path) ? Transport::kTermios : Transport::kLibSerialPort;
  }
  return transport == Transport::kTermios ? open_termios(path, baud, error)
                                          : open_libserialport(path, baud, error);
}

std::string find_board_port() {
  struct VidPid {
    int vid, pid;
  };
  static const VidPid kBoards[] = {
      {0x2341, 0x0010}, {0x2341, 0x0042}, {0x2A03, 0x0042}, {0x1A86, 0x7523}};
  sp_port** ports = nullptr;
  if (sp_list_ports(&ports) != SP_OK) return "";
  std::string found;
  for (int i = 0; ports[i] != nullptr && found.empty(); ++i) {
    if (sp_get_port_transport(ports[i]) != SP_TRANSPORT_USB) continue;
    int vid = 0, pid = 0;
    if (sp_get_port_usb_vid_pid(ports[i], &vid, &pid) != SP_OK) continue;
    for (const VidPid& board : kBoards) {
      if (vid == board.vid && pid == board.pid) found = sp_get_port_name(ports[i]);
    }
  }
  sp_free_port_list(ports);
  return found;
}

}  // namespace ardop::controller
