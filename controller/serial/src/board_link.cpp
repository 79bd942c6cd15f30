// The protocol session with the servo board. See board_link.hpp.
#include "ardop/controller/board_link.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ardop/runtime/clock.hpp"

namespace ardop::controller {
namespace {

constexpr const char* kUdevName = "/dev/ardop-servo";

std::string hex32(uint32_t value) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%08X", static_cast<unsigned>(value));
  return text;
}

}  // namespace

BoardLink::BoardLink(const BoardLinkOptions& options, EventLog log)
    : options_(options), log_(std::move(log)) {
  ardop_decoder_init(&decoder_);
}

void BoardLink::close_port() {
  reader_.attach(-1);
  port_.reset();
  phase_ = LinkPhase::kClosed;
  feedback_.link_up = false;
  for (Pending& p : pending_) p.used = false;
}

void BoardLink::lost(const std::string& why) {
  ++stats_.port_errors;
  log_(true, "serial link lost on " + port_path_ + ": " + why + "; reconnecting");
  close_port();
}

void BoardLink::try_open(int64_t now_utime) {
  next_open_utime_ = now_utime + static_cast<int64_t>(options_.reconnect_interval_s * 1e6);
  std::string path = options_.port;
  if (path.empty() || path == "auto") {
    path = access(kUdevName, F_OK) == 0 ? kUdevName : find_board_port();
    if (path.empty()) {
      const std::string error = "no servo board found (no " + std::string(kUdevName) +
                                ", no Arduino Mega USB VID:PID); pass --port";
      if (error != last_open_error_) log_(true, error);
      last_open_error_ = error;
      return;
    }
  }
  std::string error;
  port_ = open_serial_port(path, options_.baud, options_.transport, &error);
  if (!port_) {
    if (error != last_open_error_) log_(true, "cannot open the servo board: " + error);
    last_open_error_ = error;
    return;
  }
  last_open_error_.clear();
  port_path_ = path;
  reader_.attach(port_->fd());
  if (opened_before_) ++stats_.reconnects;
  opened_before_ = true;
  ardop_decoder_init(&decoder_);
  decoder_errors_seen_ = 0;
  feedback_ = BoardFeedback{};
  answering_ = true;  // lock-step: a new session, whatever the last one learnt
  answers_within_tick_ = true;
  missed_tick_utime_ = -1;
  log_(false,
       "opened " + path + " (" + port_->kind() + ", " + std::to_string(options_.baud) + " baud)");
  const uint8_t flush = 0x00;  // ends whatever partial frame the board holds
  if (!port_->write_all(&flush, 1)) {
    lost("write failed");
    return;
  }
  phase_ = LinkPhase::kPinging;
  request(ARDOP_MSG_PING, now_utime);
}

bool BoardLink::write_frame(ardop_frame_t& frame, int64_t now_utime) {
  frame.seq = next_seq_++;
  if (next_seq_ == 0) next_seq_ = 1;
  uint8_t wire[ARDOP_MAX_ENCODED];
  const size_t size = ardop_encode(&frame, wire, sizeof wire);
  if (size == 0 || !port_->write_all(wire, size)) {
    lost("write failed");
    return false;
  }
  stats_.last_write_end_mono_ns = runtime::monotonic_ns();
  ++stats_.frames_sent;
  if (observer_) observer_(true, frame, now_utime);
  // Remember it; a full table drops the oldest (counted as unanswered).
  Pending* slot = nullptr;
  for (Pending& p : pending_) {
    if (!p.used) {
      slot = &p;
      break;
    }
  }
  if (slot == nullptr) {
    slot = &pending_[0];
    for (Pending& p : pending_) {
      if (p.sent_utime < slot->sent_utime) slot = &p;
    }
    ++stats_.reply_timeouts;
  }
  *slot = Pending{true, frame.seq, frame.type, now_utime, stats_.last_write_end_mono_ns};
  return true;
}

void BoardLink::request(uint8_t type, int64_t now_utime) {
  ardop_frame_t frame;
  ardop_pack_empty(type, 0, &frame);
  write_frame(frame, now_utime);
}

bool BoardLink::pending_type(uint8_t type) const {
  for (const Pending& p : pending_) {
    if (p.used && p.type == type) return true;
  }
  return false;
}

void BoardLink::ping(int64_t now_utime) {
  if (port_ && phase_ == LinkPhase::kUp) request(ARDOP_MSG_PING, now_utime);
}

void BoardLink::expire(int64_t now_utime) {
  const int64_t timeout_us = static_cast<int64_t>(options_.reply_timeout_s * 1e6);
  for (Pending& p : pending_) {
    if (p.used && now_utime - p.sent_utime > timeout_us) {
      p.used = false;
      ++stats_.reply_timeouts;
      last_miss_utime_ = now_utime;
    }
  }
}

void BoardLink::handle(const ardop_frame_t& frame, int64_t now_utime, int64_t arrival_mono_ns) {
  ++stats_.frames_received;
  // Lock-step bookkeeping: any frame, a late one too, shows the board answers.
  answering_ = true;
  if (answers_within_tick_ && missed_tick_utime_ >= 0) {
    // The board answered after a tick had waited for it in vain and its
    // SIM_SYNC let simulated time move on: it needs simulated time to answer
    // (or the process was starved beyond the wait; either way the tick-start
    // wait still has every reply in before the next step).
    answers_within_tick_ = false;
    log_(false,
         "lock-step: the board answers only as simulated time advances (the firmware under "
         "simavr?): its replies are awaited at the next tick, not within the tick");
  }
  Pending* request = nullptr;
  for (Pending& p : pending_) {
    if (p.used && p.seq == frame.seq) request = &p;
  }
  if (request == nullptr) {
    ++stats_.late_replies;
    return;
  }
  const uint8_t request_type = request->type;
  stats_.round_trip_s = static_cast<double>(arrival_mono_ns - request->sent_mono_ns) * 1e-9;
  request->used = false;

  if (frame.type == ARDOP_MSG_VERSION) {
    ardop_version_t version;
    if (!ardop_unpack_version(&frame, &version)) return;
    if (phase_ != LinkPhase::kPinging) return;  // a measurement ping
    if (version.protocol_version != ARDOP_PROTOCOL_VERSION ||
        version.channel_count != ARDOP_CHANNEL_COUNT) {
      wrong_firmware_text_ = "firmware speaks protocol " +
                             std::to_string(version.protocol_version) + " with " +
                             std::to_string(version.channel_count) + " channels; expected " +
                             std::to_string(ARDOP_PROTOCOL_VERSION) + " and 16";
      phase_ = LinkPhase::kWrongFirmware;
      log_(true, wrong_firmware_text_ + ": not arming");
      return;
    }
    if (version.build_id != options_.expected_build_id) {
      const std::string text = "firmware build id " + hex32(version.build_id) +
                               " differs from this tree's " + hex32(options_.expected_build_id) +
                               " (flash it: firmware/flash.sh)";
      if (options_.check_build_id) {
        wrong_firmware_text_ = text;
        phase_ = LinkPhase::kWrongFirmware;
        log_(true, text + ": not arming");
        return;
      }
      log_(true, text + ": accepted (--any-firmware)");
    }
    phase_ = LinkPhase::kConfiguring;
    send_watchdog(now_utime);
    return;
  }
  if (frame.type == ARDOP_MSG_NACK) {
    ardop_nack_t nack;
    if (!ardop_unpack_nack(&frame, &nack)) return;
    ++stats_.nacks;
    char text[96];
    std::snprintf(text, sizeof text, "board NACKed request type 0x%02X: code %u",
                  nack.rejected_type, nack.code);
    nack_text_ = text;
    nack_new_ = true;
    return;
  }
  if (frame.type == ARDOP_MSG_STATUS) {
    ardop_status_t status;
    if (!ardop_unpack_status(&frame, &status)) return;
    feedback_.status_valid = true;
    feedback_.status_utime = now_utime;
    for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i)
      feedback_.pulse_half_us[i] = status.pulse_half_us[i];
    feedback_.flags = status.flags;
    feedback_.supply_mv = status.supply_mv;
    stats_.board_watchdog_trips = status.watchdog_trips;
    stats_.board_clamped = status.clamped;
    if (phase_ == LinkPhase::kConfiguring && request_type == ARDOP_MSG_SET_WATCHDOG) {
      phase_ = LinkPhase::kUp;
      log_(false, "servo board link up on " + port_path_);
    }
  }
}

void BoardLink::consume(const uint8_t* bytes, long count, int64_t now_utime,
                        int64_t arrival_mono_ns) {
  for (long i = 0; i < count; ++i) {
    ardop_frame_t frame;
    const ardop_decode_result_t result = ardop_decoder_push(&decoder_, bytes[i], &frame);
    if (result == ARDOP_DECODE_FRAME) {
      if (observer_) observer_(false, frame, now_utime);
      handle(frame, now_utime, arrival_mono_ns);
      if (!port_) return;
    } else if (result != ARDOP_DECODE_PENDING) {
      ++stats_.frame_errors;
    }
  }
}

void BoardLink::read_available(int64_t now_utime) {
  // What the reader thread read (bounded per call; the rest stays signalled).
  // Always taken, so the wake descriptor is cleared: after a loss (or with no
  // port) the rest belongs to the old port and is dropped.
  for (int n = 0; n < SerialReader::kChunks && reader_.pop(&chunk_); ++n) {
    if (port_) consume(chunk_.bytes, chunk_.size, now_utime, chunk_.arrival_mono_ns);
  }
  if (port_ && reader_.take_error()) {
    lost("the port closed");
    return;
  }
  stats_.reader_overflows = reader_.overflows();
  feedback_.link_up = port_ != nullptr && phase_ == LinkPhase::kUp;
}

void BoardLink::send_watchdog(int64_t now_utime) {
  ardop_set_watchdog_t watchdog{options_.watchdog_ms, ARDOP_WATCHDOG_HOLD};
  ardop_frame_t out;
  ardop_pack_set_watchdog(&watchdog, 0, &out);
  write_frame(out, now_utime);
}

void BoardLink::poll(int64_t now_utime) {
  if (!port_) {
    if (now_utime >= next_open_utime_) try_open(now_utime);
    feedback_.link_up = false;
    return;
  }
  read_available(now_utime);
  if (!port_) return;
  expire(now_utime);
  // Handshake requests are re-sent until answered.
  if (phase_ == LinkPhase::kPinging && !pending_type(ARDOP_MSG_PING)) {
    ++stats_.retries;
    request(ARDOP_MSG_PING, now_utime);
  } else if (phase_ == LinkPhase::kConfiguring && !pending_type(ARDOP_MSG_SET_WATCHDOG)) {
    ++stats_.retries;
    send_watchdog(now_utime);
  }
  feedback_.link_up = port_ != nullptr && phase_ == LinkPhase::kUp;
  stats_.missed_recently = last_miss_utime_ != 0 && now_utime - last_miss_utime_ < 1000000;
}

void BoardLink::send(const BoardCommand& command, int64_t now_utime) {
  if (!port_ || phase_ != LinkPhase::kUp) return;
  const bool board_armed = (feedback_.flags & ARDOP_STATUS_ARMED) != 0;
  if (command.armed != board_armed && !pending_type(ARDOP_MSG_ARM)) {
    ardop_arm_t arm{static_cast<uint8_t>(command.armed ? 1 : 0)};
    ardop_frame_t frame;
    ardop_pack_arm(&arm, 0, &frame);
    if (!write_frame(frame, now_utime)) return;
  }
  ardop_set_targets_t targets;
  for (int i = 0; i < ARDOP_CHANNEL_COUNT; ++i)
    targets.target_half_us[i] = command.target_half_us[i];
  targets.max_step_half_us = command.max_step_half_us;
  ardop_frame_t frame;
  ardop_pack_set_targets(&targets, 0, &frame);
  write_frame(frame, now_utime);
}

void BoardLink::wait_replies(double max_wait_s, int64_t now_utime) {
  const int64_t end = runtime::monotonic_ns() + static_cast<int64_t>(max_wait_s * 1e9);
  while (port_) {
    bool any = false;
    for (const Pending& p : pending_) any = any || p.used;
    if (!any) return;
    const int64_t left_ns = end - runtime::monotonic_ns();
    if (left_ns <= 0) return;
    pollfd p{reader_.wake_fd(), POLLIN, 0};
    const timespec wait{0, static_cast<long>(left_ns)};
    if (ppoll(&p, 1, &wait, nullptr) <= 0) return;
    read_available(now_utime);
  }
}

bool BoardLink::pending_sent_by(int64_t sent_by_utime) const {
  for (const Pending& p : pending_) {
    if (p.used && p.sent_utime <= sent_by_utime) return true;
  }
  return false;
}

BoardLink::WaitEnd BoardLink::await_replies(int64_t sent_by_utime, int64_t now_utime,
                                            int abort_fd) {
  read_available(now_utime);
  if (!port_ || !pending_sent_by(sent_by_utime)) return WaitEnd::kAnswered;
  ++stats_.lockstep_waits;
  // Waits in slices; a slice that lasted much longer than asked means this
  // thread did not run (the process stopped or starved), not that the board
  // was silent, so it counts only as twice the slice.
  constexpr int64_t kSlice_ns = 20000000;
  const int64_t limit_ns = std::llround(options_.lockstep_reply_wait_s * 1e9);
  const int64_t start_ns = runtime::monotonic_ns();
  int64_t counted_ns = 0, last_ns = start_ns;
  WaitEnd end = WaitEnd::kAnswered;
  while (port_ && pending_sent_by(sent_by_utime)) {
    if (counted_ns >= limit_ns) {
      end = WaitEnd::kTimedOut;
      break;
    }
    const int64_t slice_ns = std::min(kSlice_ns, limit_ns - counted_ns);
    pollfd fds[2] = {{reader_.wake_fd(), POLLIN, 0}, {abort_fd, POLLIN, 0}};
    const timespec slice{static_cast<time_t>(slice_ns / 1000000000),
                         static_cast<long>(slice_ns % 1000000000)};
    const int ready = ppoll(fds, abort_fd >= 0 ? 2 : 1, &slice, nullptr);
    const int64_t t_ns = runtime::monotonic_ns();
    counted_ns += std::min(t_ns - last_ns, 2 * slice_ns);
    last_ns = t_ns;
    if (ready > 0 && abort_fd >= 0 && fds[1].revents != 0) {
      end = WaitEnd::kAborted;
      break;
    }
    if (ready > 0) read_available(now_utime);
  }
  stats_.lockstep_wait_max_s =
      std::max(stats_.lockstep_wait_max_s, (runtime::monotonic_ns() - start_ns) * 1e-9);
  return port_ ? end : WaitEnd::kAnswered;
}

void BoardLink::note_lockstep_timeout(const char* whose, const char* then) {
  ++stats_.lockstep_wait_timeouts;
  char text[320];
  std::snprintf(text, sizeof text,
                "lock-step: no reply from the board to %s request within %.1f s of wall time; "
                "simulated time goes on (%s)",
                whose, options_.lockstep_reply_wait_s, then);
  log_(true, text);
}

void BoardLink::lockstep_before_tick(int64_t now_utime, int abort_fd) {
  // Only once the link is up: then every request was written in a tick,
  // before its SIM_SYNC, and the board has had a period of simulated time to
  // answer it. During the handshake a reply may need more (a booting AVR)
  // or a request may follow a reply between ticks; it is re-sent anyway.
  if (!port_ || !answering_ || phase_ != LinkPhase::kUp) return;
  if (await_replies(now_utime - 1, now_utime, abort_fd) == WaitEnd::kTimedOut) {
    answering_ = false;
    note_lockstep_timeout("an earlier tick's", "no further wait until the board answers");
  }
}

void BoardLink::lockstep_after_send(int64_t now_utime, int abort_fd) {
  if (!port_ || !answering_ || !answers_within_tick_ || missed_tick_utime_ >= 0) return;
  if (await_replies(now_utime, now_utime, abort_fd) == WaitEnd::kTimedOut) {
    missed_tick_utime_ = now_utime;
    note_lockstep_timeout("this tick's",
                          "replies are awaited at the next tick's start from now on");
  }
}

int BoardLink::input_fd() const {
  return reader_.wake_fd();
}

bool BoardLink::take_nack(std::string* text) {
  if (!nack_new_) return false;
  nack_new_ = false;
  *text = nack_text_;
  return true;
}

}  // namespace ardop::controller
