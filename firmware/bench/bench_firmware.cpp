// Firmware figures measured on the real .elf under simavr (in simulated CPU cycles, so
// the numbers do not depend on this machine's load): flash and RAM use, pulse width
// and period accuracy (also under full-duplex traffic up to the line rate and
// corrupted frames), MCU resets under overload, command-to-pulse latency, both link
// watchdog actions' reaction, maximum sustained full-duplex command rate at 1,000,000
// and 115200 baud and the CPU load at that rate.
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

#include "ardop/host_link.hpp"
#include "ardop/protocol.h"
#include "ardop/simulated_board.hpp"
#include "ardop_limits.h"
#include "board_mega2560.h"

namespace {

using ardop::firmware_sim::check_periods;
using ardop::firmware_sim::HostLink;
using ardop::firmware_sim::Pulse;
using ardop::firmware_sim::SimulatedBoard;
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

// The benchmark's host: the shared HostLink, plus the frames it sends most.
class Host {
 public:
  explicit Host(const std::string& elf)
      : board_(SimulatedBoard::Options{elf, 12000}), link_(board_) {
    link_.run(link_.ms(20));  // boot
  }

  SimulatedBoard& board() { return board_; }
  HostLink& link() { return link_; }
  uint64_t ms(double milliseconds) const { return link_.ms(milliseconds); }
  double cycles_per_us() const { return board_.frequency_hz() / 1e6; }
  double cycles_per_tick() const { return cycles_per_us() / ARDOP_BOARD_TICKS_PER_US; }
  uint64_t period_cycles() const {
    return static_cast<uint64_t>(ARDOP_LIMITS_PERIOD_TICKS * cycles_per_tick());
  }

  // Sends a frame; returns the cycle at which its last byte has been received.
  uint64_t send(const ardop_frame_t& f) { return link_.send(f); }
  std::vector<ardop_frame_t> replies(size_t count, uint64_t step, uint64_t limit) {
    std::vector<ardop_frame_t> out;
    for (uint64_t t = 0; t < limit && out.size() < count; t += step) {
      link_.run(step);
      for (const ardop_frame_t& f : link_.take_replies()) out.push_back(f);
    }
    return out;
  }
  void request(const ardop_frame_t& f) { link_.request(f); }
  ardop_frame_t targets(uint16_t value) { return link_.set_targets(value); }
  void arm() { link_.request(link_.arm(true)); }
  void drop_pulses() { link_.drop_pulses(); }

 private:
  SimulatedBoard board_;
  HostLink link_;
};

struct Accuracy {
  double pulse_hw = 0, pulse_sw = 0, period = 0;
};

// Random target sets, each held for 5 periods with a command every period (so the
// serial traffic is on all the time, as in operation); every pulse is checked against
// its commanded width once the slew limit has reached it.
Accuracy accuracy() {
  Host host(ARDOP_FIRMWARE_ELF);
  std::mt19937 rng(1);
  Accuracy a;
  const uint64_t period = host.period_cycles();
  host.request(host.targets(3000));
  host.arm();
  host.link().run(host.ms(60));
  uint16_t value = 3000;
  for (int set = 0; set < 40; ++set) {
    const uint16_t next = static_cast<uint16_t>(value + (int)(rng() % 81) - 40);  // within slew
    value = std::clamp<uint16_t>(next, 2100, 3900);
    host.drop_pulses();
    for (int k = 0; k < 5; ++k) {
      host.request(host.targets(value));
      host.link().run(period - host.board().cycle() % period + (rng() % period) / 4);
    }
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
      const uint16_t expected = std::clamp(value, kMin[ch], kMax[ch]);
      auto pulses = host.board().take_pulses(ch);
      for (size_t i = 2; i < pulses.size(); ++i) {  // the first ones may still be slewing
        const double err =
            std::abs(pulses[i].width_cycles / host.cycles_per_tick() - expected) / 2.0;
        double& worst = ch < ARDOP_BOARD_HW_CHANNELS ? a.pulse_hw : a.pulse_sw;
        worst = std::max(worst, err);
        const double interval =
            static_cast<double>(pulses[i].rise_cycle - pulses[i - 1].rise_cycle);
        a.period = std::max(a.period, std::abs(interval - period) / host.cycles_per_us());
      }
    }
  }
  return a;
}

// Frame received (last byte in) to the rising edge of the first pulse that shows it,
// over commands at random phases of the servo period.
double latency_max_ms() {
  Host host(ARDOP_FIRMWARE_ELF);
  std::mt19937 rng(2);
  host.request(host.targets(3000));
  host.arm();
  host.link().run(host.ms(60));
  double worst = 0;
  uint16_t value = 3000;
  for (int trial = 0; trial < 200; ++trial) {
    host.link().run(rng() % host.period_cycles());
    value = value == 3000 ? 3040 : 3000;  // one slew step: the next pulse shows it all
    host.drop_pulses();
    const uint64_t received = host.send(host.targets(value));
    host.replies(1, host.ms(0.01), host.ms(20));
    host.link().run(host.ms(45));
    for (const Pulse& p : host.board().take_pulses(0)) {
      if (p.rise_cycle > received &&
          std::abs(p.width_cycles / host.cycles_per_tick() - value) < 1.0) {
        worst = std::max(worst, (p.rise_cycle - received) / (host.ms(1) * 1.0));
        break;
      }
    }
  }
  return worst;
}

// Last valid frame to the start of the first servo period that shows the watchdog's
// action (HOLD: a pulse equal to the one before, during a slow move; LIMP: no pulse),
// the link falling silent at 16 phases of the servo period. Channel 0's rise is the
// period start.
double watchdog_reaction_max_ms(uint8_t action) {
  double worst = 0;
  for (int trial = 0; trial < 16; ++trial) {
    Host host(ARDOP_FIRMWARE_ELF);
    HostLink& link = host.link();
    link.request(link.set_watchdog(ARDOP_LIMITS_WATCHDOG_MS, action));
    link.request(link.set_targets(2000));
    host.arm();
    link.request(link.set_targets(4000));  // a move of many periods
    link.run(host.ms(25));
    host.drop_pulses();
    link.run(host.ms(21));
    const auto lead = host.board().take_pulses(0);
    if (lead.empty()) return 1e9;
    const uint64_t start = lead.back().rise_cycle + host.period_cycles();
    link.run(start + static_cast<uint64_t>(trial * host.period_cycles() / 16.0 + host.ms(0.3)) -
             host.board().cycle());
    ardop_frame_t f;
    ardop_pack_empty(ARDOP_MSG_GET_STATUS, link.next_seq(), &f);
    const uint64_t last = link.send(f);
    host.drop_pulses();
    link.run(host.ms(ARDOP_LIMITS_WATCHDOG_MS + 100));
    const auto pulses = host.board().take_pulses(0);
    if (pulses.size() < 2) return 1e9;
    uint64_t reacted = 0;
    if (action == ARDOP_WATCHDOG_LIMP) {
      reacted = pulses.back().rise_cycle + host.period_cycles();
    } else {
      for (size_t i = 1; i < pulses.size() && !reacted; ++i) {
        if (std::abs(double(pulses[i].width_cycles) - pulses[i - 1].width_cycles) <
            host.cycles_per_tick()) {
          reacted = pulses[i].rise_cycle;
        }
      }
      if (!reacted) return 1e9;
    }
    worst = std::max(worst, (reacted - last) / (host.ms(1) * 1.0));
  }
  return worst;
}

// Full-duplex pipelined SET_TARGETS at each rate (0 = back to back at the line rate)
// for 1.5 s, then back-to-back corrupted frames for 1 s: the worst servo period error
// of any channel, MCU resets, and the replies per second under line-rate overload.
struct Load {
  double period_error_us = 0;
  long missing_periods = 0;
  int resets = 0;
  double overload_answered_hz = 0;
};

Load under_load() {
  Load load;
  for (double rate : {100.0, 250.0, 500.0, 667.0, 830.0, 1500.0, 0.0, -1.0}) {
    Host host(ARDOP_FIRMWARE_ELF);
    HostLink& link = host.link();
    host.request(host.targets(3000));
    host.arm();
    link.run(host.ms(50));
    host.drop_pulses();
    link.take_replies();
    const double seconds = rate < 0 ? 1.0 : 1.5;
    if (rate >= 0) {
      const uint64_t interval =
          rate > 0 ? static_cast<uint64_t>(host.board().frequency_hz() / rate) : 0;
      link.stream([&](long i) { return host.targets(i % 2 ? 3040 : 3000); }, interval,
                  host.ms(seconds * 1000));
    } else {
      const uint64_t end = host.board().cycle() + host.ms(seconds * 1000);
      for (long i = 0; host.board().cycle() < end; ++i) {
        if (host.board().pending_input() < ARDOP_MAX_ENCODED) {
          std::vector<uint8_t> w = HostLink::wire(host.targets(i % 2 ? 3040 : 3000));
          w[3 + i % 30] ^= 0x04;
          link.send_bytes(w);
        }
        link.run(host.board().byte_cycles() * 8);
      }
    }
    link.run(host.ms(5));
    if (rate == 0) load.overload_answered_hz = link.take_replies().size() / seconds;
    load.resets += host.board().resets();
    for (int ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
      const auto check =
          check_periods(host.board().take_pulses(ch), host.period_cycles(), host.cycles_per_us());
      load.period_error_us = std::max(load.period_error_us, check.max_error_us);
      load.missing_periods += check.missing;
    }
  }
  return load;
}

struct Rate {
  double hz = 0, cpu_load_percent = 0;
};

// One trial: SET_TARGETS every 1/rate_hz s for `seconds`, pipelined full duplex (the
// host does not wait for replies, as a controller streaming at a fixed rate would). It
// passes when every command got its STATUS reply and the board counted no error or
// lost byte.
bool sustains(const std::string& elf, double rate_hz, double seconds, double* load) {
  Host host(elf);
  HostLink& link = host.link();
  host.request(host.targets(3000));
  host.arm();
  link.run(host.ms(40));
  link.take_replies();
  const uint64_t start = host.board().cycle(), sleep_start = host.board().sleep_cycles();
  const long commands = link.stream([&](long i) { return host.targets(i % 2 ? 3020 : 3000); },
                                    static_cast<uint64_t>(host.board().frequency_hz() / rate_hz),
                                    host.ms(seconds * 1000));
  const uint64_t busy_end = host.board().cycle();
  *load =
      100.0 * (1.0 - double(host.board().sleep_cycles() - sleep_start) / double(busy_end - start));
  link.run(host.ms(16));
  const long replies = static_cast<long>(link.take_replies().size());
  const auto st = link.status();
  if (!st) return false;
  const long errors = st->err_framing + st->err_oversize + st->err_length + st->err_crc +
                      st->err_type + st->err_overrun + st->err_payload;
  return replies == commands && errors == 0 && host.board().resets() == 0;
}

// The highest rate (bisection, 1% resolution) the board sustains for half a second.
Rate max_command_rate(const std::string& elf) {
  double lo = 10, hi = 5000;
  Rate rate;
  double load = 0;
  while (hi / lo > 1.01) {
    const double mid = std::sqrt(lo * hi);
    if (sustains(elf, mid, 0.5, &load)) {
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
  const Accuracy acc = accuracy();
  const double latency = latency_max_ms();
  const double hold = watchdog_reaction_max_ms(ARDOP_WATCHDOG_HOLD);
  const double limp = watchdog_reaction_max_ms(ARDOP_WATCHDOG_LIMP);
  const Load load = under_load();
  const Rate fast = max_command_rate(ARDOP_FIRMWARE_ELF);
  const Rate slow = max_command_rate(ARDOP_FIRMWARE_ELF_115200);
  // For scale: the load with one command per servo period, the controller's usual rate.
  double load_50hz = 0;
  sustains(ARDOP_FIRMWARE_ELF, 50.0, 0.5, &load_50hz);

  std::ostringstream json;
  json.precision(4);
  json << "{\n"
       << "  \"flash_bytes\": " << sizes.flash << ",\n"
       << "  \"ram_bytes\": " << sizes.ram << ",\n"
       << "  \"pulse_error_max_us\": " << std::max(acc.pulse_hw, acc.pulse_sw) << ",\n"
       << "  \"pulse_error_max_hw_channels_us\": " << acc.pulse_hw << ",\n"
       << "  \"pulse_error_max_sw_channels_us\": " << acc.pulse_sw << ",\n"
       << "  \"period_error_max_us\": " << acc.period << ",\n"
       << "  \"period_error_max_under_load_us\": " << load.period_error_us << ",\n"
       << "  \"missing_periods_under_load\": " << load.missing_periods << ",\n"
       << "  \"resets_under_overload\": " << load.resets << ",\n"
       << "  \"overload_answered_hz\": " << load.overload_answered_hz << ",\n"
       << "  \"cmd_to_pulse_latency_max_ms\": " << latency << ",\n"
       << "  \"watchdog_timeout_ms\": " << ARDOP_LIMITS_WATCHDOG_MS << ",\n"
       << "  \"watchdog_hold_reaction_ms\": " << hold << ",\n"
       << "  \"watchdog_limp_reaction_ms\": " << limp << ",\n"
       << "  \"watchdog_reaction_ms\": " << std::max(hold, limp) << ",\n"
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
