// Firmware figures measured on the real .elf under simavr (in simulated CPU cycles, so
// the numbers do not depend on this machine's load): flash and RAM use, pulse width
// and period accuracy, command-to-pulse latency, link watchdog reaction, maximum
// sustained command rate at 1,000,000 and 115200 baud and the CPU load at that rate.
// Usage: bench_firmware --out build/bench/firmware.json
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ardop/protocol.h"
#include "ardop/simulated_board.hpp"
#include "ardop_limits.h"

namespace {

using ardop::firmware_sim::Pulse;
using ardop::firmware_sim::SimulatedBoard;

constexpr double kCyclesPerUs = 16.0;
constexpr uint64_t kCyclesPerMs = 16000;
const uint16_t kMin[] = ARDOP_LIMITS_MIN_TICKS;
const uint16_t kMax[] = ARDOP_LIMITS_MAX_TICKS;

// Flash (.text + .data) and RAM (.data + .bss + .noinit) from the ELF32 section table.
struct Sizes {
  long flash = 0, ram = 0;
};

template <typename T>
T get(const std::string& b, size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

Sizes elf_sizes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Sizes s;
  if (b.size() < 52 ||
      b.compare(0, 4,
                "\x7f"
                "ELF") != 0 ||
      b[4] != 1)
    return s;
  const uint32_t shoff = get<uint32_t>(b, 32);
  const uint16_t shentsize = get<uint16_t>(b, 46), shnum = get<uint16_t>(b, 48),
                 shstrndx = get<uint16_t>(b, 50);
  const uint32_t strtab = get<uint32_t>(b, shoff + shstrndx * shentsize + 16);
  for (int i = 0; i < shnum; ++i) {
    const size_t h = shoff + static_cast<size_t>(i) * shentsize;
    const std::string name = b.c_str() + strtab + get<uint32_t>(b, h);
    const long size = get<uint32_t>(b, h + 20);
    if (name == ".text" || name == ".data") s.flash += size;
    if (name == ".data" || name == ".bss" || name == ".noinit") s.ram += size;
  }
  return s;
}

class Host {
 public:
  explicit Host(const std::string& elf) : board_(SimulatedBoard::Options{elf, 12000}) {
    ardop_decoder_init(&decoder_);
    board_.run_cycles(20 * kCyclesPerMs);
  }

  SimulatedBoard& board() { return board_; }

  // Sends a frame; returns the cycle at which its last byte has been received (the
  // bytes go out back to back at `baud`, 10 bits each).
  uint64_t send(const ardop_frame_t& f, long baud) {
    uint8_t wire[ARDOP_MAX_ENCODED];
    const size_t n = ardop_encode(&f, wire, sizeof(wire));
    const uint64_t start = board_.cycle();
    board_.write(wire, n);
    return start + static_cast<uint64_t>(n * 10.0 * 16e6 / baud);
  }

  // Runs until `count` replies arrived (or the time limit); returns them.
  std::vector<ardop_frame_t> replies(size_t count, uint64_t step = 160, uint64_t limit = 320000) {
    std::vector<ardop_frame_t> out;
    for (uint64_t t = 0; t < limit && out.size() < count; t += step) {
      board_.run_cycles(step);
      for (uint8_t b : board_.read()) {
        ardop_frame_t f;
        if (ardop_decoder_push(&decoder_, b, &f) == ARDOP_DECODE_FRAME) out.push_back(f);
      }
    }
    return out;
  }

  void request(const ardop_frame_t& f, long baud) {
    send(f, baud);
    replies(1);
  }

  ardop_frame_t targets(uint16_t value, uint8_t seq) {
    ardop_set_targets_t m{};
    for (auto& t : m.target_half_us) t = value;
    ardop_frame_t f;
    ardop_pack_set_targets(&m, seq, &f);
    return f;
  }

  void arm(long baud) {
    ardop_arm_t a{1};
    ardop_frame_t f;
    ardop_pack_arm(&a, 0, &f);
    request(f, baud);
  }

  void drop_pulses() {
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) board_.take_pulses(ch);
  }

 private:
  SimulatedBoard board_;
  ardop_decoder_t decoder_;
};

struct Accuracy {
  double pulse_hw = 0, pulse_sw = 0, period = 0;
};

// Random target sets, each held for 5 periods with a command every period (so the
// serial traffic is on all the time, as in operation); every pulse is checked against
// its commanded width once the slew limit has reached it.
Accuracy accuracy(long baud) {
  Host host(ARDOP_FIRMWARE_ELF);
  std::mt19937 rng(1);
  Accuracy a;
  host.request(host.targets(3000, 1), baud);
  host.arm(baud);
  host.board().run_cycles(60 * kCyclesPerMs);
  uint16_t value = 3000;
  for (int set = 0; set < 40; ++set) {
    const uint16_t next = static_cast<uint16_t>(value + (int)(rng() % 81) - 40);  // within slew
    value = std::clamp<uint16_t>(next, 2100, 3900);
    host.drop_pulses();
    for (int k = 0; k < 5; ++k) {
      host.request(host.targets(value, 2), baud);
      host.board().run_cycles(20 * kCyclesPerMs - host.board().cycle() % (20 * kCyclesPerMs) +
                              (rng() % (20 * kCyclesPerMs)) / 4);
    }
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
      const uint16_t expected = std::clamp(value, kMin[ch], kMax[ch]);
      auto pulses = host.board().take_pulses(ch);
      for (size_t i = 2; i < pulses.size(); ++i) {  // the first ones may still be slewing
        const double err = std::abs(pulses[i].width_cycles / kCyclesPerUs - expected * 0.5);
        (ch < 12 ? a.pulse_hw : a.pulse_sw) = std::max(ch < 12 ? a.pulse_hw : a.pulse_sw, err);
        const double period_us = (pulses[i].rise_cycle - pulses[i - 1].rise_cycle) / kCyclesPerUs;
        a.period = std::max(a.period, std::abs(period_us - 20000.0));
      }
    }
  }
  return a;
}

// Frame received (last byte in) to the rising edge of the first pulse that shows it,
// over commands at random phases of the servo period.
double latency_max_ms(long baud) {
  Host host(ARDOP_FIRMWARE_ELF);
  std::mt19937 rng(2);
  host.request(host.targets(3000, 1), baud);
  host.arm(baud);
  host.board().run_cycles(60 * kCyclesPerMs);
  double worst = 0;
  uint16_t value = 3000;
  for (int trial = 0; trial < 200; ++trial) {
    host.board().run_cycles(rng() % (20 * kCyclesPerMs));
    value = value == 3000 ? 3040 : 3000;  // one slew step: the next pulse shows it all
    host.drop_pulses();
    const uint64_t received = host.send(host.targets(value, 3), baud);
    host.replies(1);
    host.board().run_cycles(45 * kCyclesPerMs);
    for (const Pulse& p : host.board().take_pulses(0)) {
      if (p.rise_cycle > received && std::abs(p.width_cycles / 8.0 - value) < 1.0) {
        worst = std::max(worst, (p.rise_cycle - received) / 16000.0);
        break;
      }
    }
  }
  return worst;
}

// Last valid frame to the first servo period without pulses, watchdog set to LIMP.
double watchdog_reaction_max_ms(long baud) {
  double worst = 0;
  std::mt19937 rng(3);
  for (int trial = 0; trial < 10; ++trial) {
    Host host(ARDOP_FIRMWARE_ELF);
    ardop_set_watchdog_t wd{ARDOP_LIMITS_WATCHDOG_MS, ARDOP_WATCHDOG_LIMP};
    ardop_frame_t f;
    ardop_pack_set_watchdog(&wd, 1, &f);
    host.request(f, baud);
    host.request(host.targets(3000, 1), baud);
    host.arm(baud);
    host.board().run_cycles(40 * kCyclesPerMs + rng() % (20 * kCyclesPerMs));
    ardop_pack_empty(ARDOP_MSG_GET_STATUS, 2, &f);
    const uint64_t last = host.send(f, baud);
    host.replies(1);
    host.drop_pulses();
    host.board().run_cycles(300 * kCyclesPerMs);
    auto pulses = host.board().take_pulses(0);
    if (pulses.empty()) continue;
    // The first missing pulse would have risen one period after the last one.
    const double stop_ms = (pulses.back().rise_cycle + 20 * kCyclesPerMs - last) / 16000.0;
    worst = std::max(worst, stop_ms);
  }
  return worst;
}

struct Rate {
  double hz = 0, cpu_load_percent = 0;
};

// One trial: SET_TARGETS every 1/rate_hz s for `seconds`, pipelined (the host does not
// wait for replies, as a controller streaming at a fixed rate would). It passes when
// every command got its STATUS reply and the board counted no error or lost byte.
bool sustains(const std::string& elf, long baud, double rate_hz, double seconds, double* load) {
  Host host(elf);
  host.request(host.targets(3000, 1), baud);
  host.arm(baud);
  host.board().run_cycles(40 * kCyclesPerMs);
  const uint64_t interval = static_cast<uint64_t>(16e6 / rate_hz);
  const uint64_t start = host.board().cycle(), sleep_start = host.board().sleep_cycles();
  const long commands = static_cast<long>(seconds * rate_hz);
  long replies = 0;
  uint16_t value = 3000;
  for (long i = 0; i < commands; ++i) {
    value = value == 3000 ? 3020 : 3000;
    host.send(host.targets(value, static_cast<uint8_t>(i)), baud);
    const uint64_t due = start + (i + 1) * interval;
    while (host.board().cycle() < due) {
      replies += static_cast<long>(host.replies(1, due - host.board().cycle(), 1).size());
    }
  }
  const uint64_t busy_end = host.board().cycle();
  *load =
      100.0 * (1.0 - double(host.board().sleep_cycles() - sleep_start) / double(busy_end - start));
  replies += static_cast<long>(host.replies(100, 1600, 16 * kCyclesPerMs).size());
  ardop_frame_t f;
  ardop_pack_empty(ARDOP_MSG_GET_STATUS, 9, &f);
  host.send(f, baud);
  auto r = host.replies(1);
  ardop_status_t st{};
  if (r.empty() || !ardop_unpack_status(&r[0], &st)) return false;
  const long errors = st.err_framing + st.err_oversize + st.err_length + st.err_crc + st.err_type +
                      st.err_overrun + st.err_payload;
  return replies == commands && errors == 0;
}

// The highest rate (bisection, 1% resolution) the board sustains for half a second.
Rate max_command_rate(const std::string& elf, long baud) {
  double lo = 10, hi = 5000;
  Rate rate;
  double load = 0;
  while (hi / lo > 1.01) {
    const double mid = std::sqrt(lo * hi);
    if (sustains(elf, baud, mid, 0.5, &load)) {
      lo = mid;
      rate.cpu_load_percent = load;
    } else {
      hi = mid;
    }
  }
  rate.hz = lo;
  return rate;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path = "build/bench/firmware.json";
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--out") out_path = argv[i + 1];
  }
  const long baud = ARDOP_LIMITS_BAUD;
  const Sizes sizes = elf_sizes(ARDOP_FIRMWARE_ELF);
  const Accuracy acc = accuracy(baud);
  const double latency = latency_max_ms(baud);
  const double watchdog = watchdog_reaction_max_ms(baud);
  const Rate fast = max_command_rate(ARDOP_FIRMWARE_ELF, baud);
  const Rate slow = max_command_rate(ARDOP_FIRMWARE_ELF_115200, 115200);
  // For scale: the load with one command per servo period, the controller's usual rate.
  double load_50hz = 0;
  sustains(ARDOP_FIRMWARE_ELF, baud, 50.0, 0.5, &load_50hz);

  std::ostringstream json;
  json.precision(4);
  json << "{\n"
       << "  \"flash_bytes\": " << sizes.flash << ",\n"
       << "  \"ram_bytes\": " << sizes.ram << ",\n"
       << "  \"pulse_error_max_us\": " << std::max(acc.pulse_hw, acc.pulse_sw) << ",\n"
       << "  \"pulse_error_max_hw_channels_us\": " << acc.pulse_hw << ",\n"
       << "  \"pulse_error_max_sw_channels_us\": " << acc.pulse_sw << ",\n"
       << "  \"period_error_max_us\": " << acc.period << ",\n"
       << "  \"cmd_to_pulse_latency_max_ms\": " << latency << ",\n"
       << "  \"watchdog_timeout_ms\": " << ARDOP_LIMITS_WATCHDOG_MS << ",\n"
       << "  \"watchdog_reaction_ms\": " << watchdog << ",\n"
       << "  \"max_cmd_rate_hz\": " << fast.hz << ",\n"
       << "  \"max_cmd_rate_baud\": " << baud << ",\n"
       << "  \"max_cmd_rate_115200_hz\": " << slow.hz << ",\n"
       << "  \"cpu_load_percent\": " << fast.cpu_load_percent << ",\n"
       << "  \"cpu_load_115200_percent\": " << slow.cpu_load_percent << ",\n"
       << "  \"cpu_load_at_50hz_percent\": " << load_50hz << "\n"
       << "}\n";
  std::ofstream out(out_path);
  out << json.str();
  if (!out) {
    std::cerr << "bench_firmware: cannot write " << out_path << "\n";
    return 1;
  }
  std::cout << json.str();
  return 0;
}
