/* USART0 driver; see uart.h. Double speed (U2X) mode: at 16 MHz 1,000,000 baud is exact
 * (UBRR = 1). Ring indices are 8-bit and the sizes powers of two, so the wrap is a mask
 * and each index has a single writer (ISR or main loop). */
#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "ardop_limits.h"
#include "board_mega2560.h"

#define UBRR_VALUE \
  ((ARDOP_BOARD_F_CPU_HZ + 4UL * ARDOP_LIMITS_BAUD) / (8UL * ARDOP_LIMITS_BAUD) - 1UL)
#define ACTUAL_BAUD (ARDOP_BOARD_F_CPU_HZ / (8UL * (UBRR_VALUE + 1UL)))
/* A baud error beyond 2.5% makes the link unreliable: refuse to build. 1,000,000 is
 * exact at 16 MHz; 115200 comes out 2.1% fast (117647), the Arduino's usual margin. */
#if ACTUAL_BAUD * 1000UL > ARDOP_LIMITS_BAUD * 1025UL || \
    ACTUAL_BAUD * 1000UL < ARDOP_LIMITS_BAUD * 975UL
#error "serial.baud is not reachable within 2.5% at this clock"
#endif

#define RX_SIZE 128u
#define TX_SIZE 128u

static volatile uint8_t g_rx[RX_SIZE];
volatile uint8_t g_uart_rx_head; /* written by the ISR */
volatile uint8_t g_uart_rx_tail; /* written by the main loop */
static volatile uint8_t g_tx[TX_SIZE];
static volatile uint8_t g_tx_head;  /* main loop */
static volatile uint8_t g_tx_tail;  /* ISR */
static volatile uint8_t g_overruns; /* counted by the ISR, wraps */
static uint8_t g_overruns_taken;    /* main loop's copy of the last count taken */
volatile uint8_t g_uart_quiet;      /* set by the servo edge ISR, see uart.h */

void uart_init(void) {
  /* Mode bits before the baud divisor: the hardware does not care, but simavr works
   * out its byte time when UBRR0L is written and would miss U2X. */
  UCSR0A = _BV(U2X0);
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */
  UBRR0 = (uint16_t)UBRR_VALUE;
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

/* One byte in: about 40 cycles, interrupts off throughout (re-enabling them early would
 * let a nested call store the next byte first and swap the two). The servo edge ISR
 * never waits for it: the UART interrupts are masked just before each edge.
 * Shedding: once a byte is lost (full ring, or a hardware overrun), the rest of its
 * frame is dropped too, up to and with its 0x00 delimiter, which is stored as soon as
 * there is room so the decoder counts the damaged frame once and the next frame
 * arrives whole. Under overload whole frames are lost, not bytes of many frames. */
static uint8_t g_rx_shedding; /* ISR-only */
ISR(USART0_RX_vect) {
  uint8_t status = UCSR0A;
  uint8_t byte;
  uint8_t next;
  /* Never on the hardware, but simavr 1.6 can enter this vector once more after the
   * byte was taken; reading UDR0 then would invent a 0x00 (a frame delimiter). */
  if (!(status & _BV(RXC0))) return;
  byte = UDR0;
  if (status & _BV(DOR0)) {
    ++g_overruns;
    g_rx_shedding = 1;
  }
  next = (uint8_t)((g_uart_rx_head + 1u) & (RX_SIZE - 1u));
  if (next == g_uart_rx_tail) {
    ++g_overruns;
    g_rx_shedding = 1;
    return;
  }
  if (g_rx_shedding) {
    if (byte != 0) {
      ++g_overruns;
      return;
    }
    g_rx_shedding = 0;
  }
  g_rx[g_uart_rx_head] = byte;
  g_uart_rx_head = next;
}

/* One byte out: about 40 cycles, interrupts off throughout (UDRE is level-triggered). */
ISR(USART0_UDRE_vect) {
  uint8_t tail = g_tx_tail;
  if (tail == g_tx_head) {
    UCSR0B &= (uint8_t)~_BV(UDRIE0);
    return;
  }
  UDR0 = g_tx[tail];
  g_tx_tail = (uint8_t)((tail + 1u) & (TX_SIZE - 1u));
}

bool uart_read(uint8_t* byte) {
  uint8_t tail = g_uart_rx_tail;
  if (tail == g_uart_rx_head) return false;
  *byte = g_rx[tail];
  g_uart_rx_tail = (uint8_t)((tail + 1u) & (RX_SIZE - 1u));
  return true;
}

uint8_t uart_write(const uint8_t* data, uint8_t size) {
  uint8_t written = 0;
  while (written < size) {
    uint8_t head = g_tx_head;
    uint8_t next = (uint8_t)((head + 1u) & (TX_SIZE - 1u));
    if (next == g_tx_tail) break;
    g_tx[head] = data[written++];
    g_tx_head = next;
  }
  /* In a quiet spell the edge ISR turns UDRIE back on itself. Otherwise with
   * interrupts off for these few cycles, so a quiet spell that begins meanwhile is not
   * undone (and none is delayed: quiet spells only start from interrupts). */
  if (!g_uart_quiet) {
    cli();
    if (!g_uart_quiet) UCSR0B |= _BV(UDRIE0);
    sei();
  }
  return written;
}

uint8_t uart_tx_room(void) {
  return (uint8_t)((TX_SIZE - 1u) - ((uint8_t)(g_tx_head - g_tx_tail) & (TX_SIZE - 1u)));
}

/* A single-byte counter read without disabling interrupts: the ISR only increments. */
uint8_t uart_take_overruns(void) {
  uint8_t now = g_overruns;
  uint8_t n = (uint8_t)(now - g_overruns_taken);
  g_overruns_taken = now;
  return n;
}
