/* Servo timer driver; see servo_timers.h. Register names live here and in the other
 * firmware/avr drivers only. Fast PWM mode 14 (TOP = ICRn) with non-inverting outputs:
 * a pin rises at BOTTOM and falls when the counter passes OCRn, so a width of w ticks
 * needs OCRn = w - 1, and OCRn is double-buffered by the hardware until BOTTOM. */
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

#define SW_CHANNELS (ARDOP_CHANNEL_COUNT - ARDOP_BOARD_HW_CHANNELS)
#define TOP (ARDOP_LIMITS_PERIOD_TICKS - 1)
/* Widths are written and outputs switched only between the end of the longest pulse
 * and shortly before TOP. The hardware buffers OCRn until BOTTOM anyway, but simavr
 * applies a write at once; inside this window both show it from the next period on,
 * and no pulse is ever cut or stretched. The 12 OCR writes take well under 10 us even
 * with interrupts in between, far less than the guard. */
#define WINDOW_START_TICKS (ARDOP_LIMITS_MAX_PULSE_TICKS + 200)
#define WINDOW_END_TICKS (TOP - 200)
/* The overflow interrupt arms Timer2 for SW_ARM_TICKS after the period start (room for
 * its own latency), and the first software edge follows SW_LEAD_TICKS later, after a
 * normal stretch and a quiet spell. */
#define SW_ARM_TICKS 48
#define SW_LEAD_TICKS 100
/* The other interrupts are masked for the last SW_QUIET_TICKS (18 us) before every
 * software edge, so the edge interrupt never waits behind one of them; the USART's
 * two-byte FIFO holds what arrives meanwhile even at 1 Mbaud (one byte per 10 us).
 * Every other stretch between compare interrupts is at least SW_MIN_STRETCH_TICKS
 * (64 ticks, 512 cycles), far longer than this ISR plus any interrupt ahead of it. */
#define SW_QUIET_TICKS 36
#define SW_MIN_STRETCH_TICKS 64
#if SW_LEAD_TICKS < SW_QUIET_TICKS + SW_MIN_STRETCH_TICKS
#error "the lead to the first software edge must hold a normal stretch and a quiet spell"
#endif
#if SW_ARM_TICKS + SW_LEAD_TICKS + 4 * ARDOP_LIMITS_MAX_PULSE_TICKS > WINDOW_END_TICKS
#error "the four software-timed pulses must fit in one servo period"
#endif

/* PORTA value after each software edge: channel 12 high, ..., channel 15 high, all low. */
static const uint8_t kSwPortAfterEdge[SW_CHANNELS + 1] = {1 << PA0, 1 << PA1, 1 << PA2, 1 << PA3,
                                                          0};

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

  PORTB &= (uint8_t) ~(_BV(PB5) | _BV(PB6) | _BV(PB7));
  PORTE &= (uint8_t) ~(_BV(PE3) | _BV(PE4) | _BV(PE5));
  PORTH &= (uint8_t) ~(_BV(PH3) | _BV(PH4) | _BV(PH5));
  PORTL &= (uint8_t) ~(_BV(PL3) | _BV(PL4) | _BV(PL5));
  PORTA = 0;
  DDRB |= _BV(PB5) | _BV(PB6) | _BV(PB7);
  DDRE |= _BV(PE3) | _BV(PE4) | _BV(PE5);
  DDRH |= _BV(PH3) | _BV(PH4) | _BV(PH5);
  DDRL |= _BV(PL3) | _BV(PL4) | _BV(PL5);
  DDRA |= _BV(PA0) | _BV(PA1) | _BV(PA2) | _BV(PA3);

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

bool servo_timers_write(const uint16_t* pulse_ticks) {
  uint8_t i;
  uint16_t now = TCNT1;
  if (now < WINDOW_START_TICKS || now > WINDOW_END_TICKS) return false;
  OCR1A = pulse_ticks[0] - 1;
  OCR1B = pulse_ticks[1] - 1;
  OCR1C = pulse_ticks[2] - 1;
  OCR3A = pulse_ticks[3] - 1;
  OCR3B = pulse_ticks[4] - 1;
  OCR3C = pulse_ticks[5] - 1;
  OCR4A = pulse_ticks[6] - 1;
  OCR4B = pulse_ticks[7] - 1;
  OCR4C = pulse_ticks[8] - 1;
  OCR5A = pulse_ticks[9] - 1;
  OCR5B = pulse_ticks[10] - 1;
  OCR5C = pulse_ticks[11] - 1;
  /* The overflow interrupt skips its copy while this flag is set (it keeps the old
   * widths for one period rather than taking a torn one). */
  g_sw_writing = 1;
  for (i = 0; i < SW_CHANNELS; ++i) g_sw_pending[i] = pulse_ticks[ARDOP_BOARD_HW_CHANNELS + i];
  g_sw_writing = 0;
  return true;
}

bool servo_timers_enable(bool on) {
  uint16_t now = TCNT1;
  if (now < WINDOW_START_TICKS || now > WINDOW_END_TICKS) return false;
  if (on) {
    TCCR1A |= _BV(COM1A1) | _BV(COM1B1) | _BV(COM1C1);
    TCCR3A |= _BV(COM3A1) | _BV(COM3B1) | _BV(COM3C1);
    TCCR4A |= _BV(COM4A1) | _BV(COM4B1) | _BV(COM4C1);
    TCCR5A |= _BV(COM5A1) | _BV(COM5B1) | _BV(COM5C1);
  } else {
    TCCR1A &= (uint8_t) ~(_BV(COM1A1) | _BV(COM1B1) | _BV(COM1C1));
    TCCR3A &= (uint8_t) ~(_BV(COM3A1) | _BV(COM3B1) | _BV(COM3C1));
    TCCR4A &= (uint8_t) ~(_BV(COM4A1) | _BV(COM4B1) | _BV(COM4C1));
    TCCR5A &= (uint8_t) ~(_BV(COM5A1) | _BV(COM5B1) | _BV(COM5C1));
  }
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
 * About 60 cycles. Non-blocking so it never delays a software edge. */
ISR(TIMER1_OVF_vect, ISR_NOBLOCK) {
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
    PORTA = kSwPortAfterEdge[g_sw_edge];
    quiet_spell(false);
    if (g_sw_edge == SW_CHANNELS) {
      TIMSK2 = 0;
      return;
    }
    g_sw_left = g_sw_active[g_sw_edge];
    ++g_sw_edge;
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
