// The serial port's reader thread. See serial_reader.hpp.
#include "ardop/controller/serial_reader.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "ardop/runtime/clock.hpp"

namespace ardop::controller {

SerialReader::SerialReader() {
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw std::runtime_error(std::string("eventfd: ") + std::strerror(errno));
  thread_ = std::thread([this] { run(); });
  // Named, so tools and tests can find it (top -H, /proc/PID/task/*/comm).
  pthread_setname_np(thread_.native_handle(), "serial-reader");
}

SerialReader::~SerialReader() {
  stop_ = true;
  thread_.join();
  {
    std::lock_guard<std::mutex> lock(attach_mutex_);
    if (pending_ && pending_fd_ >= 0) close(pending_fd_);
  }
  close(wake_fd_);
}

void SerialReader::attach(int fd) {
  const int copy = fd >= 0 ? fcntl(fd, F_DUPFD_CLOEXEC, 0) : -1;
  std::lock_guard<std::mutex> lock(attach_mutex_);
  if (pending_ && pending_fd_ >= 0) close(pending_fd_);
  pending_fd_ = copy;
  pending_ = true;
  generation_.fetch_add(1);
  error_taken_ = false;
}

bool SerialReader::pop(Chunk* out) {
  const uint32_t generation = generation_.load();
  for (;;) {
    const uint32_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) {
      uint64_t count = 0;
      [[maybe_unused]] const ssize_t n = read(wake_fd_, &count, sizeof count);
      // A chunk pushed between the check and the read must not be left unsignalled.
      if (tail != head_.load(std::memory_order_acquire)) continue;
      return false;
    }
    const Chunk& chunk = ring_[tail % kChunks];
    const bool current = chunk.generation == generation;
    if (current) *out = chunk;
    tail_.store(tail + 1, std::memory_order_release);
    if (current) return true;
  }
}

bool SerialReader::set_fifo_priority(int priority) {
  sched_param param{};
  param.sched_priority = priority;
  return pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &param) == 0;
}

bool SerialReader::take_error() {
  if (error_generation_.load() != generation_.load() || error_taken_) return false;
  error_taken_ = true;
  return true;
}

void SerialReader::run() {
  int fd = -1;
  uint32_t generation = 0;
  auto signal = [this] {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = write(wake_fd_, &one, sizeof one);
  };
  while (!stop_) {
    {
      std::lock_guard<std::mutex> lock(attach_mutex_);
      if (pending_) {
        if (fd >= 0) close(fd);
        fd = pending_fd_;
        pending_fd_ = -1;
        pending_ = false;
        generation = generation_.load();
      }
    }
    if (fd < 0) {
      poll(nullptr, 0, 5);  // nothing attached: look again shortly
      continue;
    }
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;  // 100 ms: notice attach() and stop
    const uint32_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= static_cast<uint32_t>(kChunks)) {
      // Full: drop the oldest bytes of the line rather than block the port.
      uint8_t discard[kChunkBytes];
      if (read(fd, discard, sizeof discard) > 0) overflows_.fetch_add(1);
      signal();
      continue;
    }
    Chunk& chunk = ring_[head % kChunks];
    const ssize_t n = read(fd, chunk.bytes, sizeof chunk.bytes);
    if (n > 0) {
      chunk.arrival_mono_ns = runtime::monotonic_ns();
      chunk.generation = generation;
      chunk.size = static_cast<uint16_t>(n);
      head_.store(head + 1, std::memory_order_release);
      signal();
    } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
      // End of file or an error such as EIO: the other side is gone.
      error_generation_ = generation;
      close(fd);
      fd = -1;
      signal();
    }
  }
  if (fd >= 0) close(fd);
}

}  // namespace ardop::controller
