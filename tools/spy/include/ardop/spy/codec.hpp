// Dynamic LCM codec: decodes any message of the catalogue into a Value tree
// from its schema alone (nested types, constant and variable dimensions), and
// encodes a Value tree back, which the tests use to check the decoder against
// lcm-gen's code. Pure and no-throw on the decode path: malformed input is a
// DecodeStatus, never an exception or a read past the buffer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ardop/spy/schema.hpp"

namespace ardop::spy {

// One decoded field, array or message.
struct Value {
  enum class Kind { kInteger, kReal, kBoolean, kString, kBytes, kArray, kStruct };
  Kind kind = Kind::kInteger;
  int64_t integer = 0;  // kInteger (int8_t..int64_t)
  double real = 0.0;    // kReal (float, double)
  bool boolean = false;
  std::string text;                  // kString, and the raw bytes of a byte array (kBytes)
  std::vector<Value> elements;       // kArray: elements; kStruct: fields in member order
  const StructType* type = nullptr;  // kStruct

  // The field named member_name of a kStruct value, nullptr if there is none.
  const Value* field(const std::string& member_name) const;
};

enum class DecodeStatus {
  kOk,
  kTooShort,            // fewer than 8 bytes: no fingerprint
  kUnknownFingerprint,  // not a catalogue type (not an error of the message itself)
  kTruncated,           // the body ends before the schema does
  kBadLength,           // a negative array length
  kBadString,           // a string length below 1 or without its terminating NUL
  kTrailingBytes,       // bytes left after the schema's last field
};
const char* to_string(DecodeStatus status);

// The big-endian fingerprint at the start of data; false if size < 8.
bool read_fingerprint(const uint8_t* data, size_t size, uint64_t* fingerprint);

struct DecodedMessage {
  uint64_t fingerprint = 0;
  const StructType* type = nullptr;  // null unless the fingerprint is known
  Value value;
};

// Decodes a whole message (fingerprint + body). kOk only when the body
// consumed exactly every byte.
DecodeStatus decode_message(const Schema& schema, const uint8_t* data, size_t size,
                            DecodedMessage* out);
// Decodes a body (no fingerprint) of the given type, e.g. a nested struct.
DecodeStatus decode_body(const StructType& type, const Schema& schema, const uint8_t* data,
                         size_t size, Value* out);

// Encodes value (fingerprint + body) as lcm-gen's encode() would. Throws
// std::invalid_argument if value does not fit the schema (test-time use).
std::vector<uint8_t> encode_message(const Schema& schema, const StructType& type,
                                    const Value& value);

}  // namespace ardop::spy
