/* Wiring of the ARDOP servo board (an Arduino Mega 2560 at 16 MHz): which pin carries
 * each servo channel, the supply-voltage divider and the clock. Plain data without
 * register names, so both the AVR drivers (firmware/avr/) and the simavr harness
 * (firmware/sim/) read the one table; the robot-specific numbers (pulse limits, baud,
 * timeouts) are not here but in the header generated from config/ardop.yaml. */
#ifndef ARDOP_BOARD_MEGA2560_H
#define ARDOP_BOARD_MEGA2560_H

#define ARDOP_BOARD_MCU "atmega2560"
#define ARDOP_BOARD_F_CPU_HZ 16000000UL

/* Servo timers tick at F_CPU / 8 = 2 MHz: one tick is the protocol's 0.5 us unit. */
#define ARDOP_BOARD_TIMER_PRESCALER 8
#define ARDOP_BOARD_TICKS_PER_US 2

/* The one table of the servo wiring, one row per channel in channel order:
 * X(channel, port letter, port bit, Arduino pin). Channels 0..11 must sit on the
 * output-compare pins of the four 16-bit timers (their edges come from the timer
 * hardware; firmware/avr/servo_timers.c maps each pin to its compare unit and does not
 * build for a pin without one); channels 12..15 on port ARDOP_BOARD_SW_PORT, whose
 * edges the Timer2 compare interrupt writes. The simavr harness watches the same pins. */
#define ARDOP_BOARD_HW_CHANNELS 12
#define ARDOP_BOARD_SW_PORT A
#define ARDOP_BOARD_SERVO_PINS(X) ARDOP_BOARD_HW_SERVO_PINS(X) ARDOP_BOARD_SW_SERVO_PINS(X)
#define ARDOP_BOARD_HW_SERVO_PINS(X) \
  X(0, B, 5, 11)                     \
  X(1, B, 6, 12)                     \
  X(2, B, 7, 13)                     \
  X(3, E, 3, 5)                      \
  X(4, E, 4, 2)                      \
  X(5, E, 5, 3)                      \
  X(6, H, 3, 6)                      \
  X(7, H, 4, 7)                      \
  X(8, H, 5, 8)                      \
  X(9, L, 3, 46)                     \
  X(10, L, 4, 45)                    \
  X(11, L, 5, 44)
#define ARDOP_BOARD_SW_SERVO_PINS(X) \
  X(12, A, 0, 22)                    \
  X(13, A, 1, 23)                    \
  X(14, A, 2, 24)                    \
  X(15, A, 3, 25)

/* Battery voltage: 12 V battery through a 30k/10k divider into ADC0 (pin A0),
 * AVcc (5 V) reference. supply_mv = adc * REF_MV * DIVIDER / 1024. */
#define ARDOP_BOARD_SUPPLY_ADC_CHANNEL 0
#define ARDOP_BOARD_ADC_REF_MV 5000UL
#define ARDOP_BOARD_SUPPLY_DIVIDER 4UL

#endif /* ARDOP_BOARD_MEGA2560_H */
