/* libFuzzer target for the streaming decoder (firmware/protocol): any byte stream must
 * leave the decoder consistent, every returned frame must re-encode to bytes that
 * decode to the same frame, and nothing may read or write out of bounds (built with
 * AddressSanitizer and UBSan). Built only with clang; `make test` runs it briefly, the
 * target fuzz_protocol_decoder_long runs it for ten minutes. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ardop/protocol.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ardop_decoder_t decoder;
  ardop_decoder_t check;
  size_t i;
  ardop_decoder_init(&decoder);
  ardop_decoder_init(&check);
  for (i = 0; i < size; ++i) {
    ardop_frame_t frame;
    ardop_decode_result_t result = ardop_decoder_push(&decoder, data[i], &frame);
    if (decoder.size > ARDOP_MAX_ENCODED) abort();
    if (result == ARDOP_DECODE_FRAME) {
      uint8_t wire[ARDOP_MAX_ENCODED];
      size_t n = ardop_encode(&frame, wire, sizeof(wire));
      size_t k;
      int decoded = 0;
      if (n == 0 || frame.len != ardop_payload_size(frame.type)) abort();
      for (k = 0; k < n; ++k) {
        ardop_frame_t again;
        if (ardop_decoder_push(&check, wire[k], &again) == ARDOP_DECODE_FRAME) {
          if (again.seq != frame.seq || again.type != frame.type || again.len != frame.len ||
              memcmp(again.payload, frame.payload, frame.len) != 0) {
            abort();
          }
          decoded = 1;
        }
      }
      if (!decoded) abort();
    }
  }
  return 0;
}
