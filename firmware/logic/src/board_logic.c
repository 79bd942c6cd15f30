/* Servo board state machine; see ardop/board_logic.h. Every input from the link is
 * checked here before it can reach a pulse: unknown or malformed frames are counted by
 * the decoder, bad values are NACKed and counted, out-of-range targets are clamped and
 * counted. Nothing in this file blocks or allocates. */
#include "ardop/board_logic.h"

#include <string.h>

static uint16_t clamp_u16(uint16_t v, uint16_t lo, uint16_t hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

static uint16_t step_towards(uint16_t from, uint16_t to, uint16_t max_step) {
  if (to > from) return (uint16_t)(to - from > max_step ? from + max_step : to);
  return (uint16_t)(from - to > max_step ? from - max_step : to);
}

static uint16_t channel_step(const ardop_board_t* board, int ch) {
  uint16_t step = board->config.slew_half_us[ch];
  if (board->step_half_us != 0 && board->step_half_us < step) step = board->step_half_us;
  return step;
}

/* Armed, the next pulse steps from the current one towards the target. Disarmed there
 * are no pulses to slew between: the next (first) pulse is the target itself. */
static void plan_next(ardop_board_t* board) {
  int ch;
  if (!board->armed) {
    memcpy(board->next_half_us, board->target_half_us, sizeof(board->next_half_us));
    return;
  }
  for (ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    board->next_half_us[ch] =
        step_towards(board->shown_half_us[ch], board->target_half_us[ch], channel_step(board, ch));
  }
}

void ardop_board_init(ardop_board_t* board, const ardop_board_config_t* config,
                      bool reset_by_watchdog, uint32_t now_ms) {
  int ch;
  memset(board, 0, sizeof(*board));
  board->config = *config;
  for (ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    board->min_half_us[ch] = config->min_half_us[ch];
    board->max_half_us[ch] = config->max_half_us[ch];
    board->target_half_us[ch] =
        clamp_u16(config->home_half_us[ch], config->min_half_us[ch], config->max_half_us[ch]);
    board->shown_half_us[ch] = board->target_half_us[ch];
    board->next_half_us[ch] = board->target_half_us[ch];
  }
  board->reset_by_watchdog = reset_by_watchdog;
  board->watchdog_action = ARDOP_WATCHDOG_HOLD;
  board->watchdog_ms = config->watchdog_ms;
  board->last_frame_ms = now_ms;
  ardop_decoder_init(&board->decoder);
}

bool ardop_board_outputs_on(const ardop_board_t* board) {
  return board->armed;
}

static void nack(ardop_board_t* board, const ardop_frame_t* request, uint8_t code,
                 ardop_frame_t* reply) {
  ardop_nack_t msg;
  msg.code = code;
  msg.rejected_type = request->type;
  board->last_nack = code;
  ++board->err_payload;
  ardop_pack_nack(&msg, request->seq, reply);
}

/* The STATUS that reports a link timeout clears the report: the host sees each one
 * exactly once, whatever frames (PING, NACKed requests) came in between. */
static void status_reply(ardop_board_t* board, uint8_t seq, ardop_frame_t* reply) {
  ardop_status_t status;
  ardop_board_status(board, &status);
  ardop_pack_status(&status, seq, reply);
  board->timeout_unreported = false;
}

/* HOLD: every target becomes the pulse being shown, so nothing moves any more. */
static void hold(ardop_board_t* board) {
  memcpy(board->target_half_us, board->shown_half_us, sizeof(board->target_half_us));
  plan_next(board);
}

static void apply_targets(ardop_board_t* board, const ardop_set_targets_t* msg) {
  int ch;
  for (ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    uint16_t wanted = msg->target_half_us[ch];
    uint16_t allowed;
    if (wanted == 0) continue; /* keep this channel's target */
    allowed = clamp_u16(wanted, board->min_half_us[ch], board->max_half_us[ch]);
    if (allowed != wanted) ++board->clamped;
    board->target_half_us[ch] = allowed;
  }
  board->step_half_us = msg->max_step_half_us;
  plan_next(board);
}

/* Kept out of line: inlined, its locals would make every received byte pay for a
 * large stack frame (on the AVR, register saves on every call). */
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif

static NOINLINE void handle_frame(ardop_board_t* board, const ardop_frame_t* frame,
                                  ardop_frame_t* reply) {
  switch (frame->type) {
    case ARDOP_MSG_PING: {
      ardop_version_t version;
      version.protocol_version = ARDOP_PROTOCOL_VERSION;
      version.channel_count = ARDOP_CHANNEL_COUNT;
      version.build_id = board->config.build_id;
      ardop_pack_version(&version, frame->seq, reply);
      return;
    }
    case ARDOP_MSG_GET_STATUS:
      break;
    case ARDOP_MSG_SET_TARGETS: {
      ardop_set_targets_t msg;
      if (!ardop_unpack_set_targets(frame, &msg)) break;
      apply_targets(board, &msg);
      break;
    }
    case ARDOP_MSG_SET_LIMITS: {
      ardop_set_limits_t msg;
      uint8_t ch;
      if (!ardop_unpack_set_limits(frame, &msg)) break;
      ch = msg.channel;
      if (ch >= ARDOP_CHANNEL_COUNT) {
        nack(board, frame, ARDOP_NACK_BAD_CHANNEL, reply);
        return;
      }
      if (msg.min_half_us > msg.max_half_us || msg.min_half_us < board->config.min_half_us[ch] ||
          msg.max_half_us > board->config.max_half_us[ch]) {
        nack(board, frame, ARDOP_NACK_BAD_RANGE, reply);
        return;
      }
      /* Armed, the pulse can neither jump into a range (the slew limit) nor stay
       * outside it (the limits): the host moves the channel inside first. */
      if (board->armed && (board->shown_half_us[ch] < msg.min_half_us ||
                           board->shown_half_us[ch] > msg.max_half_us ||
                           board->next_half_us[ch] < msg.min_half_us ||
                           board->next_half_us[ch] > msg.max_half_us)) {
        nack(board, frame, ARDOP_NACK_PULSE_OUTSIDE, reply);
        return;
      }
      board->min_half_us[ch] = msg.min_half_us;
      board->max_half_us[ch] = msg.max_half_us;
      /* The target is pulled in; an armed pulse is inside already and stays so. */
      board->target_half_us[ch] =
          clamp_u16(board->target_half_us[ch], msg.min_half_us, msg.max_half_us);
      if (!board->armed) {
        board->shown_half_us[ch] =
            clamp_u16(board->shown_half_us[ch], msg.min_half_us, msg.max_half_us);
      }
      plan_next(board);
      break;
    }
    case ARDOP_MSG_SET_WATCHDOG: {
      ardop_set_watchdog_t msg;
      if (!ardop_unpack_set_watchdog(frame, &msg)) break;
      if (msg.timeout_ms == 0 || msg.timeout_ms > ARDOP_WATCHDOG_MAX_MS ||
          (msg.action != ARDOP_WATCHDOG_HOLD && msg.action != ARDOP_WATCHDOG_LIMP)) {
        nack(board, frame, ARDOP_NACK_BAD_VALUE, reply);
        return;
      }
      board->watchdog_ms = msg.timeout_ms;
      board->watchdog_action = msg.action;
      break;
    }
    case ARDOP_MSG_ARM: {
      ardop_arm_t msg;
      if (!ardop_unpack_arm(frame, &msg)) break;
      if (msg.armed > 1) {
        nack(board, frame, ARDOP_NACK_BAD_VALUE, reply);
        return;
      }
      if (msg.armed && !board->armed) {
        /* The servo's position is unknown until it has a pulse, so the first pulse is
         * the target itself; slewing starts from there. */
        memcpy(board->shown_half_us, board->target_half_us, sizeof(board->shown_half_us));
        memcpy(board->next_half_us, board->target_half_us, sizeof(board->next_half_us));
      }
      board->armed = msg.armed != 0;
      plan_next(board);
      break;
    }
    default:
      /* A defined board-to-host message sent to the board (the decoder drops
       * undefined types, counted in err_type, unanswered). */
      nack(board, frame, ARDOP_NACK_NOT_A_REQUEST, reply);
      return;
  }
  status_reply(board, frame->seq, reply);
}

static NOINLINE void accept_frame(ardop_board_t* board, uint32_t now_ms, ardop_frame_t* reply) {
  board->last_frame_ms = now_ms;
  board->link_timeout = false;
  handle_frame(board, &board->received, reply);
}

bool ardop_board_receive(ardop_board_t* board, uint8_t byte, uint32_t now_ms,
                         ardop_frame_t* reply) {
  if (ardop_decoder_push(&board->decoder, byte, &board->received) != ARDOP_DECODE_FRAME) {
    return false;
  }
  accept_frame(board, now_ms, reply);
  return true;
}

void ardop_board_poll(ardop_board_t* board, uint32_t now_ms) {
  if (!board->armed || board->link_timeout ||
      (uint32_t)(now_ms - board->last_frame_ms) < board->watchdog_ms) {
    return;
  }
  board->link_timeout = true;
  board->timeout_unreported = true;
  ++board->watchdog_trips;
  if (board->watchdog_action == ARDOP_WATCHDOG_LIMP) {
    board->armed = false;
    plan_next(board);
  } else {
    /* Hold where the pulses are now: the next period repeats this one. */
    hold(board);
  }
}

void ardop_board_period_shows(ardop_board_t* board, const uint16_t* shown_half_us) {
  if (shown_half_us != board->shown_half_us) {
    memmove(board->shown_half_us, shown_half_us, sizeof(board->shown_half_us));
  }
  if (board->link_timeout && board->armed) {
    /* Still holding: if the outputs took one more step before the hold reached them,
     * hold there rather than step back. */
    hold(board);
  } else {
    plan_next(board);
  }
}

void ardop_board_period(ardop_board_t* board) {
  ardop_board_period_shows(board, board->next_half_us);
}

void ardop_board_count_overrun(ardop_board_t* board, uint16_t bytes) {
  board->err_overrun = (uint16_t)(board->err_overrun + bytes);
}

void ardop_board_set_supply_mv(ardop_board_t* board, uint16_t supply_mv) {
  board->supply_mv = supply_mv;
}

void ardop_board_status(const ardop_board_t* board, ardop_status_t* status) {
  int ch;
  bool on = ardop_board_outputs_on(board);
  for (ch = 0; ch < ARDOP_CHANNEL_COUNT; ++ch) {
    status->pulse_half_us[ch] = on ? board->shown_half_us[ch] : 0;
  }
  status->flags =
      (uint8_t)((board->armed ? ARDOP_STATUS_ARMED : 0) | (on ? ARDOP_STATUS_OUTPUTS_ON : 0) |
                (board->timeout_unreported ? ARDOP_STATUS_LINK_TIMEOUT : 0) |
                (board->watchdog_action == ARDOP_WATCHDOG_LIMP ? ARDOP_STATUS_WATCHDOG_LIMP : 0) |
                (board->reset_by_watchdog ? ARDOP_STATUS_RESET_BY_WATCHDOG : 0));
  status->last_nack = board->last_nack;
  status->frames_ok = board->decoder.stats.frames;
  status->err_framing = board->decoder.stats.framing;
  status->err_oversize = board->decoder.stats.oversize;
  status->err_length = board->decoder.stats.length;
  status->err_crc = board->decoder.stats.crc;
  status->err_type = board->decoder.stats.type;
  status->err_payload = board->err_payload;
  status->err_overrun = board->err_overrun;
  status->clamped = board->clamped;
  status->watchdog_trips = board->watchdog_trips;
  status->supply_mv = board->supply_mv;
}
