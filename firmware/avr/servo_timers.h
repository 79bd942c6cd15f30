/* Servo pulse generation on the ATmega2560: four 16-bit timers in fast PWM make
 * channels 0..11 entirely in hardware, Timer2's compare interrupt writes the edges of
 * channels 12..15. One 20 ms period for all, started together. */
#ifndef ARDOP_SERVO_TIMERS_H
#define ARDOP_SERVO_TIMERS_H

#include <stdbool.h>
#include <stdint.h>

void servo_timers_init(const uint16_t* pulse_ticks);
/* Takes the next period's pulse widths (0.5 us ticks); false (nothing written) outside
 * the quiet part of the period (after every pulse, before the period ends), where a
 * write could change a pulse in progress or straddle the timers' buffer update. */
bool servo_timers_write(const uint16_t* pulse_ticks);
/* Connects or disconnects the pulses; false (nothing done) unless every pulse of the
 * current period is over, so no pulse is ever cut short or started mid-period. */
bool servo_timers_enable(bool on);
/* Servo periods started since the last call (set by the Timer1 overflow interrupt). */
uint8_t servo_timers_take_periods(void);

#endif
