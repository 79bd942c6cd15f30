// The host's end of a SimulatedBoard's serial line, in simulated time: encodes
// requests, decodes replies as the firmware sends them, and streams traffic the way a
// controller does (requests pipelined at a fixed rate without waiting for replies, or
// back to back at the line rate), plus the servo-pin analysis the tests and the
// benchmark share (period errors, missing periods). Everything is measured in
// simulated CPU cycles, so results do not depend on the machine's load.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "ardop/protocol.h"
#include "ardop/simulated_board.hpp"

namespace ardop::firmware_sim {

class HostLink {
 public:
  explicit HostLink(SimulatedBoard& board);

  SimulatedBoard& board() { return board_; }
  uint64_t cycles_per_ms() const { return board_.frequency_hz() / 1000; }
  uint64_t ms(double milliseconds) const {
    return static_cast<uint64_t>(milliseconds * board_.frequency_hz() / 1000.0);
  }

  // Encodes and queues a frame (after whatever is still queued). Returns the cycle at
  // which its last byte will have reached the board.
  uint64_t send(const ardop_frame_t& frame);
  uint64_t send_bytes(const std::vector<uint8_t>& bytes);
  static std::vector<uint8_t> wire(const ardop_frame_t& frame);

  // Runs the board for `cycles`, decoding every reply byte as it arrives.
  void run(uint64_t cycles);
  // Replies decoded since the last call, oldest first.
  std::vector<ardop_frame_t> take_replies();
  // Sends and runs until the reply with the frame's seq arrived, at most timeout_ms.
  std::optional<ardop_frame_t> request(const ardop_frame_t& frame, double timeout_ms = 20.0);
  // GET_STATUS; nullopt when unanswered.
  std::optional<ardop_status_t> status();
  // Reply bytes that did not make a valid frame (a torn or corrupted reply).
  const ardop_decoder_stats_t& reply_errors() const { return decoder_.stats; }

  // Full-duplex traffic for `duration` cycles: frame make(i) is queued every
  // `interval` cycles whatever the replies, or, with interval 0, back to back so the
  // line never idles. Returns the frames sent; their replies are in take_replies().
  long stream(const std::function<ardop_frame_t(long)>& make, uint64_t interval, uint64_t duration);

  uint8_t next_seq() { return seq_++; }
  ardop_frame_t set_targets(const std::vector<uint16_t>& targets, uint16_t max_step = 0);
  ardop_frame_t set_targets(uint16_t all, uint16_t max_step = 0);
  ardop_frame_t arm(bool on);
  ardop_frame_t set_watchdog(uint16_t timeout_ms, uint8_t action);
  void drop_pulses();

 private:
  SimulatedBoard& board_;
  ardop_decoder_t decoder_;
  std::vector<ardop_frame_t> replies_;
  uint64_t line_free_at_ = 0;  // cycle at which the queued bytes will all have gone out
  uint8_t seq_ = 1;
};

// Servo periods seen on one channel: consecutive rising edges compared with the
// nominal period. A gap of more than 1.5 periods counts as missing periods, not as a
// period error.
struct PeriodCheck {
  long periods = 0;         // intervals measured
  long missing = 0;         // nominal periods with no pulse
  double max_error_us = 0;  // largest |interval - period| among the measured ones
};
PeriodCheck check_periods(const std::vector<Pulse>& pulses, uint64_t period_cycles,
                          double cycles_per_us);

}  // namespace ardop::firmware_sim
