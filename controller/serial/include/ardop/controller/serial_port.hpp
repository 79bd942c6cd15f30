// Serial transports to the servo board, behind one interface: libserialport for
// real ports (the Mega's USB serial, found by USB VID/PID or the udev name
// /dev/ardop-servo) and plain termios for pseudo-terminals (ardop-board-sim),
// which libserialport 0.1.1 refuses. Both move the same bytes; the protocol is
// in BoardLink (board_link.hpp). write_all never waits long, so a control tick
// can call it; reading is done by BoardLink's SerialReader thread on fd()
// (serial_reader.hpp says why the control thread does not read the tty).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace ardop::controller {

class SerialPort {
 public:
  virtual ~SerialPort() = default;
  // Writes every byte (waiting at most a few ms for room); false: the port failed.
  virtual bool write_all(const uint8_t* data, size_t size) = 0;
  // The descriptor the reader thread reads (non-blocking), -1 if none.
  virtual int fd() const = 0;
  virtual const std::string& path() const = 0;
  virtual const char* kind() const = 0;  // "termios" or "libserialport"
};

enum class Transport { kAuto, kTermios, kLibSerialPort };
// "auto", "termios" or "libserialport"; false if the text is none of them.
bool parse_transport(const std::string& text, Transport* out);

// True if path names a pseudo-terminal slave (/dev/pts/N, by device number).
bool is_pseudo_terminal(const std::string& path);

// Opens and configures (8N1, raw, no flow control, baud) the port. kAuto picks
// termios for a pseudo-terminal and libserialport otherwise. nullptr and
// *error set on failure.
std::unique_ptr<SerialPort> open_serial_port(const std::string& path, int baud, Transport transport,
                                             std::string* error);

// The first USB serial port whose VID:PID is an Arduino Mega 2560 (2341:0010,
// 2341:0042, 2A03:0042) or a common clone (1A86:7523), or "" (libserialport's
// port list).
std::string find_board_port();

}  // namespace ardop::controller
