// LogicBoard: firmware/logic on the host, stepped in simulated milliseconds the
// way firmware/avr/main.c steps it (bytes handled as they arrive, the link
// watchdog polled every millisecond, one ardop_board_period per servo period).
#include <algorithm>
#include <cmath>

#include "ardop/board_logic.h"
#include "ardop/sim/board_link.hpp"
#include "ardop_limits.h"

namespace ardop::sim {
namespace {

constexpr double kTicksPerUs = 2.0;  // the logic's pulses are in 0.5 us timer ticks
// The firmware's servo period, from the limits compiled into it.
constexpr double kPeriodS = ARDOP_LIMITS_PERIOD_TICKS / kTicksPerUs * 1e-6;
// Battery voltage the simulated supply reads, mV (a charged 3S pack).
constexpr uint16_t kSupplyMv = 12000;

const ardop_board_config_t kConfig = {ARDOP_LIMITS_MIN_TICKS,   ARDOP_LIMITS_MAX_TICKS,
                                      ARDOP_LIMITS_HOME_TICKS,  ARDOP_LIMITS_SLEW_TICKS,
                                      ARDOP_LIMITS_WATCHDOG_MS, ARDOP_LIMITS_BUILD_ID};

class LogicBoard : public BoardLink {
 public:
  LogicBoard() {
    ardop_board_init(&board_, &kConfig, false, 0);
    ardop_board_set_supply_mv(&board_, kSupplyMv);
  }

  void write(const uint8_t* data, size_t size) override {
    const uint32_t ms = now_ms();
    for (size_t i = 0; i < size; ++i) {
      ardop_frame_t reply;
      if (ardop_board_receive(&board_, data[i], ms, &reply)) {
        uint8_t encoded[ARDOP_MAX_ENCODED];
        const size_t n = ardop_encode(&reply, encoded, sizeof(encoded));
        output_.insert(output_.end(), encoded, encoded + n);
      }
    }
  }

  std::vector<uint8_t> read() override {
    std::vector<uint8_t> out;
    out.swap(output_);
    return out;
  }

  void advance_to(double t_s) override {
    while (now_s_ + 1e-3 <= t_s + 1e-12) {
      now_s_ += 1e-3;
      ms_ += 1;
      ardop_board_poll(&board_, now_ms());
      if (now_s_ + 1e-9 >= next_period_s_) {
        next_period_s_ += kPeriodS;
        ardop_board_period(&board_);
        ++periods_;
        const bool on = ardop_board_outputs_on(&board_);
        for (int ch = 0; ch < kBoardChannels; ++ch) {
          pulse_us_[ch] = on ? board_.shown_half_us[ch] / kTicksPerUs : 0.0;
        }
      }
    }
  }

  double now_s() const override { return now_s_; }

 private:
  uint32_t now_ms() const { return ms_; }

  ardop_board_t board_{};
  std::vector<uint8_t> output_;
  double now_s_ = 0.0;
  uint32_t ms_ = 0;
  double next_period_s_ = kPeriodS;
};

}  // namespace

std::unique_ptr<BoardLink> make_logic_board() {
  return std::make_unique<LogicBoard>();
}

}  // namespace ardop::sim
