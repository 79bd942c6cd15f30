/* The hardware-independent heart of the servo board: frame handling, per-channel
 * limits, slew limiting and the link watchdog state machine. It sees no register and
 * no clock; the AVR main loop (firmware/avr/main.c) feeds it received bytes, the
 * millisecond time and the servo period ticks, and copies its pulse widths into the
 * timers. The host unit tests drive exactly the same code. */
#ifndef ARDOP_BOARD_LOGIC_H
#define ARDOP_BOARD_LOGIC_H

#include <stdbool.h>
#include <stdint.h>

#include "ardop/protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What the firmware is built with: generated from the robot description
 * (ardop_limits.h) on the board, filled by hand in tests. */
typedef struct {
  uint16_t min_half_us[ARDOP_CHANNEL_COUNT]; /* hard pulse limits, never widened */
  uint16_t max_half_us[ARDOP_CHANNEL_COUNT];
  uint16_t home_half_us[ARDOP_CHANNEL_COUNT]; /* target after reset (the joint's zero) */
  uint16_t slew_half_us[ARDOP_CHANNEL_COUNT]; /* max pulse change per servo period */
  uint16_t watchdog_ms;                       /* default link watchdog timeout */
  uint32_t build_id;                          /* reported by VERSION */
} ardop_board_config_t;

typedef struct {
  ardop_board_config_t config;
  uint16_t min_half_us[ARDOP_CHANNEL_COUNT]; /* active limits (SET_LIMITS narrows) */
  uint16_t max_half_us[ARDOP_CHANNEL_COUNT];
  uint16_t target_half_us[ARDOP_CHANNEL_COUNT];
  uint16_t shown_half_us[ARDOP_CHANNEL_COUNT]; /* pulse output in the current period */
  uint16_t next_half_us[ARDOP_CHANNEL_COUNT];  /* pulse for the next period */
  uint16_t step_half_us;                       /* per-command limit of the last SET_TARGETS */
  bool armed;
  bool link_timeout;       /* link watchdog expired and no valid frame since */
  bool timeout_unreported; /* expired since the last STATUS reply: its LINK_TIMEOUT flag */
  bool reset_by_watchdog;
  uint8_t watchdog_action; /* ardop_watchdog_action_t */
  uint16_t watchdog_ms;
  uint32_t last_frame_ms;
  uint8_t last_nack;
  uint16_t err_payload;
  uint16_t err_overrun;
  uint16_t clamped;
  uint16_t watchdog_trips;
  uint16_t supply_mv;
  ardop_decoder_t decoder;
  ardop_frame_t received; /* last decoded frame; here, not on the per-byte stack */
} ardop_board_t;

/* Starts disarmed with every target at its home pulse. */
void ardop_board_init(ardop_board_t* board, const ardop_board_config_t* config,
                      bool reset_by_watchdog, uint32_t now_ms);

/* Feeds one received byte. Returns true and fills *reply when the byte completed a
 * valid frame that needs an answer (every valid request gets one). */
bool ardop_board_receive(ardop_board_t* board, uint8_t byte, uint32_t now_ms, ardop_frame_t* reply);

/* Checks the link watchdog; call at least once per millisecond. The watchdog only
 * runs while the board is armed (a disarmed board makes no pulses to protect). */
void ardop_board_poll(ardop_board_t* board, uint32_t now_ms);

/* Call once at the start of every servo period: what was `next` is now being shown,
 * and the following period's pulses are stepped towards the targets. */
void ardop_board_period(ardop_board_t* board);
/* The same, for a caller whose outputs may not have taken the last `next` (the AVR
 * writes the timers only in the quiet part of the period): `shown_half_us` is what the
 * outputs really show in the period that starts now, and the next step is taken from
 * there, so the slew limit holds between the pulses really sent. */
void ardop_board_period_shows(ardop_board_t* board, const uint16_t* shown_half_us);

/* Whether pulses are generated at all (armed and not gone limp). */
bool ardop_board_outputs_on(const ardop_board_t* board);

/* Bytes lost before they reached the decoder (UART data overrun, full buffer). */
void ardop_board_count_overrun(ardop_board_t* board, uint16_t bytes);
void ardop_board_set_supply_mv(ardop_board_t* board, uint16_t supply_mv);

void ardop_board_status(const ardop_board_t* board, ardop_status_t* status);

#ifdef __cplusplus
}
#endif

#endif /* ARDOP_BOARD_LOGIC_H */
