// The servo board as ardop-sim impersonates it, in simulated time. Two
// implementations behind one interface:
//  - LogicBoard runs firmware/logic (the board logic the firmware itself runs,
//    with the shared codec) compiled for the host, with the limits compiled
//    into the firmware (ardop_limits.h from the same description), so arming,
//    clamping, slew, watchdog, NACKs and counters behave like the firmware's;
//  - FirmwareBoard runs the real firmware .elf under simavr (SimulatedBoard)
//    and measures the pulse width on every servo pin (on_pulse).
// Both take host bytes with write(), give the board's bytes with read(), and
// advance with advance_to(t_s); pulse_us(channel) is the pulse the servo
// currently gets (0 = none: the servo goes limp). No I/O here: the pty is
// the caller's (PtyPort).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace ardop::sim {

constexpr int kBoardChannels = 16;

class BoardLink {
 public:
  virtual ~BoardLink() = default;
  // Bytes from the host at the current board time.
  virtual void write(const uint8_t* data, size_t size) = 0;
  // Every byte the board sent since the last call.
  virtual std::vector<uint8_t> read() = 0;
  // Runs the board up to simulated time t_s (from its reset); earlier times do nothing.
  virtual void advance_to(double t_s) = 0;
  virtual double now_s() const = 0;
  // Pulse width the servo on this channel currently receives, us; 0 = none.
  double pulse_us(int channel) const { return pulse_us_[channel]; }
  // Completed servo periods (LogicBoard) or pulses seen on channel 0 (FirmwareBoard).
  int64_t periods() const { return periods_; }

 protected:
  std::array<double, kBoardChannels> pulse_us_{};
  int64_t periods_ = 0;
};

// The host build of firmware/logic.
std::unique_ptr<BoardLink> make_logic_board();
// The real firmware under simavr; throws std::runtime_error naming the file.
std::unique_ptr<BoardLink> make_firmware_board(const std::string& elf_path);
// The firmware this tree builds, "" if simavr is not available.
std::string default_firmware_elf_path();

}  // namespace ardop::sim
