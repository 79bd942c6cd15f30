// The simavr harness: runs the real ATmega2560 firmware (.elf) on a simulated AVR and
// connects it to host code. The serial port is either driven directly (write/read
// bytes, in simulated time: tests, the benchmark, lock-step simulation) or bridged to a
// pseudo-terminal paced to wall-clock time, so the controller's serial bridge can open
// it like the real board's /dev/ttyACM0. Servo pins are watched through simavr's port
// IRQs and every pulse is stamped in CPU cycles.
//
// Not thread-safe: one thread owns a SimulatedBoard. Start-up errors throw
// std::runtime_error naming the file.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ardop/protocol.h"

namespace ardop::firmware_sim {

// The protocol's channel count: the one constant every part of the stack builds on.
constexpr int kChannelCount = ARDOP_CHANNEL_COUNT;

struct Pulse {
  uint64_t rise_cycle;    // CPU cycle of the rising edge
  uint32_t width_cycles;  // high time in CPU cycles (frequency_hz() / 1e6 per microsecond)
};

// The firmware built with this tree (build/firmware/ardop_firmware.elf).
std::string default_firmware_elf();

class SimulatedBoard {
 public:
  struct Options {
    std::string elf_path = default_firmware_elf();
    uint32_t supply_mv = 12000;  // battery voltage fed to the supply ADC pin
  };

  explicit SimulatedBoard(const Options& options);
  SimulatedBoard() : SimulatedBoard(Options{}) {}
  ~SimulatedBoard();
  SimulatedBoard(const SimulatedBoard&) = delete;
  SimulatedBoard& operator=(const SimulatedBoard&) = delete;

  // Serial port (USART0). Bytes written are delivered to the AVR one byte time apart
  // at the baud rate the firmware configured (10 bits per byte), as simulated time
  // passes.
  void write(const uint8_t* data, size_t size);
  void write(const std::vector<uint8_t>& bytes) { write(bytes.data(), bytes.size()); }
  // Every byte the firmware sent since the last call.
  std::vector<uint8_t> read();
  // Bytes written but not yet handed to the AVR's UART.
  size_t pending_input() const { return input_.size(); }
  // Time of one byte on the line (10 bits at the baud rate the firmware set), cycles.
  uint64_t byte_cycles() const;

  // Simulated time.
  void run_cycles(uint64_t cycles);
  void run_for(double seconds) { run_cycles(static_cast<uint64_t>(seconds * frequency_hz())); }
  uint64_t cycle() const;
  double now_s() const { return static_cast<double>(cycle()) / frequency_hz(); }
  uint32_t frequency_hz() const;
  // Cycles the CPU spent asleep since start: the firmware's idle time.
  uint64_t sleep_cycles() const { return sleep_cycles_; }
  // True once the firmware crashed or stopped (e.g. the AVR watchdog fired in a way
  // simavr does not reset from).
  bool stopped() const;
  // Resets of the simulated MCU since construction (the AVR watchdog's, for one): a
  // firmware that keeps its main loop never resets.
  int resets() const { return resets_; }

  // Servo pins: completed pulses since the last call, oldest first (at most the last
  // 4096 per channel are kept).
  std::vector<Pulse> take_pulses(int channel);
  bool pin_high(int channel) const { return pins_[channel].high; }

  void set_supply_mv(uint32_t supply_mv);

  // Fault injection for tests of the AVR watchdog: the CPU is sent into a tight loop
  // (an `rjmp .` of the firmware, interrupts off), as a firmware hung by a bug would be.
  // Returns false if the firmware has no such instruction.
  bool hang_cpu();

  // Pseudo-terminal bridge: creates a pty and returns the path of its slave side (a
  // unique /dev/pts/N, no fixed symlink). run_realtime() then moves bytes between it
  // and the UART while simulating in step with the wall clock, until `stop` is set.
  std::string open_pty();
  void run_realtime(const std::atomic<bool>& stop, double speed = 1.0);
  // One exchange between the pty and the UART without running the AVR, for callers
  // that run their own loop (run_cycles, then service_pty, and pace themselves).
  void service_pty();

  // Called for every completed pulse as it ends, on the thread that runs the AVR (the
  // simulator's way to drive its joints without polling take_pulses()).
  using PulseCallback = std::function<void(int channel, const Pulse& pulse)>;
  void on_pulse(PulseCallback callback) { pulse_callback_ = std::move(callback); }

  // Callbacks from simavr (public for the C trampolines only).
  void on_uart_output(uint8_t byte);
  void on_uart_xon();
  void on_uart_xoff() { uart_ready_ = false; }
  void on_pin(int channel, bool high);
  void on_sleep(uint64_t cycles) { sleep_cycles_ += cycles; }
  void on_reset();
  uint64_t feed_one_byte(uint64_t when);

 private:
  struct PinState {
    bool high = false;
    uint64_t rise_cycle = 0;
    std::deque<Pulse> pulses;
  };

  void pump_input();

  struct Sim;
  std::unique_ptr<Sim> sim_;
  std::deque<uint8_t> input_;
  std::vector<uint8_t> output_;
  bool uart_ready_ = true;
  bool feeding_ = false;
  uint64_t sleep_cycles_ = 0;
  uint64_t run_end_cycle_ = 0;  // end of the current run_cycles() slice
  int resets_ = 0;
  std::array<PinState, kChannelCount> pins_{};
  PulseCallback pulse_callback_;
  int pty_master_ = -1;
  int pty_slave_ = -1;
};

}  // namespace ardop::firmware_sim
