// Reads a serial port on a thread of its own, so the control thread never
// makes a read() or poll() call on the tty. Why: Linux hands received tty
// bytes to the line discipline in a kernel worker (flush_to_ldisc); a read or
// poll that finds no input first waits for that worker
// (tty_buffer_flush_work), and on a loaded machine a starved worker stalled
// the SCHED_FIFO control loop by up to 0.4 s (measured on the pty of the
// simulated board, docs/performance.md; USB serial ports take the same path).
// Here the reader thread takes those waits; the control thread takes what it
// read, stamped with its arrival time, from a single-producer single-consumer
// ring, woken through an eventfd (never a tty). Nothing here allocates after
// construction.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>

namespace ardop::controller {

class SerialReader {
 public:
  static constexpr int kChunkBytes = 256;
  static constexpr int kChunks = 64;  // 16 KiB: 0.16 s of 1 Mbaud line rate
  struct Chunk {
    int64_t arrival_mono_ns = 0;  // CLOCK_MONOTONIC when read
    uint32_t generation = 0;      // of the attach() it was read under
    uint16_t size = 0;
    uint8_t bytes[kChunkBytes];
  };

  SerialReader();   // starts the thread (nothing attached)
  ~SerialReader();  // stops it, closes its descriptor
  SerialReader(const SerialReader&) = delete;
  SerialReader& operator=(const SerialReader&) = delete;

  // From now on reads a duplicate of fd (-1: nothing); what was read from the
  // previous one is discarded. Control thread only.
  void attach(int fd);
  // Readable while chunks wait (for ControlLoop inputs and poll()).
  int wake_fd() const { return wake_fd_; }
  // The oldest chunk read from the attached port; false if none. Clears the
  // wake descriptor when it returns false. Control thread only.
  bool pop(Chunk* out);
  // The attached port reported end of file or an error (once per attach).
  bool take_error();
  // SCHED_FIFO at this priority for the reader thread (best effort): it
  // must not be starved by the load the control loop is protected from.
  bool set_fifo_priority(int priority);
  // Chunks dropped because the ring was full.
  int64_t overflows() const { return overflows_.load(); }

 private:
  void run();

  int wake_fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex attach_mutex_;  // pending_fd_ / generation_ handover (rare)
  int pending_fd_ = -1;
  bool pending_ = false;
  std::atomic<uint32_t> generation_{0};
  std::atomic<uint32_t> error_generation_{0};
  std::atomic<bool> error_taken_{false};
  std::array<Chunk, kChunks> ring_{};
  std::atomic<uint32_t> head_{0};  // next slot the thread writes
  std::atomic<uint32_t> tail_{0};  // next slot the control thread reads
  std::atomic<int64_t> overflows_{0};
};

}  // namespace ardop::controller
