// The host end of the simulated serial line; see ardop/host_link.hpp.
#include "ardop/host_link.hpp"

#include <algorithm>
#include <cmath>

namespace ardop::firmware_sim {

HostLink::HostLink(SimulatedBoard& board) : board_(board) {
  ardop_decoder_init(&decoder_);
}

std::vector<uint8_t> HostLink::wire(const ardop_frame_t& frame) {
  std::vector<uint8_t> out(ARDOP_MAX_ENCODED);
  out.resize(ardop_encode(&frame, out.data(), out.size()));
  return out;
}

uint64_t HostLink::send(const ardop_frame_t& frame) {
  return send_bytes(wire(frame));
}

uint64_t HostLink::send_bytes(const std::vector<uint8_t>& bytes) {
  // The harness hands one byte to the UART per byte time, starting a byte time after
  // the write when the line is idle.
  const uint64_t start = std::max(line_free_at_, board_.cycle());
  line_free_at_ = start + bytes.size() * board_.byte_cycles();
  board_.write(bytes);
  return line_free_at_;
}

void HostLink::run(uint64_t cycles) {
  board_.run_cycles(cycles);
  for (uint8_t b : board_.read()) {
    ardop_frame_t f;
    if (ardop_decoder_push(&decoder_, b, &f) == ARDOP_DECODE_FRAME) replies_.push_back(f);
  }
}

std::vector<ardop_frame_t> HostLink::take_replies() {
  std::vector<ardop_frame_t> out;
  out.swap(replies_);
  return out;
}

std::optional<ardop_frame_t> HostLink::request(const ardop_frame_t& frame, double timeout_ms) {
  take_replies();
  const uint64_t sent = send(frame);
  const uint64_t deadline = sent + ms(timeout_ms);
  const uint64_t slice = ms(0.1);
  while (board_.cycle() < deadline) {
    run(slice);
    for (const ardop_frame_t& reply : take_replies()) {
      if (reply.seq == frame.seq) return reply;
    }
  }
  return std::nullopt;
}

std::optional<ardop_status_t> HostLink::status() {
  ardop_frame_t f;
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, next_seq(), &f);
  auto reply = request(f);
  ardop_status_t s;
  if (!reply || !ardop_unpack_status(&*reply, &s)) return std::nullopt;
  return s;
}

long HostLink::stream(const std::function<ardop_frame_t(long)>& make, uint64_t interval,
                      uint64_t duration) {
  const uint64_t start = board_.cycle();
  const uint64_t end = start + duration;
  const uint64_t slice = std::max<uint64_t>(board_.byte_cycles() * 4, 1);
  long sent = 0;
  uint64_t next_at = start;
  while (board_.cycle() < end) {
    if (interval == 0) {
      // Keep at least one frame queued, so the line is never idle.
      if (board_.pending_input() < ARDOP_MAX_ENCODED) send(make(sent++));
    } else {
      while (next_at <= board_.cycle() && next_at < end) {
        send(make(sent++));
        next_at += interval;
      }
    }
    uint64_t step = std::min(slice, end - board_.cycle());
    if (interval != 0 && next_at > board_.cycle() && next_at < end) {
      step = std::min(step, next_at - board_.cycle());
    }
    run(std::max<uint64_t>(step, 1));
  }
  return sent;
}

ardop_frame_t HostLink::set_targets(const std::vector<uint16_t>& targets, uint16_t max_step) {
  ardop_set_targets_t msg{};
  for (int ch = 0; ch < ARDOP_CHANNEL_COUNT && ch < static_cast<int>(targets.size()); ++ch) {
    msg.target_half_us[ch] = targets[ch];
  }
  msg.max_step_half_us = max_step;
  ardop_frame_t f;
  ardop_pack_set_targets(&msg, next_seq(), &f);
  return f;
}

ardop_frame_t HostLink::set_targets(uint16_t all, uint16_t max_step) {
  return set_targets(std::vector<uint16_t>(ARDOP_CHANNEL_COUNT, all), max_step);
}

ardop_frame_t HostLink::arm(bool on) {
  ardop_arm_t msg{static_cast<uint8_t>(on ? 1 : 0)};
  ardop_frame_t f;
  ardop_pack_arm(&msg, next_seq(), &f);
  return f;
}

ardop_frame_t HostLink::set_watchdog(uint16_t timeout_ms, uint8_t action) {
  ardop_set_watchdog_t msg{timeout_ms, action};
  ardop_frame_t f;
  ardop_pack_set_watchdog(&msg, next_seq(), &f);
  return f;
}

void HostLink::drop_pulses() {
  for (int ch = 0; ch < kChannelCount; ++ch) board_.take_pulses(ch);
}

PeriodCheck check_periods(const std::vector<Pulse>& pulses, uint64_t period_cycles,
                          double cycles_per_us) {
  PeriodCheck check;
  const double period = static_cast<double>(period_cycles);
  for (size_t i = 1; i < pulses.size(); ++i) {
    const double interval = static_cast<double>(pulses[i].rise_cycle - pulses[i - 1].rise_cycle);
    if (interval > 1.5 * period) {
      check.missing += std::lround(interval / period) - 1;
      continue;
    }
    ++check.periods;
    check.max_error_us = std::max(check.max_error_us, std::abs(interval - period) / cycles_per_us);
  }
  return check;
}

}  // namespace ardop::firmware_sim
