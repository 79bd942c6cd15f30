/* Servo timer driver; see servo_timers.h. Register names live here and in the other
 * firmware/avr drivers only; which pin carries which channel comes from the one table
 * in board_mega2560.h. Fast PWM mode 14 (TOP = ICRn) with non-inverting outputs: a pin
 * rises at BOTTOM and falls when the counter passes OCRn, so a width of w ticks needs
 * OCRn = w - 1, and OCRn is double-buffered by the hardware until BOTTOM. */
#include "servo_timers.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "ardop/protocol.h"
#include "ardop_limits.h"
#include "board_mega2560.h"
#include "uart.h"

#if ARDOP_BOARD_F_CPU_HZ / ARDOP_BOARD_TIMER_PRESCALER != 2000000UL
#error "servo timers need a 2 MHz tick (0.5 us)"
#endif

#define CAT(a, b) a##b
#define XCAT(a, b) CAT(a, b)
/* C99 compile-time check (typedef of a negative-size array when false). */
#define STATIC_CHECK(name, cond) typedef char XCAT(check_, name)[(cond) ? 1 : -1]

/* The ATmega2560's 16-bit compare outputs (datasheet, alternate port functions):
 * the compare register and the timer control bit of the unit on each pin. A channel of
 * the board table on any other pin does not build (OC_OCR_<port><bit> is undefined). */
#define OC_OCR_B5 OCR1A
#define OC_OCR_B6 OCR1B
#define OC_OCR_B7 OCR1C
#define OC_OCR_E3 OCR3A
#define OC_OCR_E4 OCR3B
#define OC_OCR_E5 OCR3C
#define OC_OCR_H3 OCR4A
#define OC_OCR_H4 OCR4B
#define OC_OCR_H5 OCR4C
#define OC_OCR_L3 OCR5A
#define OC_OCR_L4 OCR5B
#define OC_OCR_L5 OCR5C
#define OC_TCCR_B5 TCCR1A
#define OC_TCCR_B6 TCCR1A
#define OC_TCCR_B7 TCCR1A
#define OC_TCCR_E3 TCCR3A
#define OC_TCCR_E4 TCCR3A
#define OC_TCCR_E5 TCCR3A
#define OC_TCCR_H3 TCCR4A
#define OC_TCCR_H4 TCCR4A
#define OC_TCCR_H5 TCCR4A
#define OC_TCCR_L3 TCCR5A
#define OC_TCCR_L4 TCCR5A
#define OC_TCCR_L5 TCCR5A
#define OC_COM_B5 COM1A1
#define OC_COM_B6 COM1B1
#define OC_COM_B7 COM1C1
#define OC_COM_E3 COM3A1
#define OC_COM_E4 COM3B1
#define OC_COM_E5 COM3C1
#define OC_COM_H3 COM4A1
#define OC_COM_H4 COM4B1
#define OC_COM_H5 COM4C1
#define OC_COM_L3 COM5A1
#define OC_COM_L4 COM5B1
#define OC_COM_L5 COM5C1

/* Port identities, to check at compile time that every software channel is on the
 * one port the edge interrupt writes. */
enum {
  PORT_ID_A,
  PORT_ID_B,
  PORT_ID_C,
  PORT_ID_D,
  PORT_ID_E,
  PORT_ID_F,
  PORT_ID_G,
  PORT_ID_H,
  PORT_ID_J,
  PORT_ID_K,
  PORT_ID_L
};
#define SW_PORT XCAT(PORT, ARDOP_BOARD_SW_PORT)
#define SW_DDR XCAT(DDR, ARDOP_BOARD_SW_PORT)

#define COUNT_ROW(ch, port, bit, pin) +1
enum {
  kHwRows = 0 ARDOP_BOARD_HW_SERVO_PINS(COUNT_ROW),
  kAllRows = 0 ARDOP_BOARD_SERVO_PINS(COUNT_ROW)
};
STATIC_CHECK(hw_rows, kHwRows == ARDOP_BOARD_HW_CHANNELS);
STATIC_CHECK(all_rows, kAllRows == ARDOP_CHANNEL_COUNT);
#define CHECK_SW_ROW(ch, port, bit, pin)                                                        \
  STATIC_CHECK(sw_port_##ch, PORT_ID_##port == XCAT(PORT_ID_, ARDOP_BOARD_SW_PORT) && bit < 8); \
  STATIC_CHECK(sw_order_##ch, ch >= ARDOP_BOARD_HW_CHANNELS);
ARDOP_BOARD_SW_SERVO_PINS(CHECK_SW_ROW)
#define CHECK_HW_ROW(ch, port, bit, pin) STATIC_CHECK(hw_order_##ch, ch < ARDOP_BOARD_HW_CHANNELS);
ARDOP_BOARD_HW_SERVO_PINS(CHECK_HW_ROW)

#define SW_CHANNELS (ARDOP_CHANNEL_COUNT - ARDOP_BOARD_HW_CHANNELS)
#define SW_EDGES (2 * SW_CHANNELS)
#define TOP (ARDOP_LIMITS_PERIOD_TICKS - 1)
/* Widths are written and outputs switched only between the end of the longest pulse
 * and shortly before TOP. The hardware buffers OCRn until BOTTOM anyway, but simavr
 * applies a write at once; inside this window both show it from the next period on,
 * and no pulse is ever cut or stretched. The 12 OCR writes take well under 10 us even
 * with interrupts in between, far less than the guard. */
#define WINDOW_START_TICKS (ARDOP_LIMITS_MAX_PULSE_TICKS + 200)
#define WINDOW_END_TICKS (TOP - 200)
/* The overflow interrupt arms Timer2 for SW_ARM_TICKS after the period start: room for
 * its latency, which is bounded because it runs with interrupts off and nothing runs
 * longer than ~100 cycles (12 ticks) with interrupts off. The first software edge
 * follows SW_LEAD_TICKS later, after a normal stretch and a quiet spell. */
#define SW_ARM_TICKS 48
#define SW_LEAD_TICKS 100
/* The other interrupts are masked for the last SW_QUIET_TICKS (18 us) before every
 * software edge, so the edge interrupt never waits behind one of them; the USART's
 * two-byte FIFO holds what arrives meanwhile even at 1 Mbaud (one byte per 10 us).
 * Every other stretch between compare interrupts is at least SW_MIN_STRETCH_TICKS
 * (64 ticks, 512 cycles), far longer than this ISR plus any interrupt ahead of it. */
#define SW_QUIET_TICKS 36
#define SW_MIN_STRETCH_TICKS 64
/* Each software channel has a fixed slot: channel 12 + k rises SW_SLOT_TICKS * k after
 * the first, whatever the widths before it, so its period is exactly the timers' (a
 * chain of pulses would shift each rise by the changes of the widths ahead of it). The
 * gap after the longest pulse holds a normal stretch and a quiet spell. */
#define SW_SLOT_TICKS (ARDOP_LIMITS_MAX_PULSE_TICKS + SW_QUIET_TICKS + SW_MIN_STRETCH_TICKS)
#if SW_LEAD_TICKS < SW_QUIET_TICKS + SW_MIN_STRETCH_TICKS
#error "the lead to the first software edge must hold a normal stretch and a quiet spell"
#endif
#if SW_ARM_TICKS + SW_LEAD_TICKS + SW_CHANNELS * SW_SLOT_TICKS > WINDOW_END_TICKS
#error "the software-timed pulses must fit in one servo period"
#endif

/* SW_PORT value after each software edge: channel 12 rises, falls, 13 rises, ... */
#define SW_EDGE_VALUES(ch, port, bit, pin) (uint8_t)(1u << (bit)), 0,
static const uint8_t kSwPortAfterEdge[SW_EDGES] = {ARDOP_BOARD_SW_SERVO_PINS(SW_EDGE_VALUES)};
#define SW_PIN_MASK(ch, port, bit, pin) | (uint8_t)(1u << (bit))
#define SW_PINS (uint8_t)(0 ARDOP_BOARD_SW_SERVO_PINS(SW_PIN_MASK))

/* A quiet spell masks every other interrupt source that could be running when a
 * software edge is due: the UART's and the 1 ms tick's (its interrupt waits, it is not
 * lost). */
static inline void quiet_spell(bool quiet) {
  uart_quiet_from_isr(quiet);
  if (quiet) {
    TIMSK0 &= (uint8_t)~_BV(OCIE0A);
  } else {
    TIMSK0 |= _BV(OCIE0A);
  }
}

static volatile uint8_t g_periods; /* counted by the ISR, wraps */
static uint8_t g_periods_taken;    /* main loop's copy of the last count taken */
static volatile uint8_t g_sw_enabled;
static volatile uint8_t g_sw_writing;
static volatile uint16_t g_sw_pending[SW_CHANNELS];
static uint16_t g_sw_active[SW_CHANNELS]; /* ISR-only */
static uint8_t g_sw_edge;                 /* ISR-only: next edge index */
static uint16_t g_sw_left;                /* ISR-only: ticks to the next edge */
static uint8_t g_t2_at_period_start;      /* ISR-only: TCNT2 at the coming BOTTOM */

void servo_timers_init(const uint16_t* pulse_ticks) {
  /* Fast PWM mode 14 (WGMn3:0 = 1110), clock stopped until all are configured. */
  TCCR1A = _BV(WGM11);
  TCCR1B = _BV(WGM13) | _BV(WGM12);
  TCCR3A = _BV(WGM31);
  TCCR3B = _BV(WGM33) | _BV(WGM32);
  TCCR4A = _BV(WGM41);
  TCCR4B = _BV(WGM43) | _BV(WGM42);
  TCCR5A = _BV(WGM51);
  TCCR5B = _BV(WGM53) | _BV(WGM52);
  ICR1 = TOP;
  ICR3 = TOP;
  ICR4 = TOP;
  ICR5 = TOP;
  TCNT1 = WINDOW_START_TICKS; /* inside the write window, so the first write is taken */
  servo_timers_write(pulse_ticks);
  TCNT1 = 0;
  TCNT3 = 0;
  TCNT4 = 0;
  TCNT5 = 0;

  /* Every servo pin an output, low. */
#define PIN_OUTPUT_LOW(ch, port, bit, pin) \
  PORT##port &= (uint8_t) ~(1u << (bit));  \
  DDR##port |= (uint8_t)(1u << (bit));
  ARDOP_BOARD_SERVO_PINS(PIN_OUTPUT_LOW)
#undef PIN_OUTPUT_LOW

  /* Timer2 free-running at the same 2 MHz; its compare schedules the software edges. */
  TCCR2A = 0;
  TCNT2 = 0;
  TIMSK1 = _BV(TOIE1);

  /* Start the four servo timers and Timer2 on the same prescaler edge: equal periods
   * and a fixed phase, so Timer2's count at each period start is known in advance. */
  GTCCR = _BV(TSM) | _BV(PSRSYNC) | _BV(PSRASY);
  TCCR1B |= _BV(CS11);
  TCCR3B |= _BV(CS31);
  TCCR4B |= _BV(CS41);
  TCCR5B |= _BV(CS51);
  TCCR2B = _BV(CS21);
  GTCCR = 0;
}

/* Inside the quiet part of the period, and no period start the main loop has not
 * taken yet (so what it writes is for the period after the one it accounted for). */
static bool in_window(void) {
  uint16_t now = TCNT1;
  return now >= WINDOW_START_TICKS && now <= WINDOW_END_TICKS && g_periods == g_periods_taken;
}

bool servo_timers_write(const uint16_t* pulse_ticks) {
  uint8_t i;
  if (!in_window()) return false;
#define WRITE_OCR(ch, port, bit, pin) OC_OCR_##port##bit = pulse_ticks[ch] - 1;
  ARDOP_BOARD_HW_SERVO_PINS(WRITE_OCR)
#undef WRITE_OCR
  /* The overflow interrupt skips its copy while this flag is set (it keeps the old
   * widths for one period rather than taking a torn one). */
  g_sw_writing = 1;
  for (i = 0; i < SW_CHANNELS; ++i) g_sw_pending[i] = pulse_ticks[ARDOP_BOARD_HW_CHANNELS + i];
  g_sw_writing = 0;
  return true;
}

bool servo_timers_enable(bool on) {
  if (!in_window()) return false;
#define COMPARE_OUTPUT(ch, port, bit, pin)                    \
  if (on) {                                                   \
    OC_TCCR_##port##bit |= _BV(OC_COM_##port##bit);           \
  } else {                                                    \
    OC_TCCR_##port##bit &= (uint8_t)~_BV(OC_COM_##port##bit); \
  }
  ARDOP_BOARD_HW_SERVO_PINS(COMPARE_OUTPUT)
#undef COMPARE_OUTPUT
  g_sw_enabled = on;
  return true;
}

/* A single-byte counter read without disabling interrupts (that would delay the
 * software edges): the ISR only increments. */
uint8_t servo_timers_take_periods(void) {
  uint8_t now = g_periods;
  uint8_t n = (uint8_t)(now - g_periods_taken);
  g_periods_taken = now;
  return n;
}

/* At TOP, one tick before the new period: count it and start the software sequence.
 * About 60 cycles, with interrupts off: nested UART interrupts used to delay it past
 * Timer2's first compare, which then came one 8-bit wrap (128 us) late. No software
 * edge is ever due near TOP (they all lie in the first half of the period), so
 * running blocked costs them nothing. */
ISR(TIMER1_OVF_vect) {
  uint8_t i;
  ++g_periods;
  /* Timer2 counts the same ticks as Timer1, so it has advanced by exactly one period
   * (mod 256) since the last BOTTOM: scheduling from that, not from TCNT2 now, keeps
   * this interrupt's own latency out of the software channels' period. */
  g_t2_at_period_start = (uint8_t)(g_t2_at_period_start + (uint8_t)ARDOP_LIMITS_PERIOD_TICKS);
  if (!g_sw_enabled) return;
  if (!g_sw_writing) {
    for (i = 0; i < SW_CHANNELS; ++i) g_sw_active[i] = g_sw_pending[i];
  }
  g_sw_edge = 0;
  g_sw_left = SW_LEAD_TICKS;
  OCR2A = (uint8_t)(g_t2_at_period_start + SW_ARM_TICKS);
  TIFR2 = _BV(OCF2A);
  TIMSK2 = _BV(OCIE2A);
}

/* The software edges: the port write is the first thing after entry so its latency is
 * the same at every edge and the widths come out exact; the UART interrupts are masked
 * just before each edge so nothing else can be running when it is due.
 * Runs every <= 128 us during the software pulses (about 80 cycles), never in the rest
 * of the period. */
ISR(TIMER2_COMPA_vect) {
  uint16_t chunk;
  if (g_sw_left == 0) {
    uint8_t edge = g_sw_edge;
    uint16_t width;
    SW_PORT = (uint8_t)((SW_PORT & (uint8_t)~SW_PINS) | kSwPortAfterEdge[edge]);
    quiet_spell(false);
    if (edge == SW_EDGES - 1) {
      TIMSK2 = 0;
      return;
    }
    g_sw_edge = (uint8_t)(edge + 1);
    /* After a rise the pulse's width, after a fall the rest of its slot. */
    width = g_sw_active[edge >> 1];
    g_sw_left = (edge & 1) ? (uint16_t)(SW_SLOT_TICKS - width) : width;
  }
  /* Count the 8-bit timer around in stretches of at most 256 ticks, the last one
   * before the edge being the quiet spell. */
  if (g_sw_left <= SW_QUIET_TICKS) {
    quiet_spell(true);
    chunk = g_sw_left;
  } else {
    uint16_t body = g_sw_left - SW_QUIET_TICKS;
    if (body <= 256) {
      chunk = body;
    } else if (body - 256 >= SW_MIN_STRETCH_TICKS) {
      chunk = 256;
    } else {
      chunk = body / 2; /* two stretches of 128..160 instead of 256 and a short one */
    }
  }
  g_sw_left -= chunk;
  if (chunk != 256) OCR2A = (uint8_t)(OCR2A + chunk);
}
