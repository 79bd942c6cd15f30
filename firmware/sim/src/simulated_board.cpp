// simavr harness; see ardop/simulated_board.hpp. Our own UART bridge on simavr's UART
// IRQs replaces libsimavrparts' uart_pty, whose stop call hangs, which treats fd 0 as
// "no port" and which always claims /tmp/simavr-uart0 (parallel runs collide).
#include "ardop/simulated_board.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

extern "C" {
#include <avr_adc.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_cycle_timers.h>
#include <sim_elf.h>
#include <sim_io.h>
#include <sim_irq.h>
}

#include "board_mega2560.h"

#ifndef ARDOP_FIRMWARE_ELF
#define ARDOP_FIRMWARE_ELF "build/firmware/ardop_firmware.elf"
#endif

namespace ardop::firmware_sim {

namespace {

constexpr size_t kMaxPulsesKept = 4096;

struct PinHook {
  SimulatedBoard* board;
  int channel;
};

void uart_output_hook(avr_irq_t*, uint32_t value, void* param) {
  static_cast<SimulatedBoard*>(param)->on_uart_output(static_cast<uint8_t>(value));
}
void uart_xon_hook(avr_irq_t*, uint32_t, void* param) {
  static_cast<SimulatedBoard*>(param)->on_uart_xon();
}
void uart_xoff_hook(avr_irq_t*, uint32_t, void* param) {
  static_cast<SimulatedBoard*>(param)->on_uart_xoff();
}
void pin_hook(avr_irq_t*, uint32_t value, void* param) {
  auto* hook = static_cast<PinHook*>(param);
  hook->board->on_pin(hook->channel, value != 0);
}
// Feeds the next queued byte into the UART, one per byte time of the configured baud
// rate, like a real line (simavr's own 64-byte input FIFO would otherwise hand the
// firmware a whole burst at once).
avr_cycle_count_t feed_uart(avr_t*, avr_cycle_count_t when, void* param) {
  return static_cast<SimulatedBoard*>(param)->feed_one_byte(when);
}

// A no-op cycle timer: registering it at the end of a run_cycles() slice makes a
// sleeping CPU wake exactly there instead of overshooting to its next interrupt.
avr_cycle_count_t stop_here(avr_t*, avr_cycle_count_t, void*) {
  return 0;
}

}  // namespace

std::string default_firmware_elf() {
  const char* env = std::getenv("ARDOP_FIRMWARE_ELF");
  return env && *env ? env : ARDOP_FIRMWARE_ELF;
}

struct SimulatedBoard::Sim {
  avr_t* avr = nullptr;
  avr_irq_t* uart_input = nullptr;
  avr_irq_t* adc_supply = nullptr;
  std::array<PinHook, kChannelCount> pin_hooks{};
};

// simavr's sleep callback has no user pointer (avr->data is the AVR's SRAM), so the
// board of each simulated AVR is looked up here.
namespace {
std::mutex g_boards_mutex;
std::map<avr_t*, SimulatedBoard*> g_boards;

std::map<avr_t*, void (*)(avr_t*)> g_core_resets;  // simavr's own reset of each core

SimulatedBoard* board_of(avr_t* avr) {
  std::lock_guard<std::mutex> lock(g_boards_mutex);
  auto it = g_boards.find(avr);
  return it == g_boards.end() ? nullptr : it->second;
}

// simavr calls this with the cycles the CPU sleeps; we only count them, so a sleeping
// firmware simulates far faster than real time.
void sleep_hook(avr_t* avr, avr_cycle_count_t how_long) {
  if (SimulatedBoard* board = board_of(avr)) board->on_sleep(how_long);
}

// Every reset (the AVR watchdog's included) goes through avr_reset(), which clears all
// cycle timers before it calls the core's reset: count it and re-arm ours there.
void reset_hook(avr_t* avr) {
  void (*core_reset)(avr_t*) = nullptr;
  {
    std::lock_guard<std::mutex> lock(g_boards_mutex);
    auto it = g_core_resets.find(avr);
    if (it != g_core_resets.end()) core_reset = it->second;
  }
  if (core_reset) core_reset(avr);
  if (SimulatedBoard* board = board_of(avr)) board->on_reset();
}
}  // namespace

// simavr's messages (ELF loading, warnings) go to stderr only from LOG_ERROR up, and
// never to stdout, which the benchmark writes its JSON to.
static void quiet_logger(avr_t* avr, const int level, const char* format, va_list args) {
  if (level > (avr ? static_cast<int>(avr->log) : LOG_ERROR)) return;
  std::vfprintf(stderr, format, args);
}

SimulatedBoard::SimulatedBoard(const Options& options) : sim_(std::make_unique<Sim>()) {
  avr_global_logger_set(quiet_logger);
  elf_firmware_t firmware;
  std::memset(&firmware, 0, sizeof(firmware));
  if (elf_read_firmware(options.elf_path.c_str(), &firmware) != 0) {
    throw std::runtime_error(options.elf_path + ": cannot read the firmware ELF");
  }
  std::snprintf(firmware.mmcu, sizeof(firmware.mmcu), "%s", ARDOP_BOARD_MCU);
  firmware.frequency = ARDOP_BOARD_F_CPU_HZ;
  avr_t* avr = avr_make_mcu_by_name(firmware.mmcu);
  if (!avr) throw std::runtime_error(std::string("simavr has no ") + ARDOP_BOARD_MCU);
  avr_init(avr);
  avr->log = LOG_ERROR;  // simavr warns on every Timer2 compare write (harmless)
  {
    std::lock_guard<std::mutex> lock(g_boards_mutex);
    g_boards[avr] = this;
  }
  avr->sleep = sleep_hook;
  {
    std::lock_guard<std::mutex> lock(g_boards_mutex);
    g_core_resets[avr] = avr->reset;
  }
  avr->reset = reset_hook;
  avr_load_firmware(avr, &firmware);
  avr->frequency = ARDOP_BOARD_F_CPU_HZ;
  avr->vcc = avr->avcc = avr->aref = ARDOP_BOARD_ADC_REF_MV;
  sim_->avr = avr;

  // Neither UART flag helps here: STDIO would echo the firmware's binary output to our
  // console, POLL_SLEEP sleeps the host on every status-register read.
  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  sim_->uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          uart_output_hook, this);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          uart_xon_hook, this);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          uart_xoff_hook, this);

  // Servo pins PE4/PE5 double as INT4/INT5. The firmware never enables those, but in
  // its strict level-trigger mode simavr polls a low INT pin every cycle, which alone
  // makes the idle firmware simulate at about real time instead of far faster.
  for (uint8_t extint = 0; extint < 8; ++extint) avr_extint_set_strict_lvl_trig(avr, extint, 0);

#define ARDOP_PIN_PORT(channel, port, bit, arduino_pin) #port[0],
#define ARDOP_PIN_BIT(channel, port, bit, arduino_pin) bit,
  const char ports[] = {ARDOP_BOARD_SERVO_PINS(ARDOP_PIN_PORT)};
  const int bits[] = {ARDOP_BOARD_SERVO_PINS(ARDOP_PIN_BIT)};
#undef ARDOP_PIN_PORT
#undef ARDOP_PIN_BIT
  static_assert(sizeof(bits) / sizeof(bits[0]) == kChannelCount, "one pin per channel");
  for (int ch = 0; ch < kChannelCount; ++ch) {
    sim_->pin_hooks[ch] = PinHook{this, ch};
    avr_irq_t* irq =
        avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(ports[ch]), IOPORT_IRQ_PIN0 + bits[ch]);
    if (!irq) throw std::runtime_error("simavr: no IRQ for a servo pin");
    avr_irq_register_notify(irq, pin_hook, &sim_->pin_hooks[ch]);
  }
  sim_->adc_supply =
      avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + ARDOP_BOARD_SUPPLY_ADC_CHANNEL);
  set_supply_mv(options.supply_mv);
}

SimulatedBoard::~SimulatedBoard() {
  if (pty_master_ >= 0) close(pty_master_);
  if (pty_slave_ >= 0) close(pty_slave_);
  if (sim_->avr) {
    avr_terminate(sim_->avr);
    std::lock_guard<std::mutex> lock(g_boards_mutex);
    g_boards.erase(sim_->avr);
    g_core_resets.erase(sim_->avr);
  }
}

void SimulatedBoard::on_reset() {
  ++resets_;
  // The line keeps delivering bytes through a reset (the firmware drops what arrives
  // before its UART is set up), and the current run_cycles() slice keeps its end.
  feeding_ = false;
  pump_input();
  if (run_end_cycle_ > cycle()) {
    avr_cycle_timer_register(sim_->avr, run_end_cycle_ - cycle(), stop_here, nullptr);
  }
}

void SimulatedBoard::set_supply_mv(uint32_t supply_mv) {
  if (sim_->adc_supply) avr_raise_irq(sim_->adc_supply, supply_mv / ARDOP_BOARD_SUPPLY_DIVIDER);
}

bool SimulatedBoard::hang_cpu() {
  avr_t* avr = sim_->avr;
  // avr-libc ends every program with `cli; rjmp .` (__stop_program): opcode 0xCFFF.
  for (uint32_t at = 0; at + 1 < avr->flashend; at += 2) {
    if (avr->flash[at] == 0xFF && avr->flash[at + 1] == 0xCF) {
      avr->sreg[S_I] = 0;
      avr->data[R_SREG] &= static_cast<uint8_t>(~(1u << S_I));
      avr->pc = at;
      if (avr->state == cpu_Sleeping) avr->state = cpu_Running;
      return true;
    }
  }
  return false;
}

uint64_t SimulatedBoard::cycle() const {
  return sim_->avr->cycle;
}
uint32_t SimulatedBoard::frequency_hz() const {
  return sim_->avr->frequency;
}
bool SimulatedBoard::stopped() const {
  return sim_->avr->state == cpu_Done || sim_->avr->state == cpu_Crashed;
}

void SimulatedBoard::write(const uint8_t* data, size_t size) {
  input_.insert(input_.end(), data, data + size);
  pump_input();
}

std::vector<uint8_t> SimulatedBoard::read() {
  std::vector<uint8_t> out;
  out.swap(output_);
  return out;
}

// The byte time from the firmware's own USART0 settings (UBRR0, U2X0), 10 bits per
// byte (8N1), as on the wire.
uint64_t SimulatedBoard::byte_cycles() const {
  const uint8_t* io = sim_->avr->data;
  constexpr int kUcsr0a = 0xC0, kUbrr0l = 0xC4, kUbrr0h = 0xC5, kU2x0 = 1;
  const uint32_t ubrr = io[kUbrr0l] | ((io[kUbrr0h] & 0x0F) << 8);
  const uint32_t cycles_per_bit = (ubrr + 1) * ((io[kUcsr0a] >> kU2x0) & 1 ? 8 : 16);
  return 10ull * cycles_per_bit;
}

void SimulatedBoard::pump_input() {
  if (feeding_ || input_.empty()) return;
  feeding_ = true;
  avr_cycle_timer_register(sim_->avr, byte_cycles(), feed_uart, this);
}

avr_cycle_count_t SimulatedBoard::feed_one_byte(avr_cycle_count_t when) {
  // simavr signals XOFF while its input FIFO is full (the firmware is not reading):
  // then the byte waits here, as a real sender's would not, rather than being lost.
  if (uart_ready_ && !input_.empty()) {
    uint8_t byte = input_.front();
    input_.pop_front();
    avr_raise_irq(sim_->uart_input, byte);
  }
  if (input_.empty()) {
    feeding_ = false;
    return 0;
  }
  return when + byte_cycles();
}

void SimulatedBoard::on_uart_output(uint8_t byte) {
  output_.push_back(byte);
}

void SimulatedBoard::on_uart_xon() {
  uart_ready_ = true;
}

void SimulatedBoard::on_pin(int channel, bool high) {
  PinState& pin = pins_[channel];
  if (high == pin.high) return;
  pin.high = high;
  if (high) {
    pin.rise_cycle = cycle();
    return;
  }
  const Pulse pulse{pin.rise_cycle, static_cast<uint32_t>(cycle() - pin.rise_cycle)};
  pin.pulses.push_back(pulse);
  if (pin.pulses.size() > kMaxPulsesKept) pin.pulses.pop_front();
  if (pulse_callback_) pulse_callback_(channel, pulse);
}

std::vector<Pulse> SimulatedBoard::take_pulses(int channel) {
  std::vector<Pulse> out(pins_[channel].pulses.begin(), pins_[channel].pulses.end());
  pins_[channel].pulses.clear();
  return out;
}

void SimulatedBoard::run_cycles(uint64_t cycles) {
  avr_t* avr = sim_->avr;
  const uint64_t end = avr->cycle + cycles;
  run_end_cycle_ = end;
  avr_cycle_timer_register(avr, cycles, stop_here, nullptr);
  while (avr->cycle < end && !stopped()) {
    avr_run(avr);
  }
}

std::string SimulatedBoard::open_pty() {
  if (pty_master_ >= 0) throw std::runtime_error("open_pty: already open");
  int master = posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) {
    if (master >= 0) close(master);
    throw std::runtime_error("open_pty: cannot create a pseudo-terminal");
  }
  const char* name = ptsname(master);
  if (!name) {
    close(master);
    throw std::runtime_error("open_pty: no slave name");
  }
  std::string path = name;
  // Raw mode on the slave, and keep a slave descriptor open so the master never sees a
  // hang-up between two clients.
  int slave = ::open(path.c_str(), O_RDWR | O_NOCTTY);
  if (slave < 0) {
    close(master);
    throw std::runtime_error(path + ": cannot open the pty slave");
  }
  termios tio{};
  tcgetattr(slave, &tio);
  cfmakeraw(&tio);
  tcsetattr(slave, TCSANOW, &tio);
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  pty_master_ = master;
  pty_slave_ = slave;
  return path;
}

void SimulatedBoard::service_pty() {
  if (pty_master_ < 0) return;
  uint8_t buf[256];
  ssize_t n;
  while ((n = ::read(pty_master_, buf, sizeof(buf))) > 0) write(buf, static_cast<size_t>(n));
  if (!output_.empty()) {
    n = ::write(pty_master_, output_.data(), output_.size());
    if (n > 0) output_.erase(output_.begin(), output_.begin() + n);
  }
}

void SimulatedBoard::run_realtime(const std::atomic<bool>& stop, double speed) {
  using clock = std::chrono::steady_clock;
  const auto wall_start = clock::now();
  const uint64_t cycle_start = cycle();
  const uint64_t slice = frequency_hz() / 1000;  // 1 ms of simulated time per turn
  while (!stop.load() && !stopped()) {
    service_pty();
    run_cycles(slice);
    service_pty();
    // Pace: never run ahead of the wall clock (times `speed`).
    const double sim_s = static_cast<double>(cycle() - cycle_start) / frequency_hz();
    const auto due = wall_start + std::chrono::duration_cast<clock::duration>(
                                      std::chrono::duration<double>(sim_s / speed));
    std::this_thread::sleep_until(due);
  }
}

}  // namespace ardop::firmware_sim
