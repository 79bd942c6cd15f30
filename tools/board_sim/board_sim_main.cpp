// ardop-board-sim: runs the servo board's real firmware (.elf) on a simulated
// ATmega2560 (simavr, firmware/sim) paced to the wall clock, with its serial
// port bridged to a pseudo-terminal. The pty path is printed on stdout
// ("pty /dev/pts/N") and written to --pty-link FILE, so the controller opens
// it like the real board's port. Every servo pulse the firmware makes can be
// logged to --pulse-log FILE (CSV: board time, channel, width) for tests that
// check what the pins really did. The AVR runs on its own thread; the main
// thread is an ordinary bus process (heartbeat, signals).
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>
#include <vector>

#include "ardop/runtime/node.hpp"
#include "ardop/simulated_board.hpp"

namespace {

using ardop::firmware_sim::Pulse;
using ardop::firmware_sim::SimulatedBoard;
using ardop::runtime::CommandLine;
using ardop::runtime::Node;
using ardop::runtime::StartupError;

struct PulseRecord {
  int channel;
  Pulse pulse;
};

// Writes the text to path through a temporary file and rename, so a reader
// never sees it half written.
void write_atomically(const std::string& path, const std::string& text) {
  const std::string temporary = path + ".tmp." + std::to_string(getpid());
  {
    std::ofstream out(temporary, std::ios::trunc);
    out << text;
    if (!out) throw StartupError(temporary + ": cannot write the pty path");
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    throw StartupError(path + ": cannot write the pty path");
  }
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine cli("ardop-board-sim",
                  "The servo board's real firmware under simavr, its serial port on a "
                  "pseudo-terminal (path printed on stdout).");
  std::string elf_path = ardop::firmware_sim::default_firmware_elf();
  std::string pty_link;
  std::string pulse_log;
  double speed = 1.0;
  int supply_mv = 12000;
  cli.add_option("--firmware", &elf_path, "firmware .elf to run");
  cli.add_option("--pty-link", &pty_link, "file to write the pty path to");
  cli.add_option("--pulse-log", &pulse_log,
                 "CSV file of every servo pulse: board_time_s,channel,width_us");
  cli.add_option("--speed", &speed, "simulated seconds per wall-clock second");
  cli.add_option("--supply-mv", &supply_mv, "mV, battery voltage at the supply input");
  return ardop::runtime::run_process(cli, argc, argv, [&](Node& node) {
    if (!(speed > 0.0 && speed <= 100.0)) throw StartupError("--speed: 0 < speed <= 100");
    if (supply_mv < 0 || supply_mv > 30000) throw StartupError("--supply-mv: 0..30000");
    if (access(elf_path.c_str(), R_OK) != 0) {
      throw StartupError(elf_path +
                         ": no firmware to run (build it: cmake --build build "
                         "--target ardop_firmware, or pass --firmware)");
    }
    SimulatedBoard::Options options;
    options.elf_path = elf_path;
    options.supply_mv = static_cast<uint32_t>(supply_mv);
    SimulatedBoard board(options);
    const std::string pty = board.open_pty();

    std::ofstream pulses_out;
    if (!pulse_log.empty()) {
      pulses_out.open(pulse_log, std::ios::trunc);
      if (!pulses_out) throw StartupError(pulse_log + ": cannot write the pulse log");
      pulses_out << "board_time_s,channel,width_us\n";
    }
    std::mutex pulses_mutex;
    std::vector<PulseRecord> pending;  // filled on the AVR thread, written on the main one
    const double cycles_per_s = board.frequency_hz();
    if (pulses_out) {
      board.on_pulse([&](int channel, const Pulse& pulse) {
        std::lock_guard<std::mutex> lock(pulses_mutex);
        pending.push_back({channel, pulse});
      });
    }
    auto flush_pulses = [&] {
      std::vector<PulseRecord> batch;
      {
        std::lock_guard<std::mutex> lock(pulses_mutex);
        batch.swap(pending);
      }
      char line[96];
      for (const PulseRecord& record : batch) {
        std::snprintf(line, sizeof line, "%.6f,%d,%.3f\n",
                      static_cast<double>(record.pulse.rise_cycle) / cycles_per_s, record.channel,
                      record.pulse.width_cycles * 1e6 / cycles_per_s);
        pulses_out << line;
      }
      pulses_out.flush();
    };

    std::atomic<bool> stop{false};
    std::atomic<bool> crashed{false};
    std::thread avr([&] {
      board.run_realtime(stop, speed);
      if (!stop) crashed = true;
    });
    if (!pty_link.empty()) write_atomically(pty_link, pty + "\n");
    std::printf("pty %s\n", pty.c_str());
    std::fflush(stdout);
    ARDOP_LOG_INFO("firmware %s running on %s (speed %.2f)", elf_path.c_str(), pty.c_str(), speed);
    node.set_state(ardop::heartbeat_t::STATE_RUNNING, "firmware on " + pty);
    if (pulses_out) node.every(0.05, flush_pulses);
    node.every(0.1, [&] {
      if (crashed) {
        node.set_state(ardop::heartbeat_t::STATE_FAULT, "the simulated AVR stopped");
        ARDOP_LOG_ERROR("the simulated AVR stopped (firmware crashed)");
        node.stop();
      }
    });
    node.spin();
    stop = true;
    avr.join();
    if (pulses_out) flush_pulses();
    if (!pty_link.empty()) std::remove(pty_link.c_str());
    return crashed ? 1 : 0;
  });
}
