/* ARDOP servo board firmware, ATmega2560 at 16 MHz: the main loop that joins the
 * drivers (servo timers, USART0, ADC, a 1 ms tick, the hardware watchdog) to the
 * hardware-independent board logic. It moves bytes from the UART into the logic,
 * replies, and copies the logic's pulse widths into the timers; every decision is in
 * firmware/logic. Sleeps (idle mode) whenever there is nothing to do. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <string.h>

#include "ardop/board_logic.h"
#include "ardop/protocol.h"
#include "ardop_limits.h"
#include "board_mega2560.h"
#include "servo_timers.h"
#include "uart.h"

/* MCUSR as it was at reset; .init3 runs before .data/.bss are set up, so it lives in
 * .noinit and is written once there. */
static uint8_t g_reset_flags __attribute__((section(".noinit")));
static volatile uint32_t g_ms;

/* A watchdog reset leaves the watchdog running at its shortest timeout: stop it
 * before anything else, or the board would reset forever. */
void early_reset_flags(void) __attribute__((naked, used, section(".init3")));
void early_reset_flags(void) {
  g_reset_flags = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

/* 1 ms tick: Timer0 CTC at 16 MHz / 64 / 250. About 30 cycles, non-blocking. */
ISR(TIMER0_COMPA_vect, ISR_NOBLOCK) {
  ++g_ms;
}

static void tick_init(void) {
  TCCR0A = _BV(WGM01);
  OCR0A = (uint8_t)(ARDOP_BOARD_F_CPU_HZ / 64UL / 1000UL - 1UL);
  TCCR0B = _BV(CS01) | _BV(CS00);
  TIMSK0 = _BV(OCIE0A);
}

/* Read twice until stable rather than with interrupts off, which would delay the
 * software servo edges. */
static uint32_t now_ms(void) {
  uint32_t ms;
  do {
    ms = g_ms;
  } while (ms != g_ms);
  return ms;
}

static void adc_init(void) {
  ADMUX = _BV(REFS0) | ARDOP_BOARD_SUPPLY_ADC_CHANNEL; /* AVcc reference */
  ADCSRA = _BV(ADEN) | _BV(ADSC) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
}

/* Polled, one conversion at a time (104 us each at a 125 kHz ADC clock). */
static void adc_poll(ardop_board_t* board) {
  uint32_t mv;
  if (ADCSRA & _BV(ADSC)) return;
  mv = (uint32_t)ADC * ARDOP_BOARD_ADC_REF_MV * ARDOP_BOARD_SUPPLY_DIVIDER / 1024UL;
  ardop_board_set_supply_mv(board, (uint16_t)(mv > 0xFFFFu ? 0xFFFFu : mv));
  ADCSRA |= _BV(ADSC);
}

static const ardop_board_config_t kConfig = {ARDOP_LIMITS_MIN_TICKS,   ARDOP_LIMITS_MAX_TICKS,
                                             ARDOP_LIMITS_HOME_TICKS,  ARDOP_LIMITS_SLEW_TICKS,
                                             ARDOP_LIMITS_WATCHDOG_MS, ARDOP_LIMITS_BUILD_ID};

static ardop_board_t g_board;
/* The widths last written to the timers: what the outputs show from the next period
 * on. A write can miss the period's quiet window; the logic then steps from these. */
static uint16_t g_written[ARDOP_CHANNEL_COUNT];
/* Set at every period start: the widths are written once per period even unchanged
 * (simavr does not keep a write made while the timers are stopped at start-up). */
static bool g_write_due = true;

/* Received bytes handled per loop turn at most: the turn stays short (the AVR
 * watchdog, the period bookkeeping) however fast bytes arrive; what the loop cannot
 * take waits in the receive ring, and what overflows it is counted as lost. */
#define RX_BYTES_PER_TURN 32u

static void write_pulses(void) {
  if (servo_timers_write(g_board.next_half_us)) {
    memcpy(g_written, g_board.next_half_us, sizeof(g_written));
    g_write_due = false;
  }
}

/* Feeds received bytes to the logic until one frame completes (its reply is queued)
 * or RX_BYTES_PER_TURN bytes are in. Only with room for a whole reply in the transmit
 * ring: a reply is sent whole or, if input must be shed, its request is never read. */
static void receive(uint32_t ms) {
  ardop_frame_t reply;
  uint8_t encoded[ARDOP_MAX_ENCODED];
  uint8_t byte;
  uint8_t budget = RX_BYTES_PER_TURN;
  if (uart_tx_room() < ARDOP_MAX_ENCODED) return;
  while (budget-- && uart_read(&byte)) {
    if (ardop_board_receive(&g_board, byte, ms, &reply)) {
      uint8_t size;
      /* New pulses first, the reply after: it keeps the command-to-pulse latency
       * down by the reply's encoding time. */
      g_write_due = true;
      write_pulses();
      size = (uint8_t)ardop_encode(&reply, encoded, sizeof(encoded));
      uart_write(encoded, size);
      return;
    }
  }
}

/* Once per millisecond: the link watchdog, lost-byte count and supply voltage. */
static void every_ms(uint32_t ms) {
  uint16_t trips = g_board.watchdog_trips;
  uint8_t lost = uart_take_overruns();
  if (lost) ardop_board_count_overrun(&g_board, lost);
  ardop_board_poll(&g_board, ms);
  if (g_board.watchdog_trips != trips) g_write_due = true; /* HOLD or LIMP changed them */
  adc_poll(&g_board);
}

int main(void) {
  bool outputs_on = false;
  uint32_t last_ms = 0xFFFFFFFFu;

  ardop_board_init(&g_board, &kConfig, (g_reset_flags & _BV(WDRF)) != 0, 0);
  memcpy(g_written, g_board.next_half_us, sizeof(g_written));
  servo_timers_init(g_written);
  uart_init();
  adc_init();
  tick_init();
  set_sleep_mode(SLEEP_MODE_IDLE);
  /* Enabled once: the loop's only `sleep` is below, and this keeps the interrupts-off
   * stretch before it to a few cycles (it delays the software servo edges). */
  sleep_enable();
  /* The main loop comes round at least every 1.5 ms (one frame handled per turn); 60
   * ms without a turn means it hung, and a reset brings the board back disarmed. */
  wdt_enable(WDTO_60MS);
  sei();

  /* Each turn is short (one frame at most) and a turn with nothing to do costs a few
   * dozen cycles: the loop wakes for every byte sent and received. */
  for (;;) {
    uint32_t ms;
    wdt_reset();
    ms = now_ms();
    if (ms != last_ms) {
      last_ms = ms;
      every_ms(ms);
    }
    /* The period first, so a write below is always for the period after it. */
    if (servo_timers_take_periods()) {
      ardop_board_period_shows(&g_board, g_written);
      g_write_due = true;
    }
    receive(ms);
    if (g_write_due) write_pulses();
    /* Outputs switch only once the widths they start with are in the timers. */
    if (ardop_board_outputs_on(&g_board) != outputs_on && !g_write_due &&
        servo_timers_enable(ardop_board_outputs_on(&g_board))) {
      outputs_on = !outputs_on;
    }

    /* Sleep until the next interrupt unless a byte is already waiting that can be
     * handled (with room for its reply; otherwise the transmit interrupt wakes the
     * loop); the 1 ms tick bounds the sleep. sei right before sleep takes effect after
     * it, so no wake-up can slip in between. In the quiet spell before a software
     * servo edge (at most 18 us) the loop stays awake instead and never disables
     * interrupts, so the edge interrupt finds a running CPU: the same latency every
     * time (and simavr 1.6 can serve an interrupt that arrives just as the CPU falls
     * asleep late, at its next event). */
    if (!g_uart_quiet) {
      cli();
      if (!uart_rx_pending() || uart_tx_room() < ARDOP_MAX_ENCODED) {
        sei();
        sleep_cpu();
      }
      sei();
    }
  }
}
