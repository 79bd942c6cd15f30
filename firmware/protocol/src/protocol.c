/* The ARDOP serial codec: COBS framing, CRC-32C and the little-endian message layout
 * of firmware/PROTOCOL.md. Shared verbatim by the AVR firmware and every host process;
 * it therefore uses only C99, fixed-width integers and no library beyond <string.h>. */
#include "ardop/protocol.h"

#include <string.h>

#define SET_TARGETS_SIZE (2 * ARDOP_CHANNEL_COUNT + 2)
#define SET_LIMITS_SIZE 5
#define SET_WATCHDOG_SIZE 3
#define ARM_SIZE 1
#define VERSION_SIZE 6
#define STATUS_SIZE (2 * ARDOP_CHANNEL_COUNT + 2 + 4 + 2 * 10) /* see ardop_pack_status */
#define NACK_SIZE 2

int ardop_payload_size(uint8_t type) {
  switch (type) {
    case ARDOP_MSG_PING:
    case ARDOP_MSG_GET_STATUS:
      return 0;
    case ARDOP_MSG_SET_TARGETS:
      return SET_TARGETS_SIZE;
    case ARDOP_MSG_SET_LIMITS:
      return SET_LIMITS_SIZE;
    case ARDOP_MSG_SET_WATCHDOG:
      return SET_WATCHDOG_SIZE;
    case ARDOP_MSG_ARM:
      return ARM_SIZE;
    case ARDOP_MSG_VERSION:
      return VERSION_SIZE;
    case ARDOP_MSG_STATUS:
      return STATUS_SIZE;
    case ARDOP_MSG_NACK:
      return NACK_SIZE;
    default:
      return -1;
  }
}

/* Byte-wise table of CRC-32C (reflected polynomial 0x82F63B78). On the AVR it lives
 * in flash (1 KB of 256 KB), read with pgm_read_dword, so it costs no RAM; one lookup
 * per byte keeps a 40-byte frame under 2,000 cycles there. */
#if defined(__AVR__)
#include <avr/pgmspace.h>
#define CRC_TABLE_STORAGE const uint32_t PROGMEM
#define CRC_TABLE_READ(index) pgm_read_dword(&kCrc32cTable[index])
#else
#define CRC_TABLE_STORAGE static const uint32_t
#define CRC_TABLE_READ(index) kCrc32cTable[index]
#endif

CRC_TABLE_STORAGE kCrc32cTable[256] = {
    0x00000000u, 0xF26B8303u, 0xE13B70F7u, 0x1350F3F4u, 0xC79A971Fu, 0x35F1141Cu, 0x26A1E7E8u,
    0xD4CA64EBu, 0x8AD958CFu, 0x78B2DBCCu, 0x6BE22838u, 0x9989AB3Bu, 0x4D43CFD0u, 0xBF284CD3u,
    0xAC78BF27u, 0x5E133C24u, 0x105EC76Fu, 0xE235446Cu, 0xF165B798u, 0x030E349Bu, 0xD7C45070u,
    0x25AFD373u, 0x36FF2087u, 0xC494A384u, 0x9A879FA0u, 0x68EC1CA3u, 0x7BBCEF57u, 0x89D76C54u,
    0x5D1D08BFu, 0xAF768BBCu, 0xBC267848u, 0x4E4DFB4Bu, 0x20BD8EDEu, 0xD2D60DDDu, 0xC186FE29u,
    0x33ED7D2Au, 0xE72719C1u, 0x154C9AC2u, 0x061C6936u, 0xF477EA35u, 0xAA64D611u, 0x580F5512u,
    0x4B5FA6E6u, 0xB93425E5u, 0x6DFE410Eu, 0x9F95C20Du, 0x8CC531F9u, 0x7EAEB2FAu, 0x30E349B1u,
    0xC288CAB2u, 0xD1D83946u, 0x23B3BA45u, 0xF779DEAEu, 0x05125DADu, 0x1642AE59u, 0xE4292D5Au,
    0xBA3A117Eu, 0x4851927Du, 0x5B016189u, 0xA96AE28Au, 0x7DA08661u, 0x8FCB0562u, 0x9C9BF696u,
    0x6EF07595u, 0x417B1DBCu, 0xB3109EBFu, 0xA0406D4Bu, 0x522BEE48u, 0x86E18AA3u, 0x748A09A0u,
    0x67DAFA54u, 0x95B17957u, 0xCBA24573u, 0x39C9C670u, 0x2A993584u, 0xD8F2B687u, 0x0C38D26Cu,
    0xFE53516Fu, 0xED03A29Bu, 0x1F682198u, 0x5125DAD3u, 0xA34E59D0u, 0xB01EAA24u, 0x42752927u,
    0x96BF4DCCu, 0x64D4CECFu, 0x77843D3Bu, 0x85EFBE38u, 0xDBFC821Cu, 0x2997011Fu, 0x3AC7F2EBu,
    0xC8AC71E8u, 0x1C661503u, 0xEE0D9600u, 0xFD5D65F4u, 0x0F36E6F7u, 0x61C69362u, 0x93AD1061u,
    0x80FDE395u, 0x72966096u, 0xA65C047Du, 0x5437877Eu, 0x4767748Au, 0xB50CF789u, 0xEB1FCBADu,
    0x197448AEu, 0x0A24BB5Au, 0xF84F3859u, 0x2C855CB2u, 0xDEEEDFB1u, 0xCDBE2C45u, 0x3FD5AF46u,
    0x7198540Du, 0x83F3D70Eu, 0x90A324FAu, 0x62C8A7F9u, 0xB602C312u, 0x44694011u, 0x5739B3E5u,
    0xA55230E6u, 0xFB410CC2u, 0x092A8FC1u, 0x1A7A7C35u, 0xE811FF36u, 0x3CDB9BDDu, 0xCEB018DEu,
    0xDDE0EB2Au, 0x2F8B6829u, 0x82F63B78u, 0x709DB87Bu, 0x63CD4B8Fu, 0x91A6C88Cu, 0x456CAC67u,
    0xB7072F64u, 0xA457DC90u, 0x563C5F93u, 0x082F63B7u, 0xFA44E0B4u, 0xE9141340u, 0x1B7F9043u,
    0xCFB5F4A8u, 0x3DDE77ABu, 0x2E8E845Fu, 0xDCE5075Cu, 0x92A8FC17u, 0x60C37F14u, 0x73938CE0u,
    0x81F80FE3u, 0x55326B08u, 0xA759E80Bu, 0xB4091BFFu, 0x466298FCu, 0x1871A4D8u, 0xEA1A27DBu,
    0xF94AD42Fu, 0x0B21572Cu, 0xDFEB33C7u, 0x2D80B0C4u, 0x3ED04330u, 0xCCBBC033u, 0xA24BB5A6u,
    0x502036A5u, 0x4370C551u, 0xB11B4652u, 0x65D122B9u, 0x97BAA1BAu, 0x84EA524Eu, 0x7681D14Du,
    0x2892ED69u, 0xDAF96E6Au, 0xC9A99D9Eu, 0x3BC21E9Du, 0xEF087A76u, 0x1D63F975u, 0x0E330A81u,
    0xFC588982u, 0xB21572C9u, 0x407EF1CAu, 0x532E023Eu, 0xA145813Du, 0x758FE5D6u, 0x87E466D5u,
    0x94B49521u, 0x66DF1622u, 0x38CC2A06u, 0xCAA7A905u, 0xD9F75AF1u, 0x2B9CD9F2u, 0xFF56BD19u,
    0x0D3D3E1Au, 0x1E6DCDEEu, 0xEC064EEDu, 0xC38D26C4u, 0x31E6A5C7u, 0x22B65633u, 0xD0DDD530u,
    0x0417B1DBu, 0xF67C32D8u, 0xE52CC12Cu, 0x1747422Fu, 0x49547E0Bu, 0xBB3FFD08u, 0xA86F0EFCu,
    0x5A048DFFu, 0x8ECEE914u, 0x7CA56A17u, 0x6FF599E3u, 0x9D9E1AE0u, 0xD3D3E1ABu, 0x21B862A8u,
    0x32E8915Cu, 0xC083125Fu, 0x144976B4u, 0xE622F5B7u, 0xF5720643u, 0x07198540u, 0x590AB964u,
    0xAB613A67u, 0xB831C993u, 0x4A5A4A90u, 0x9E902E7Bu, 0x6CFBAD78u, 0x7FAB5E8Cu, 0x8DC0DD8Fu,
    0xE330A81Au, 0x115B2B19u, 0x020BD8EDu, 0xF0605BEEu, 0x24AA3F05u, 0xD6C1BC06u, 0xC5914FF2u,
    0x37FACCF1u, 0x69E9F0D5u, 0x9B8273D6u, 0x88D28022u, 0x7AB90321u, 0xAE7367CAu, 0x5C18E4C9u,
    0x4F48173Du, 0xBD23943Eu, 0xF36E6F75u, 0x0105EC76u, 0x12551F82u, 0xE03E9C81u, 0x34F4F86Au,
    0xC69F7B69u, 0xD5CF889Du, 0x27A40B9Eu, 0x79B737BAu, 0x8BDCB4B9u, 0x988C474Du, 0x6AE7C44Eu,
    0xBE2DA0A5u, 0x4C4623A6u, 0x5F16D052u, 0xAD7D5351u,
};

static uint32_t crc32c_update(uint32_t crc, const uint8_t* data, size_t size) {
  size_t i;
  for (i = 0; i < size; ++i) crc = (crc >> 8) ^ CRC_TABLE_READ((uint8_t)(crc ^ data[i]));
  return crc;
}

uint32_t ardop_crc32c(const uint8_t* data, size_t size) {
  return crc32c_update(0xFFFFFFFFu, data, size) ^ 0xFFFFFFFFu;
}

static void put_u16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)(v & 0xFFu);
  p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t* p, uint32_t v) {
  put_u16(p, (uint16_t)(v & 0xFFFFu));
  put_u16(p + 2, (uint16_t)(v >> 16));
}

static uint16_t get_u16(const uint8_t* p) {
  return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

static uint32_t get_u32(const uint8_t* p) {
  return (uint32_t)get_u16(p) | ((uint32_t)get_u16(p + 2) << 16);
}

size_t ardop_encode(const ardop_frame_t* frame, uint8_t* out, size_t out_cap) {
  uint8_t packet[ARDOP_MAX_PACKET];
  size_t packet_size;
  size_t code_at = 0; /* where the current group's code byte goes */
  size_t write = 1;
  uint8_t code = 1;
  size_t i;
  uint32_t crc;

  if (frame->len > ARDOP_MAX_PAYLOAD) return 0;
  packet_size = ARDOP_HEADER_SIZE + frame->len + ARDOP_CRC_SIZE;
  /* Worst case: one code byte per 254 data bytes, plus the first, plus the delimiter. */
  if (out_cap < packet_size + packet_size / 254 + 2) return 0;

  packet[0] = frame->seq;
  packet[1] = frame->type;
  packet[2] = frame->len;
  memcpy(packet + ARDOP_HEADER_SIZE, frame->payload, frame->len);
  crc = ardop_crc32c(packet, ARDOP_HEADER_SIZE + frame->len);
  put_u32(packet + ARDOP_HEADER_SIZE + frame->len, crc);

  for (i = 0; i < packet_size; ++i) {
    if (packet[i] == 0) {
      out[code_at] = code;
      code_at = write++;
      code = 1;
    } else {
      out[write++] = packet[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        code_at = write++;
        code = 1;
      }
    }
  }
  out[code_at] = code;
  out[write++] = 0x00;
  return write;
}

void ardop_decoder_init(ardop_decoder_t* decoder) {
  memset(decoder, 0, sizeof(*decoder));
}

/* Decodes COBS in place; returns the decoded size or -1 if a code byte points past the
 * end of the frame. */
static int cobs_decode_in_place(uint8_t* buf, size_t size) {
  size_t read = 0;
  size_t write = 0;
  while (read < size) {
    uint8_t code = buf[read++];
    uint8_t i;
    if (code == 0 || read + code - 1 > size) return -1;
    for (i = 1; i < code; ++i) buf[write++] = buf[read++];
    /* A group shorter than 0xFF ends in an implied zero, except the last one. */
    if (code != 0xFF && read < size) buf[write++] = 0;
  }
  return (int)write;
}

static ardop_decode_result_t check_packet(ardop_decoder_t* decoder, ardop_frame_t* out) {
  int size = cobs_decode_in_place(decoder->buf, decoder->size);
  const uint8_t* p = decoder->buf;
  uint8_t len;
  int expected;
  if (size < 0) return ARDOP_DECODE_ERR_FRAMING;
  if (size < ARDOP_HEADER_SIZE + ARDOP_CRC_SIZE) return ARDOP_DECODE_ERR_LENGTH;
  len = p[2];
  if ((int)len != size - ARDOP_HEADER_SIZE - ARDOP_CRC_SIZE || len > ARDOP_MAX_PAYLOAD) {
    return ARDOP_DECODE_ERR_LENGTH;
  }
  if (ardop_crc32c(p, ARDOP_HEADER_SIZE + len) != get_u32(p + ARDOP_HEADER_SIZE + len)) {
    return ARDOP_DECODE_ERR_CRC;
  }
  expected = ardop_payload_size(p[1]);
  if (expected < 0) return ARDOP_DECODE_ERR_TYPE;
  if (expected != len) return ARDOP_DECODE_ERR_LENGTH;
  out->seq = p[0];
  out->type = p[1];
  out->len = len;
  memcpy(out->payload, p + ARDOP_HEADER_SIZE, len);
  return ARDOP_DECODE_FRAME;
}

/* The slow paths of ardop_decoder_push, out of line so that the per-byte fast path
 * needs no register saves (at 1 Mbaud the AVR has 160 cycles per byte). */
#if defined(__GNUC__)
#define NOINLINE __attribute__((noinline))
#else
#define NOINLINE
#endif

static NOINLINE ardop_decode_result_t start_discarding(ardop_decoder_t* decoder) {
  decoder->discarding = true;
  decoder->size = 0;
  ++decoder->stats.oversize;
  return ARDOP_DECODE_ERR_OVERSIZE;
}

static NOINLINE ardop_decode_result_t end_of_frame(ardop_decoder_t* decoder, ardop_frame_t* out) {
  ardop_decode_result_t result;
  if (decoder->discarding || decoder->size == 0) {
    /* End of a skipped oversize frame, or an empty frame: a sender may send a lone
     * 0x00 to flush a receiver's partial frame. Neither is an error. */
    decoder->discarding = false;
    decoder->size = 0;
    return ARDOP_DECODE_PENDING;
  }
  result = check_packet(decoder, out);
  decoder->size = 0;
  switch (result) {
    case ARDOP_DECODE_FRAME:
      ++decoder->stats.frames;
      break;
    case ARDOP_DECODE_ERR_FRAMING:
      ++decoder->stats.framing;
      break;
    case ARDOP_DECODE_ERR_LENGTH:
      ++decoder->stats.length;
      break;
    case ARDOP_DECODE_ERR_CRC:
      ++decoder->stats.crc;
      break;
    case ARDOP_DECODE_ERR_TYPE:
      ++decoder->stats.type;
      break;
    default:
      break;
  }
  return result;
}

ardop_decode_result_t ardop_decoder_push(ardop_decoder_t* decoder, uint8_t byte,
                                         ardop_frame_t* out) {
  if (byte == 0x00) return end_of_frame(decoder, out);
  if (decoder->discarding) return ARDOP_DECODE_PENDING;
  /* The delimiter is not stored, so a full frame needs ARDOP_MAX_ENCODED - 1 bytes. */
  if (decoder->size >= ARDOP_MAX_ENCODED - 1) return start_discarding(decoder);
  decoder->buf[decoder->size++] = byte;
  return ARDOP_DECODE_PENDING;
}

static void begin(uint8_t type, uint8_t seq, ardop_frame_t* frame) {
  frame->seq = seq;
  frame->type = type;
  frame->len = (uint8_t)ardop_payload_size(type);
}

static bool is(const ardop_frame_t* frame, uint8_t type) {
  return frame->type == type && (int)frame->len == ardop_payload_size(type);
}

void ardop_pack_empty(uint8_t type, uint8_t seq, ardop_frame_t* frame) {
  frame->seq = seq;
  frame->type = type;
  frame->len = 0;
}

void ardop_pack_set_targets(const ardop_set_targets_t* msg, uint8_t seq, ardop_frame_t* frame) {
  int i;
  begin(ARDOP_MSG_SET_TARGETS, seq, frame);
  for (i = 0; i < ARDOP_CHANNEL_COUNT; ++i) put_u16(frame->payload + 2 * i, msg->target_half_us[i]);
  put_u16(frame->payload + 2 * ARDOP_CHANNEL_COUNT, msg->max_step_half_us);
}

bool ardop_unpack_set_targets(const ardop_frame_t* frame, ardop_set_targets_t* msg) {
  int i;
  if (!is(frame, ARDOP_MSG_SET_TARGETS)) return false;
  for (i = 0; i < ARDOP_CHANNEL_COUNT; ++i)
    msg->target_half_us[i] = get_u16(frame->payload + 2 * i);
  msg->max_step_half_us = get_u16(frame->payload + 2 * ARDOP_CHANNEL_COUNT);
  return true;
}

void ardop_pack_set_limits(const ardop_set_limits_t* msg, uint8_t seq, ardop_frame_t* frame) {
  begin(ARDOP_MSG_SET_LIMITS, seq, frame);
  frame->payload[0] = msg->channel;
  put_u16(frame->payload + 1, msg->min_half_us);
  put_u16(frame->payload + 3, msg->max_half_us);
}

bool ardop_unpack_set_limits(const ardop_frame_t* frame, ardop_set_limits_t* msg) {
  if (!is(frame, ARDOP_MSG_SET_LIMITS)) return false;
  msg->channel = frame->payload[0];
  msg->min_half_us = get_u16(frame->payload + 1);
  msg->max_half_us = get_u16(frame->payload + 3);
  return true;
}

void ardop_pack_set_watchdog(const ardop_set_watchdog_t* msg, uint8_t seq, ardop_frame_t* frame) {
  begin(ARDOP_MSG_SET_WATCHDOG, seq, frame);
  put_u16(frame->payload, msg->timeout_ms);
  frame->payload[2] = msg->action;
}

bool ardop_unpack_set_watchdog(const ardop_frame_t* frame, ardop_set_watchdog_t* msg) {
  if (!is(frame, ARDOP_MSG_SET_WATCHDOG)) return false;
  msg->timeout_ms = get_u16(frame->payload);
  msg->action = frame->payload[2];
  return true;
}

void ardop_pack_arm(const ardop_arm_t* msg, uint8_t seq, ardop_frame_t* frame) {
  begin(ARDOP_MSG_ARM, seq, frame);
  frame->payload[0] = msg->armed;
}

bool ardop_unpack_arm(const ardop_frame_t* frame, ardop_arm_t* msg) {
  if (!is(frame, ARDOP_MSG_ARM)) return false;
  msg->armed = frame->payload[0];
  return true;
}

void ardop_pack_version(const ardop_version_t* msg, uint8_t seq, ardop_frame_t* frame) {
  begin(ARDOP_MSG_VERSION, seq, frame);
  frame->payload[0] = msg->protocol_version;
  frame->payload[1] = msg->channel_count;
  put_u32(frame->payload + 2, msg->build_id);
}

bool ardop_unpack_version(const ardop_frame_t* frame, ardop_version_t* msg) {
  if (!is(frame, ARDOP_MSG_VERSION)) return false;
  msg->protocol_version = frame->payload[0];
  msg->channel_count = frame->payload[1];
  msg->build_id = get_u32(frame->payload + 2);
  return true;
}

/* The ten 16-bit fields of STATUS after frames_ok, in wire order. */
#define STATUS_U16_FIELDS 10

static void status_u16_fields(const ardop_status_t* msg, uint16_t* out) {
  out[0] = msg->err_framing;
  out[1] = msg->err_oversize;
  out[2] = msg->err_length;
  out[3] = msg->err_crc;
  out[4] = msg->err_type;
  out[5] = msg->err_payload;
  out[6] = msg->err_overrun;
  out[7] = msg->clamped;
  out[8] = msg->watchdog_trips;
  out[9] = msg->supply_mv;
}

void ardop_pack_status(const ardop_status_t* msg, uint8_t seq, ardop_frame_t* frame) {
  uint8_t* p = frame->payload;
  uint16_t fields[STATUS_U16_FIELDS];
  int i;
  begin(ARDOP_MSG_STATUS, seq, frame);
  for (i = 0; i < ARDOP_CHANNEL_COUNT; ++i, p += 2) put_u16(p, msg->pulse_half_us[i]);
  *p++ = msg->flags;
  *p++ = msg->last_nack;
  put_u32(p, msg->frames_ok);
  p += 4;
  status_u16_fields(msg, fields);
  for (i = 0; i < STATUS_U16_FIELDS; ++i, p += 2) put_u16(p, fields[i]);
}

bool ardop_unpack_status(const ardop_frame_t* frame, ardop_status_t* msg) {
  const uint8_t* p = frame->payload;
  int i;
  if (!is(frame, ARDOP_MSG_STATUS)) return false;
  for (i = 0; i < ARDOP_CHANNEL_COUNT; ++i, p += 2) msg->pulse_half_us[i] = get_u16(p);
  msg->flags = *p++;
  msg->last_nack = *p++;
  msg->frames_ok = get_u32(p);
  p += 4;
  msg->err_framing = get_u16(p);
  msg->err_oversize = get_u16(p + 2);
  msg->err_length = get_u16(p + 4);
  msg->err_crc = get_u16(p + 6);
  msg->err_type = get_u16(p + 8);
  msg->err_payload = get_u16(p + 10);
  msg->err_overrun = get_u16(p + 12);
  msg->clamped = get_u16(p + 14);
  msg->watchdog_trips = get_u16(p + 16);
  msg->supply_mv = get_u16(p + 18);
  return true;
}

void ardop_pack_nack(const ardop_nack_t* msg, uint8_t seq, ardop_frame_t* frame) {
  begin(ARDOP_MSG_NACK, seq, frame);
  frame->payload[0] = msg->code;
  frame->payload[1] = msg->rejected_type;
}

bool ardop_unpack_nack(const ardop_frame_t* frame, ardop_nack_t* msg) {
  if (!is(frame, ARDOP_MSG_NACK)) return false;
  msg->code = frame->payload[0];
  msg->rejected_type = frame->payload[1];
  return true;
}
