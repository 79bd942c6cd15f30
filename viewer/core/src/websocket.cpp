// SHA-1 (FIPS 180-4), base64 (RFC 4648), HTTP request heads and WebSocket
// frames (RFC 6455) for ardop-view. Pure functions over strings.
#include "ardop/viewer/websocket.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>

namespace ardop::viewer {
namespace {

uint32_t rotate_left(uint32_t value, int bits) {
  return (value << bits) | (value >> (32 - bits));
}

constexpr char kBase64Alphabet[] =
    "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::string trim(const std::string& text) {
  const size_t first = text.find_first_not_of(" \t");
  if (first == std::string::npos) return "";
  const size_t last = text.find_last_not_of(" \t\r");
  return text.substr(first, last - first + 1);
}

bool is_control(Opcode opcode) {
  return static_cast<uint8_t>(opcode) >= 8;
}

}  // namespace

std::array<uint8_t, 20> sha1(const std::string& data) {
  uint32_t h[5] = {0x67452301, 0xEFCDAB89, 0x98BADCFE, 0x10325476, 0xC3D2E1F0};
  std::string message = data;
  const uint64_t bit_length = static_cast<uint64_t>(data.size()) * 8;
  message.push_back(static_cast<char>(0x80));
  while (message.size() % 64 != 56) message.push_back('\0');
  for (int i = 7; i >= 0; --i) message.push_back(static_cast<char>((bit_length >> (8 * i)) & 0xff));
  for (size_t chunk = 0; chunk < message.size(); chunk += 64) {
    uint32_t w[80];
    for (int i = 0; i < 16; ++i) {
      const auto* p = reinterpret_cast<const unsigned char*>(message.data() + chunk + 4 * i);
      w[i] = (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | p[3];
    }
    for (int i = 16; i < 80; ++i)
      w[i] = rotate_left(w[i - 3] ^ w[i - 8] ^ w[i - 14] ^ w[i - 16], 1);
    uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4];
    for (int i = 0; i < 80; ++i) {
      uint32_t f, k;
      if (i < 20) {
        f = (b & c) | (~b & d);
        k = 0x5A827999;
      } else if (i < 40) {
        f = b ^ c ^ d;
        k = 0x6ED9EBA1;
      } else if (i < 60) {
        f = (b & c) | (b & d) | (c & d);
        k = 0x8F1BBCDC;
      } else {
        f = b ^ c ^ d;
        k = 0xCA62C1D6;
      }
      const uint32_t next = rotate_left(a, 5) + f + e + k + w[i];
      e = d;
      d = c;
      c = rotate_left(b, 30);
      b = a;
      a = next;
    }
    h[0] += a;
    h[1] += b;
    h[2] += c;
    h[3] += d;
    h[4] += e;
  }
  std::array<uint8_t, 20> digest{};
  for (int i = 0; i < 20; ++i) digest[i] = static_cast<uint8_t>(h[i / 4] >> (24 - 8 * (i % 4)));
  return digest;
}

std::string base64_encode(const std::string& bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  const auto byte = [&](size_t k) { return static_cast<uint32_t>(static_cast<uint8_t>(bytes[k])); };
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (byte(i) << 16) | (byte(i + 1) << 8) | byte(i + 2);
    for (int s = 18; s >= 0; s -= 6) out.push_back(kBase64Alphabet[(v >> s) & 63]);
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = byte(i) << 16;
    out.push_back(kBase64Alphabet[(v >> 18) & 63]);
    out.push_back(kBase64Alphabet[(v >> 12) & 63]);
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (byte(i) << 16) | (byte(i + 1) << 8);
    out.push_back(kBase64Alphabet[(v >> 18) & 63]);
    out.push_back(kBase64Alphabet[(v >> 12) & 63]);
    out.push_back(kBase64Alphabet[(v >> 6) & 63]);
    out.push_back('=');
  }
  return out;
}

bool base64_decode(const std::string& text, std::string* bytes) {
  if (text.size() % 4 != 0) return false;
  bytes->clear();
  bytes->reserve(text.size() / 4 * 3);
  for (size_t i = 0; i < text.size(); i += 4) {
    uint32_t v = 0;
    int padding = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = text[i + k];
      uint32_t digit = 0;
      if (c == '=') {
        if (i + 4 != text.size() || k < 2) return false;
        ++padding;
      } else {
        if (padding > 0) return false;
        const char* at = std::strchr(kBase64Alphabet, c);
        if (at == nullptr || c == '\0') return false;
        digit = static_cast<uint32_t>(at - kBase64Alphabet);
      }
      v = (v << 6) | digit;
    }
    bytes->push_back(static_cast<char>((v >> 16) & 0xff));
    if (padding < 2) bytes->push_back(static_cast<char>((v >> 8) & 0xff));
    if (padding < 1) bytes->push_back(static_cast<char>(v & 0xff));
  }
  return true;
}

std::string websocket_accept_key(const std::string& client_key) {
  const auto digest = sha1(client_key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11");
  return base64_encode(std::string(digest.begin(), digest.end()));
}

std::string HttpRequest::header(const std::string& lower_name) const {
  const auto it = headers.find(lower_name);
  return it == headers.end() ? std::string() : it->second;
}

HttpParse parse_http_request(const std::string& buffer, size_t max_bytes, HttpRequest* out,
                             size_t* consumed) {
  const size_t end = buffer.find("\r\n\r\n");
  if (end == std::string::npos) {
    return buffer.size() > max_bytes ? HttpParse::kTooLarge : HttpParse::kIncomplete;
  }
  if (end + 4 > max_bytes) return HttpParse::kTooLarge;
  *out = HttpRequest{};
  const std::string head = buffer.substr(0, end + 2);
  size_t line_end = head.find("\r\n");
  const std::string request_line = head.substr(0, line_end);
  const size_t space1 = request_line.find(' ');
  const size_t space2 = request_line.rfind(' ');
  if (space1 == std::string::npos || space2 == space1) return HttpParse::kMalformed;
  out->method = request_line.substr(0, space1);
  const std::string target = request_line.substr(space1 + 1, space2 - space1 - 1);
  const std::string version = request_line.substr(space2 + 1);
  if (version != "HTTP/1.1" && version != "HTTP/1.0") return HttpParse::kMalformed;
  if (target.empty() || target[0] != '/') return HttpParse::kMalformed;
  for (const char c : request_line) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return HttpParse::kMalformed;
  }
  const size_t question = target.find('?');
  out->path = target.substr(0, question);
  out->query = question == std::string::npos ? "" : target.substr(question + 1);
  size_t pos = line_end + 2;
  while (pos < head.size()) {
    line_end = head.find("\r\n", pos);
    const std::string line = head.substr(pos, line_end - pos);
    pos = line_end + 2;
    const size_t colon = line.find(':');
    if (colon == std::string::npos || colon == 0) return HttpParse::kMalformed;
    const std::string name = lower(line.substr(0, colon));
    if (name.find_first_of(" \t") != std::string::npos) return HttpParse::kMalformed;
    const std::string value = trim(line.substr(colon + 1));
    auto [it, inserted] = out->headers.emplace(name, value);
    if (!inserted) it->second += ", " + value;  // repeated headers are one list
  }
  *consumed = end + 4;
  return HttpParse::kComplete;
}

std::string query_parameter(const std::string& query, const std::string& name) {
  size_t pos = 0;
  while (pos <= query.size()) {
    size_t amp = query.find('&', pos);
    if (amp == std::string::npos) amp = query.size();
    const std::string pair = query.substr(pos, amp - pos);
    const size_t eq = pair.find('=');
    if (pair.substr(0, eq) == name) return eq == std::string::npos ? "" : pair.substr(eq + 1);
    pos = amp + 1;
  }
  return "";
}

bool header_has_token(const std::string& value, const std::string& token) {
  size_t pos = 0;
  const std::string wanted = lower(token);
  while (pos <= value.size()) {
    size_t comma = value.find(',', pos);
    if (comma == std::string::npos) comma = value.size();
    if (lower(trim(value.substr(pos, comma - pos))) == wanted) return true;
    pos = comma + 1;
  }
  return false;
}

std::string encode_frame(Opcode opcode, const std::string& payload, bool masked,
                         uint32_t mask_key) {
  std::string frame;
  frame.reserve(payload.size() + 14);
  frame.push_back(static_cast<char>(0x80 | static_cast<uint8_t>(opcode)));
  const uint8_t mask_bit = masked ? 0x80 : 0;
  const uint64_t n = payload.size();
  if (n < 126) {
    frame.push_back(static_cast<char>(mask_bit | n));
  } else if (n <= 0xffff) {
    frame.push_back(static_cast<char>(mask_bit | 126));
    frame.push_back(static_cast<char>(n >> 8));
    frame.push_back(static_cast<char>(n & 0xff));
  } else {
    frame.push_back(static_cast<char>(mask_bit | 127));
    for (int i = 7; i >= 0; --i) frame.push_back(static_cast<char>((n >> (8 * i)) & 0xff));
  }
  if (!masked) return frame + payload;
  const uint8_t key[4] = {static_cast<uint8_t>(mask_key >> 24),
                          static_cast<uint8_t>(mask_key >> 16), static_cast<uint8_t>(mask_key >> 8),
                          static_cast<uint8_t>(mask_key)};
  for (const uint8_t k : key) frame.push_back(static_cast<char>(k));
  const size_t start = frame.size();
  frame += payload;
  for (size_t i = 0; i < payload.size(); ++i) frame[start + i] ^= static_cast<char>(key[i % 4]);
  return frame;
}

std::string close_payload(uint16_t code, const std::string& reason) {
  std::string payload;
  payload.push_back(static_cast<char>(code >> 8));
  payload.push_back(static_cast<char>(code & 0xff));
  payload += reason.substr(0, 120);  // a control frame carries at most 125 bytes
  return payload;
}

FrameDecoder::FrameDecoder(bool expect_masked, size_t max_message_bytes)
    : expect_masked_(expect_masked), max_message_bytes_(max_message_bytes) {}

FrameParse FrameDecoder::fail(FrameParse kind, const char* why) {
  error_ = why;
  return kind;
}

FrameParse FrameDecoder::next(std::string& buffer, WsMessage* out) {
  while (true) {
    if (buffer.size() < 2) return FrameParse::kIncomplete;
    const auto* p = reinterpret_cast<const uint8_t*>(buffer.data());
    const bool fin = p[0] & 0x80;
    if (p[0] & 0x70) return fail(FrameParse::kProtocolError, "reserved bits set");
    const auto opcode = static_cast<Opcode>(p[0] & 0x0f);
    const uint8_t code = p[0] & 0x0f;
    if (!(code <= 2 || (code >= 8 && code <= 10))) {
      return fail(FrameParse::kProtocolError, "unknown opcode");
    }
    const bool masked = p[1] & 0x80;
    if (masked != expect_masked_) {
      return fail(FrameParse::kProtocolError,
                  expect_masked_ ? "client frame not masked" : "server frame masked");
    }
    uint64_t length = p[1] & 0x7f;
    size_t header = 2;
    if (is_control(opcode) && (length > 125 || !fin)) {
      return fail(FrameParse::kProtocolError, "control frame too long or fragmented");
    }
    if (length == 126) {
      if (buffer.size() < 4) return FrameParse::kIncomplete;
      length = (uint64_t(p[2]) << 8) | p[3];
      header = 4;
    } else if (length == 127) {
      if (buffer.size() < 10) return FrameParse::kIncomplete;
      length = 0;
      for (int i = 0; i < 8; ++i) length = (length << 8) | p[2 + i];
      header = 10;
      if (length >> 63) return fail(FrameParse::kProtocolError, "length with the top bit set");
    }
    // Checked before the payload is buffered: an oversized message is refused
    // from its header, so a client cannot make the server hold it.
    const uint64_t so_far = is_control(opcode) ? 0 : fragments_.size();
    if (length + so_far > max_message_bytes_) {
      return fail(FrameParse::kTooLarge, "message larger than the limit");
    }
    const size_t mask_bytes = masked ? 4 : 0;
    if (buffer.size() < header + mask_bytes + length) return FrameParse::kIncomplete;
    std::string payload = buffer.substr(header + mask_bytes, length);
    if (masked) {
      const uint8_t* key = p + header;
      for (size_t i = 0; i < payload.size(); ++i) payload[i] ^= static_cast<char>(key[i % 4]);
    }
    buffer.erase(0, header + mask_bytes + length);

    if (is_control(opcode)) {
      out->opcode = opcode;
      out->payload = std::move(payload);
      return FrameParse::kMessage;
    }
    if (opcode == Opcode::kContinuation) {
      if (!in_fragmented_message_) {
        return fail(FrameParse::kProtocolError, "continuation without a message");
      }
      fragments_ += payload;
      if (!fin) continue;
      out->opcode = fragmented_opcode_;
      out->payload = std::move(fragments_);
      fragments_.clear();
      in_fragmented_message_ = false;
      return FrameParse::kMessage;
    }
    if (in_fragmented_message_) {
      return fail(FrameParse::kProtocolError, "new message inside a fragmented one");
    }
    if (!fin) {
      in_fragmented_message_ = true;
      fragmented_opcode_ = opcode;
      fragments_ = std::move(payload);
      continue;
    }
    out->opcode = opcode;
    out->payload = std::move(payload);
    return FrameParse::kMessage;
  }
}

}  // namespace ardop::viewer
