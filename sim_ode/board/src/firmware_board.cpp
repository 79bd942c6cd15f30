// FirmwareBoard: the real firmware under simavr. Servo pulses are measured on
// the pins (SimulatedBoard::on_pulse); a channel whose pin stays low for more
// than two servo periods is reported as having no pulse.
#include <cmath>
#include <stdexcept>

#include "ardop/sim/board_link.hpp"
#include "ardop/simulated_board.hpp"

namespace ardop::sim {
namespace {

// No pulse for this long (two 20 ms periods): the servo is unpowered.
constexpr double kPulseTimeoutS = 0.045;

class FirmwareBoard : public BoardLink {
 public:
  explicit FirmwareBoard(const std::string& elf) : board_(make_options(elf)) {
    board_.on_pulse([this](int channel, const firmware_sim::Pulse& pulse) {
      if (channel < 0 || channel >= kBoardChannels) return;
      const double hz = board_.frequency_hz();
      pulse_us_[channel] = pulse.width_cycles * 1e6 / hz;
      last_pulse_s_[channel] = static_cast<double>(pulse.rise_cycle + pulse.width_cycles) / hz;
      if (channel == 0) ++periods_;
    });
  }

  void write(const uint8_t* data, size_t size) override { board_.write(data, size); }
  std::vector<uint8_t> read() override { return board_.read(); }

  void advance_to(double t_s) override {
    const uint64_t target = static_cast<uint64_t>(std::llround(t_s * board_.frequency_hz()));
    if (target > board_.cycle()) board_.run_cycles(target - board_.cycle());
    if (board_.stopped()) throw std::runtime_error("the simulated firmware stopped (crashed)");
    const double now = board_.now_s();
    for (int ch = 0; ch < kBoardChannels; ++ch) {
      if (now - last_pulse_s_[ch] > kPulseTimeoutS && !board_.pin_high(ch)) pulse_us_[ch] = 0.0;
      board_.take_pulses(ch);  // on_pulse already saw them; keep the queue short
    }
  }

  double now_s() const override { return board_.now_s(); }

 private:
  static firmware_sim::SimulatedBoard::Options make_options(const std::string& elf) {
    firmware_sim::SimulatedBoard::Options options;
    options.elf_path = elf;
    return options;
  }

  firmware_sim::SimulatedBoard board_;
  std::array<double, kBoardChannels> last_pulse_s_{};
};

}  // namespace

std::unique_ptr<BoardLink> make_firmware_board(const std::string& elf_path) {
  return std::make_unique<FirmwareBoard>(elf_path);
}

std::string default_firmware_elf_path() {
  return firmware_sim::default_firmware_elf();
}

}  // namespace ardop::sim
