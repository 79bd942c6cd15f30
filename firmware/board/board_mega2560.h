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

/* Channels 0..11 are the output-compare pins of the four 16-bit timers (edges made by
 * the timer hardware); channels 12..15 are port A pins whose edges the Timer2 compare
 * interrupt writes. Port letter and bit of each channel, and the Arduino pin number. */
#define ARDOP_BOARD_HW_CHANNELS 12
#define ARDOP_BOARD_SERVO_PORTS "BBBEEEHHHLLLAAAA"
#define ARDOP_BOARD_SERVO_BITS \
  { 5, 6, 7, 3, 4, 5, 3, 4, 5, 3, 4, 5, 0, 1, 2, 3 }
#define ARDOP_BOARD_ARDUINO_PINS \
  { 11, 12, 13, 5, 2, 3, 6, 7, 8, 46, 45, 44, 22, 23, 24, 25 }

/* Battery voltage: 12 V battery through a 30k/10k divider into ADC0 (pin A0),
 * AVcc (5 V) reference. supply_mv = adc * REF_MV * DIVIDER / 1024. */
#define ARDOP_BOARD_SUPPLY_ADC_CHANNEL 0
#define ARDOP_BOARD_ADC_REF_MV 5000UL
#define ARDOP_BOARD_SUPPLY_DIVIDER 4UL

#endif /* ARDOP_BOARD_MEGA2560_H */
