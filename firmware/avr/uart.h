/* USART0 (the Mega's USB serial) with interrupt-driven receive and transmit rings. */
#ifndef ARDOP_UART_H
#define ARDOP_UART_H

#include <avr/io.h>
#include <stdbool.h>
#include <stdint.h>

void uart_init(void);
bool uart_read(uint8_t* byte);
/* Whether received bytes are waiting. Inline, because the main loop calls it with
 * interrupts off just before sleeping, which must take as few cycles as possible. */
extern volatile uint8_t g_uart_rx_head;
extern volatile uint8_t g_uart_rx_tail;
static inline bool uart_rx_pending(void) {
  return g_uart_rx_head != g_uart_rx_tail;
}
/* Queues bytes for sending; returns how many fitted (the rest are dropped). */
uint8_t uart_write(const uint8_t* data, uint8_t size);
/* Bytes uart_write() would take now. */
uint8_t uart_tx_room(void);
/* Received bytes lost since the last call (hardware overrun or full ring). */
uint8_t uart_take_overruns(void);
/* Interrupt context only: masks (true) or unmasks (false) both UART interrupts, so
 * that a time-critical edge is not delayed by them; g_uart_quiet tells the main loop
 * that such a quiet spell is on. The USART keeps receiving into its
 * two-byte FIFO meanwhile; keep a quiet spell under 20 us (two bytes at 1 Mbaud).
 * Inline, so the servo edge ISR that calls it saves no extra registers. */
extern volatile uint8_t g_uart_quiet;
static inline void uart_quiet_from_isr(bool quiet) {
  g_uart_quiet = quiet;
  if (quiet) {
    UCSR0B &= (uint8_t) ~(_BV(RXCIE0) | _BV(UDRIE0));
  } else {
    /* UDRIE back on unconditionally: with nothing to send its ISR just turns it off. */
    UCSR0B |= _BV(RXCIE0) | _BV(UDRIE0);
  }
}

#endif
