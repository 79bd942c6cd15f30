/* The serial protocol between the laptop and the Arduino Mega servo board: one C99
 * codec (COBS framing, CRC-32C, streaming decoder, message packing) compiled into the
 * AVR firmware, the controller's serial bridge and the simulator's board impersonation,
 * so the byte layout is written exactly once. No allocation, no I/O, no clock: the
 * caller feeds bytes in and takes frames out. The byte layout is specified in
 * firmware/PROTOCOL.md; keep the two in step. */
#ifndef ARDOP_PROTOCOL_H
#define ARDOP_PROTOCOL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ARDOP_PROTOCOL_VERSION 1
/* Servo channels of the board: the one definition of the count for the whole stack
 * (firmware, simulator, robot description, controller check against it). */
#define ARDOP_CHANNEL_COUNT 16
/* Longest link watchdog timeout SET_WATCHDOG (and serial.link_watchdog) accepts, ms. */
#define ARDOP_WATCHDOG_MAX_MS 60000u
#define ARDOP_MAX_PAYLOAD 64
#define ARDOP_HEADER_SIZE 3 /* seq, type, len */
#define ARDOP_CRC_SIZE 4    /* CRC-32C, little-endian */
#define ARDOP_MAX_PACKET (ARDOP_HEADER_SIZE + ARDOP_MAX_PAYLOAD + ARDOP_CRC_SIZE)
/* COBS adds one code byte per 254 data bytes (one here) plus the 0x00 delimiter. */
#define ARDOP_MAX_ENCODED (ARDOP_MAX_PACKET + 2)

/* Message types. Host to board below 0x80, board to host from 0x80. Stable codes:
 * never renumber, only add. */
typedef enum {
  ARDOP_MSG_PING = 0x01,         /* reply VERSION */
  ARDOP_MSG_SET_TARGETS = 0x02,  /* reply STATUS */
  ARDOP_MSG_SET_LIMITS = 0x03,   /* reply STATUS or NACK */
  ARDOP_MSG_SET_WATCHDOG = 0x04, /* reply STATUS or NACK */
  ARDOP_MSG_ARM = 0x05,          /* reply STATUS or NACK */
  ARDOP_MSG_GET_STATUS = 0x06,   /* reply STATUS */
  ARDOP_MSG_VERSION = 0x81,
  ARDOP_MSG_STATUS = 0x82,
  ARDOP_MSG_NACK = 0x83
} ardop_msg_type_t;

/* Payload size of each message type in bytes, or -1 for an unknown type. */
int ardop_payload_size(uint8_t type);

/* One decoded packet. `len` always equals ardop_payload_size(type) for a frame the
 * decoder returned. */
typedef struct {
  uint8_t seq;  /* host: chosen per request; board: the seq of the request it answers */
  uint8_t type; /* ardop_msg_type_t */
  uint8_t len;  /* payload bytes */
  uint8_t payload[ARDOP_MAX_PAYLOAD];
} ardop_frame_t;

/* CRC-32C (Castagnoli, reflected, init and final xor 0xFFFFFFFF); check("123456789")
 * is 0xE3069283. */
uint32_t ardop_crc32c(const uint8_t* data, size_t size);

/* Encodes `frame` as COBS bytes followed by the 0x00 delimiter into `out`. Returns the
 * number of bytes written, or 0 if `out_cap` is too small or the frame is invalid
 * (len above ARDOP_MAX_PAYLOAD). ARDOP_MAX_ENCODED bytes always suffice. */
size_t ardop_encode(const ardop_frame_t* frame, uint8_t* out, size_t out_cap);

/* What one byte pushed into the decoder produced. Every error value means a frame was
 * dropped and counted; the decoder is already waiting for the next one. */
typedef enum {
  ARDOP_DECODE_PENDING = 0,  /* no complete frame yet (also after an empty frame) */
  ARDOP_DECODE_FRAME,        /* *out holds a valid frame */
  ARDOP_DECODE_ERR_FRAMING,  /* COBS structure broken (a code byte points past the end) */
  ARDOP_DECODE_ERR_OVERSIZE, /* more than ARDOP_MAX_ENCODED bytes without a delimiter */
  ARDOP_DECODE_ERR_LENGTH,   /* too short, len disagrees with the frame or the type */
  ARDOP_DECODE_ERR_CRC,      /* checksum mismatch */
  ARDOP_DECODE_ERR_TYPE      /* good checksum, unknown message type */
} ardop_decode_result_t;

/* Error counters of one decoder; they wrap modulo 2^16. */
typedef struct {
  uint16_t framing;
  uint16_t oversize;
  uint16_t length;
  uint16_t crc;
  uint16_t type;
  uint32_t frames; /* valid frames returned */
} ardop_decoder_stats_t;

typedef struct {
  uint8_t buf[ARDOP_MAX_ENCODED];
  uint8_t size;    /* encoded bytes collected since the last delimiter */
  bool discarding; /* an oversize frame is being skipped up to its delimiter */
  ardop_decoder_stats_t stats;
} ardop_decoder_t;

void ardop_decoder_init(ardop_decoder_t* decoder);
/* Feeds one received byte. On ARDOP_DECODE_FRAME the frame is copied into *out; *out
 * is left untouched otherwise. Constant time per byte except at the delimiter, where
 * the collected frame is decoded and checked (linear in its size). */
ardop_decode_result_t ardop_decoder_push(ardop_decoder_t* decoder, uint8_t byte,
                                         ardop_frame_t* out);

/* ---- Messages ----------------------------------------------------------------------
 * Pulse widths are in half microseconds (0.5 us units), the servo timer's tick. */

/* SET_TARGETS: one target per channel; 0 keeps that channel's previous target.
 * max_step_half_us limits the change of every pulse per servo period (20 ms) for this
 * command on top of the board's own limit; 0 means the board's limit alone. */
typedef struct {
  uint16_t target_half_us[ARDOP_CHANNEL_COUNT];
  uint16_t max_step_half_us;
} ardop_set_targets_t;

/* SET_LIMITS: narrows one channel's pulse range inside the limits compiled into the
 * firmware from the robot description; it can never widen them. */
typedef struct {
  uint8_t channel;
  uint16_t min_half_us;
  uint16_t max_half_us;
} ardop_set_limits_t;

typedef enum {
  ARDOP_WATCHDOG_HOLD = 0, /* keep the last pulses, stop moving */
  ARDOP_WATCHDOG_LIMP = 1  /* stop all pulses and disarm */
} ardop_watchdog_action_t;

/* SET_WATCHDOG: link watchdog timeout and what the board does when it expires. */
typedef struct {
  uint16_t timeout_ms; /* 1..ARDOP_WATCHDOG_MAX_MS */
  uint8_t action;      /* ardop_watchdog_action_t */
} ardop_set_watchdog_t;

/* ARM: 1 arms (pulses start at the current targets), 0 disarms (pulses stop). */
typedef struct {
  uint8_t armed;
} ardop_arm_t;

typedef struct {
  uint8_t protocol_version; /* ARDOP_PROTOCOL_VERSION of the firmware */
  uint8_t channel_count;    /* ARDOP_CHANNEL_COUNT */
  uint32_t build_id;        /* hash of the firmware sources and limits it was built from */
} ardop_version_t;

/* STATUS flag bits. */
#define ARDOP_STATUS_ARMED 0x01u             /* armed by the host */
#define ARDOP_STATUS_OUTPUTS_ON 0x02u        /* pulses are being generated */
#define ARDOP_STATUS_LINK_TIMEOUT 0x04u      /* link watchdog expired since the last STATUS */
#define ARDOP_STATUS_WATCHDOG_LIMP 0x08u     /* configured action is LIMP (else HOLD) */
#define ARDOP_STATUS_RESET_BY_WATCHDOG 0x10u /* last reset came from the AVR watchdog */

typedef struct {
  uint16_t pulse_half_us[ARDOP_CHANNEL_COUNT]; /* pulse of the current period, 0 = none */
  uint8_t flags;                               /* ARDOP_STATUS_* */
  uint8_t last_nack;                           /* last ardop_nack_code_t sent, 0 = none */
  uint32_t frames_ok;                          /* valid frames received since reset */
  uint16_t err_framing;                        /* decoder counters, see ardop_decoder_stats_t */
  uint16_t err_oversize;
  uint16_t err_length;
  uint16_t err_crc;
  uint16_t err_type;
  uint16_t err_payload;    /* valid frames NACKed (any NACK code) */
  uint16_t err_overrun;    /* received bytes lost (UART or buffer overrun) */
  uint16_t clamped;        /* target values clamped to a channel's limits */
  uint16_t watchdog_trips; /* link watchdog expiries */
  uint16_t supply_mv;      /* battery voltage at the ADC divider, mV */
} ardop_status_t;

typedef enum {
  ARDOP_NACK_NONE = 0,
  ARDOP_NACK_BAD_CHANNEL = 1,   /* channel number >= ARDOP_CHANNEL_COUNT */
  ARDOP_NACK_BAD_RANGE = 2,     /* limits outside the compiled limits or min > max */
  ARDOP_NACK_BAD_VALUE = 3,     /* any other field out of its documented range */
  ARDOP_NACK_NOT_A_REQUEST = 4, /* a defined board-to-host type sent to the board */
  ARDOP_NACK_PULSE_OUTSIDE = 5  /* SET_LIMITS: the armed channel's pulse is outside the range */
} ardop_nack_code_t;

typedef struct {
  uint8_t code;          /* ardop_nack_code_t */
  uint8_t rejected_type; /* type of the rejected request */
} ardop_nack_t;

/* Pack functions fill a frame (type, len, payload) with the given seq. Unpack
 * functions return false, leaving *msg unspecified, if the frame has another type or
 * length. They check no value ranges: that is the receiver's job. */
void ardop_pack_empty(uint8_t type, uint8_t seq, ardop_frame_t* frame);
void ardop_pack_set_targets(const ardop_set_targets_t* msg, uint8_t seq, ardop_frame_t* frame);
bool ardop_unpack_set_targets(const ardop_frame_t* frame, ardop_set_targets_t* msg);
void ardop_pack_set_limits(const ardop_set_limits_t* msg, uint8_t seq, ardop_frame_t* frame);
bool ardop_unpack_set_limits(const ardop_frame_t* frame, ardop_set_limits_t* msg);
void ardop_pack_set_watchdog(const ardop_set_watchdog_t* msg, uint8_t seq, ardop_frame_t* frame);
bool ardop_unpack_set_watchdog(const ardop_frame_t* frame, ardop_set_watchdog_t* msg);
void ardop_pack_arm(const ardop_arm_t* msg, uint8_t seq, ardop_frame_t* frame);
bool ardop_unpack_arm(const ardop_frame_t* frame, ardop_arm_t* msg);
void ardop_pack_version(const ardop_version_t* msg, uint8_t seq, ardop_frame_t* frame);
bool ardop_unpack_version(const ardop_frame_t* frame, ardop_version_t* msg);
void ardop_pack_status(const ardop_status_t* msg, uint8_t seq, ardop_frame_t* frame);
bool ardop_unpack_status(const ardop_frame_t* frame, ardop_status_t* msg);
void ardop_pack_nack(const ardop_nack_t* msg, uint8_t seq, ardop_frame_t* frame);
bool ardop_unpack_nack(const ardop_frame_t* frame, ardop_nack_t* msg);

#ifdef __cplusplus
}
#endif

#endif /* ARDOP_PROTOCOL_H */
