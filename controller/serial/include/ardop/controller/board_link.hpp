// The host side of firmware/PROTOCOL.md over a SerialPort, driven once per
// control tick and never blocking it:
//   read_available(now)  decodes the replies (ardop_protocol) that its
//               SerialReader thread has read; call it whenever input_fd() is
//               readable, so replies are handled when they arrive, not at the
//               next tick (round trips use the reader's arrival times). The
//               calling thread never reads or polls the tty itself (why:
//               serial_reader.hpp);
//   poll(now)   read_available(), then expires requests whose reply is late
//               (counted, retried), re-opens a lost port every
//               reconnect_interval;
//   send(cmd)   ARM when the board's arm state must change, then SET_TARGETS.
// The session: open, flush (0x00), PING -> VERSION (protocol version, channel
// count and build_id checked), SET_WATCHDOG (the description's link watchdog,
// HOLD) -> STATUS, then SET_TARGETS every tick with a STATUS per reply.
// Requests carry a fresh seq; a reply is matched to its request by seq (a
// reply to an expired request is counted as late and dropped). PING,
// SET_WATCHDOG and ARM are re-sent until answered; SET_TARGETS is not (the
// next tick sends newer targets). Port errors close the port: link down.
//
// Lock-step (ardop-sim --fast; the process's SIM_SYNC for a tick lets
// simulated time go on, so it stands still while the tick waits): the tick
// calls lockstep_before_tick() before poll() and lockstep_after_send() after
// send(), and these wait, in wall time, for the board's replies:
//   after_send: the replies to this tick's requests (the simulator's board
//     answers at once, at the tick's time, while it waits for SIM_SYNC);
//   before_tick: once the link is up, the replies to the earlier ticks'
//     requests (a board that needs simulated time to answer, the firmware
//     under simavr, has had a period of it).
// So the board's status is as fresh in simulated time as on an idle machine,
// however long the reader thread or the process was starved or stopped. Each
// wait ends at the latest after lockstep_reply_wait_s of wall time in which
// the waiting thread ran (time the process was stopped does not count); a
// wait that ends so is counted and logged, and the reply is then handled as
// on the wall clock (expired after reply_timeout_s of simulated time: a lost
// reply). After a timed-out after_send wait no after_send wait is made again
// in this port session (a frame from the board after it shows a board that
// answers only in simulated time, the firmware under simavr: logged once);
// after a timed-out before_tick wait no wait at all until the board answers
// again. So a silent board costs one or two waits, not one per tick.
// On the wall clock neither is called: the tick never waits for the board.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "ardop/controller/controller.hpp"
#include "ardop/controller/serial_port.hpp"
#include "ardop/controller/serial_reader.hpp"
#include "ardop/protocol.h"

namespace ardop::controller {

struct BoardLinkOptions {
  std::string port;  // path; "" or "auto": /dev/ardop-servo, else by VID:PID
  Transport transport = Transport::kAuto;
  int baud = 1000000;                  // bit/s, serial.baud of the description
  double reply_timeout_s = 0.02;       // s, a reply later than this counts as lost
  double reconnect_interval_s = 0.5;   // s between attempts to open a lost port
  uint16_t watchdog_ms = 100;          // board link watchdog (serial.link_watchdog)
  uint32_t expected_build_id = 0;      // firmware build id to expect
  bool check_build_id = true;          // false: any build id is accepted (logged)
  double lockstep_reply_wait_s = 2.0;  // s of wall time a lock-step tick waits for a reply
};

struct BoardLinkStats {
  int64_t frames_sent = 0;
  int64_t frames_received = 0;
  int64_t frame_errors = 0;    // host decoder: framing, oversize, length, CRC, type
  int64_t reply_timeouts = 0;  // requests unanswered within reply_timeout_s
  int64_t late_replies = 0;    // replies to an expired request, dropped
  int64_t retries = 0;         // PING / SET_WATCHDOG / ARM sent again
  int64_t nacks = 0;
  int64_t reconnects = 0;              // successful opens after the first
  int64_t port_errors = 0;             // read/write failures that closed the port
  int64_t board_watchdog_trips = 0;    // latest STATUS counter
  int64_t board_clamped = 0;           // latest STATUS counter
  double round_trip_s = 0;             // s, latest request-to-reply time
  int64_t last_write_end_mono_ns = 0;  // CLOCK_MONOTONIC when the last frame was written
  bool missed_recently = false;        // a reply was lost in the last second
  int64_t reader_overflows = 0;        // chunks the reader thread dropped (ring full)
  // Lock-step only (see above): ticks that waited for a reply, waits that
  // ended without it, and the longest wait (wall time, a stop included).
  int64_t lockstep_waits = 0;
  int64_t lockstep_wait_timeouts = 0;
  double lockstep_wait_max_s = 0;  // s
};

enum class LinkPhase { kClosed, kPinging, kConfiguring, kUp, kWrongFirmware };

class BoardLink {
 public:
  using EventLog = std::function<void(bool warning, const std::string& line)>;
  BoardLink(const BoardLinkOptions& options, EventLog log);

  void poll(int64_t now_utime);
  void read_available(int64_t now_utime);
  // Readable while received bytes wait for read_available() (an eventfd,
  // never the tty), to wait on between ticks.
  int input_fd() const;
  void send(const BoardCommand& command, int64_t now_utime);
  // Waits (poll() on the port, at most max_wait_s of wall time) until every
  // request sent is answered, handling the replies; now_utime stamps them.
  // For tools and the session end; the control tick never waits for a reply.
  void wait_replies(double max_wait_s, int64_t now_utime);
  // Lock-step ticks only (see the file comment); abort_fd (>= 0): a wait
  // also ends when it is readable (the node's stop descriptor).
  void lockstep_before_tick(int64_t now_utime, int abort_fd = -1);
  void lockstep_after_send(int64_t now_utime, int abort_fd = -1);
  // The board answers only as simulated time advances (learnt in lock-step).
  bool answers_in_simulated_time() const { return !answers_within_tick_; }
  // Sends PING (when the link is up) for round-trip measurements.
  void ping(int64_t now_utime);

  const BoardFeedback& feedback() const { return feedback_; }
  const BoardLinkStats& stats() const { return stats_; }
  LinkPhase phase() const { return phase_; }
  const std::string& port_path() const { return port_path_; }
  // The latest NACK's text, and whether one came since the last call.
  bool take_nack(std::string* text);
  // The firmware's build id did not match (arming must be refused).
  bool wrong_firmware() const { return phase_ == LinkPhase::kWrongFirmware; }
  const std::string& wrong_firmware_text() const { return wrong_firmware_text_; }
  // SCHED_FIFO at this priority for the reader thread (best effort; true if set).
  bool set_reader_priority(int priority) { return reader_.set_fifo_priority(priority); }
  // Closes the port (tests, shutdown): the board's watchdog takes over.
  void close_port();
  // Called with every frame written (sent = true, after the write) and every
  // frame decoded from the board (before it is handled), with the now_utime
  // of the call that wrote or read it: ardop-controller's --trace. Empty: none.
  using FrameObserver =
      std::function<void(bool sent, const ardop_frame_t& frame, int64_t now_utime)>;
  void set_frame_observer(FrameObserver observer) { observer_ = std::move(observer); }

 private:
  struct Pending {
    bool used = false;
    uint8_t seq = 0;
    uint8_t type = 0;
    int64_t sent_utime = 0;    // runtime clock
    int64_t sent_mono_ns = 0;  // CLOCK_MONOTONIC, for the round-trip time
  };
  void try_open(int64_t now_utime);
  void lost(const std::string& why);
  bool write_frame(ardop_frame_t& frame, int64_t now_utime);
  void request(uint8_t type, int64_t now_utime);  // PING / GET_STATUS by type
  void send_watchdog(int64_t now_utime);          // SET_WATCHDOG of the options
  // Decodes bytes, handling each frame; stops if the port is lost meanwhile.
  void consume(const uint8_t* bytes, long count, int64_t now_utime, int64_t arrival_mono_ns);
  void handle(const ardop_frame_t& frame, int64_t now_utime, int64_t arrival_mono_ns);
  void expire(int64_t now_utime);
  bool pending_type(uint8_t type) const;
  bool pending_sent_by(int64_t sent_by_utime) const;
  // Waits (lock-step) until no request sent at or before sent_by_utime is
  // pending (or the port is lost), lockstep_reply_wait_s passed or abort_fd woke it.
  enum class WaitEnd { kAnswered, kTimedOut, kAborted };
  WaitEnd await_replies(int64_t sent_by_utime, int64_t now_utime, int abort_fd);
  void note_lockstep_timeout(const char* whose, const char* then);

  BoardLinkOptions options_;
  EventLog log_;
  FrameObserver observer_;
  std::unique_ptr<SerialPort> port_;
  SerialReader reader_;
  SerialReader::Chunk chunk_;  // read_available()'s buffer
  std::string port_path_;
  LinkPhase phase_ = LinkPhase::kClosed;
  ardop_decoder_t decoder_{};
  uint16_t decoder_errors_seen_ = 0;
  BoardFeedback feedback_;
  BoardLinkStats stats_;
  std::array<Pending, 8> pending_{};
  uint8_t next_seq_ = 1;
  int64_t next_open_utime_ = 0;
  int64_t phase_sent_utime_ = 0;
  int64_t last_miss_utime_ = 0;
  bool opened_before_ = false;
  bool answering_ = true;            // lock-step: no before_tick wait timed out since a reply
  bool answers_within_tick_ = true;  // lock-step: replies come before SIM_SYNC
  int64_t missed_tick_utime_ = -1;   // lock-step: the tick whose after_send wait timed out
  bool nack_new_ = false;
  std::string nack_text_;
  std::string wrong_firmware_text_;
  std::string last_open_error_;
};

}  // namespace ardop::controller
