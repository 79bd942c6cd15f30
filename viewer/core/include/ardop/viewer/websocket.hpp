// The wire protocol of ardop-view, without sockets: SHA-1 and base64 (for the
// RFC 6455 handshake and DevTools screenshots), HTTP/1.1 request parsing with
// a size limit, and an incremental WebSocket frame decoder that enforces the
// rules a server must (client frames masked, no reserved bits, known opcodes,
// control frames short and final, a cap on every message). The server and the
// test clients share it; it is unit-tested directly.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

namespace ardop::viewer {

std::array<uint8_t, 20> sha1(const std::string& data);
std::string base64_encode(const std::string& bytes);
// False on a character outside the base64 alphabet or a bad length.
bool base64_decode(const std::string& text, std::string* bytes);

// Sec-WebSocket-Accept for a client's Sec-WebSocket-Key (RFC 6455 section 4.2.2).
std::string websocket_accept_key(const std::string& client_key);

struct HttpRequest {
  std::string method;                          // "GET"
  std::string path;                            // "/ws", without the query
  std::string query;                           // "token=abc", without the '?'
  std::map<std::string, std::string> headers;  // lower-case names, trimmed values
  std::string header(const std::string& lower_name) const;
};

enum class HttpParse { kIncomplete, kComplete, kMalformed, kTooLarge };

// Parses one request head (up to the blank line) from the start of buffer.
// *consumed is set to the head's length when complete. A head longer than
// max_bytes is kTooLarge; anything not HTTP/1.x is kMalformed.
HttpParse parse_http_request(const std::string& buffer, size_t max_bytes, HttpRequest* out,
                             size_t* consumed);
// The value of name in an application/x-www-form-urlencoded query ("" if absent).
std::string query_parameter(const std::string& query, const std::string& name);
// Case-insensitive search of a comma-separated header value for token.
bool header_has_token(const std::string& value, const std::string& token);

enum class Opcode : uint8_t {
  kContinuation = 0,
  kText = 1,
  kBinary = 2,
  kClose = 8,
  kPing = 9,
  kPong = 10
};

// One frame; mask_key is used only when masked (clients must mask).
std::string encode_frame(Opcode opcode, const std::string& payload, bool masked = false,
                         uint32_t mask_key = 0);
// Close frame payload: a status code and a short reason.
std::string close_payload(uint16_t code, const std::string& reason);

// Close status codes (RFC 6455 section 7.4.1).
constexpr uint16_t kCloseNormal = 1000;
constexpr uint16_t kCloseGoingAway = 1001;
constexpr uint16_t kCloseProtocolError = 1002;
constexpr uint16_t kCloseUnsupported = 1003;
constexpr uint16_t kClosePolicy = 1008;
constexpr uint16_t kCloseTooBig = 1009;

struct WsMessage {
  Opcode opcode = Opcode::kText;  // kText, kBinary, kClose, kPing or kPong
  std::string payload;            // unmasked; fragments joined
};

enum class FrameParse { kIncomplete, kMessage, kProtocolError, kTooLarge };

// Incremental decoder of one direction of a connection. next() takes bytes
// from the front of buffer as frames complete, and reports a whole message
// (fragments reassembled; control frames may arrive between fragments). After
// kProtocolError or kTooLarge the connection must be closed.
class FrameDecoder {
 public:
  // expect_masked: true on the server side (client frames must be masked),
  // false on the client side (server frames must not be).
  FrameDecoder(bool expect_masked, size_t max_message_bytes);

  FrameParse next(std::string& buffer, WsMessage* out);
  const std::string& error() const { return error_; }

 private:
  FrameParse fail(FrameParse kind, const char* why);

  bool expect_masked_;
  size_t max_message_bytes_;
  bool in_fragmented_message_ = false;
  Opcode fragmented_opcode_ = Opcode::kText;
  std::string fragments_;
  std::string error_;
};

}  // namespace ardop::viewer
