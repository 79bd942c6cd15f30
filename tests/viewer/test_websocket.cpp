// The WebSocket and HTTP codec of ardop-view: known vectors (FIPS 180 SHA-1,
// RFC 4648 base64, the RFC 6455 handshake example), round trips, and every
// frame a server must refuse.
#include <gtest/gtest.h>

#include <random>

#include "ardop/viewer/websocket.hpp"

using namespace ardop::viewer;

namespace {
std::string hex(const std::array<uint8_t, 20>& digest) {
  static const char kHex[] = "0123456789abcdef";
  std::string s;
  for (uint8_t b : digest) {
    s.push_back(kHex[b >> 4]);
    s.push_back(kHex[b & 15]);
  }
  return s;
}
}  // namespace

TEST(Sha1, MatchesTheStandardVectors) {
  EXPECT_EQ(hex(sha1("abc")), "a9993e364706816aba3e25717850c26c9cd0d89d");
  EXPECT_EQ(hex(sha1("")), "da39a3ee5e6b4b0d3255bfef95601890afd80709");
  EXPECT_EQ(hex(sha1("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")),
            "84983e441c3bd26ebaae4aa1f95129e5e54670f1");
  EXPECT_EQ(hex(sha1(std::string(1000000, 'a'))), "34aa973cd4c4daa4f61eeb2bdbad27316534016f");
}

TEST(Base64, EncodesTheRfcVectorsAndDecodesThemBack) {
  const char* plain[] = {"", "f", "fo", "foo", "foob", "fooba", "foobar"};
  const char* coded[] = {"", "Zg==", "Zm8=", "Zm9v", "Zm9vYg==", "Zm9vYmE=", "Zm9vYmFy"};
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(base64_encode(plain[i]), coded[i]);
    std::string back;
    ASSERT_TRUE(base64_decode(coded[i], &back));
    EXPECT_EQ(back, plain[i]);
  }
}

TEST(Base64, RejectsTextOutsideTheAlphabet) {
  std::string out;
  EXPECT_FALSE(base64_decode("Zm9", &out));
  EXPECT_FALSE(base64_decode("Zm9*", &out));
  EXPECT_FALSE(base64_decode("Z===", &out));
  EXPECT_FALSE(base64_decode("Zg==Zm9v", &out));
}

TEST(Handshake, AcceptKeyMatchesRfc6455Example) {
  EXPECT_EQ(websocket_accept_key("dGhlIHNhbXBsZSBub25jZQ=="), "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=");
}

TEST(HttpParse, ParsesAnUpgradeRequest) {
  const std::string text =
      "GET /ws?token=abc&x=1 HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\n"
      "Connection: keep-alive, Upgrade\r\nSec-WebSocket-Key: k\r\n\r\nextra";
  HttpRequest request;
  size_t consumed = 0;
  ASSERT_EQ(parse_http_request(text, 8192, &request, &consumed), HttpParse::kComplete);
  EXPECT_EQ(request.method, "GET");
  EXPECT_EQ(request.path, "/ws");
  EXPECT_EQ(query_parameter(request.query, "token"), "abc");
  EXPECT_EQ(query_parameter(request.query, "x"), "1");
  EXPECT_EQ(query_parameter(request.query, "y"), "");
  EXPECT_EQ(request.header("host"), "127.0.0.1:8765");
  EXPECT_TRUE(header_has_token(request.header("connection"), "upgrade"));
  EXPECT_EQ(text.substr(consumed), "extra");
}

TEST(HttpParse, WaitsForTheBlankLineAndRefusesOversizedOrOddHeads) {
  HttpRequest request;
  size_t consumed = 0;
  EXPECT_EQ(parse_http_request("GET / HTTP/1.1\r\nHost: a\r\n", 8192, &request, &consumed),
            HttpParse::kIncomplete);
  EXPECT_EQ(parse_http_request(std::string(9000, 'a'), 8192, &request, &consumed),
            HttpParse::kTooLarge);
  EXPECT_EQ(parse_http_request("GET / SPDY/3\r\n\r\n", 8192, &request, &consumed),
            HttpParse::kMalformed);
  EXPECT_EQ(parse_http_request("GET http://x/ HTTP/1.1\r\n\r\n", 8192, &request, &consumed),
            HttpParse::kMalformed);
  EXPECT_EQ(parse_http_request("GET / HTTP/1.1\r\nno colon\r\n\r\n", 8192, &request, &consumed),
            HttpParse::kMalformed);
}

TEST(FrameDecoder, RoundTripsMaskedFramesOfEverySizeClass) {
  std::mt19937 random(7);
  for (const size_t size : {size_t(0), size_t(5), size_t(125), size_t(126), size_t(65535),
                            size_t(65536), size_t(200000)}) {
    std::string payload(size, '\0');
    for (char& c : payload) c = static_cast<char>(random());
    std::string wire = encode_frame(Opcode::kBinary, payload, true, random());
    FrameDecoder decoder(true, 1u << 20);
    WsMessage message;
    // Fed in two parts: the first half is incomplete.
    std::string buffer = wire.substr(0, wire.size() / 2);
    if (wire.size() / 2 > 0) {
      EXPECT_EQ(decoder.next(buffer, &message), FrameParse::kIncomplete);
    }
    buffer += wire.substr(wire.size() / 2);
    ASSERT_EQ(decoder.next(buffer, &message), FrameParse::kMessage) << size;
    EXPECT_EQ(message.opcode, Opcode::kBinary);
    EXPECT_EQ(message.payload, payload);
    EXPECT_TRUE(buffer.empty());
  }
}

TEST(FrameDecoder, ReassemblesFragmentsAroundAPing) {
  std::string wire = encode_frame(Opcode::kText, "hel", true, 1);
  wire[0] = static_cast<char>(0x01);  // text, not final
  wire += encode_frame(Opcode::kPing, "p", true, 2);
  wire += encode_frame(Opcode::kContinuation, "lo", true, 3);
  FrameDecoder decoder(true, 100);
  WsMessage message;
  ASSERT_EQ(decoder.next(wire, &message), FrameParse::kMessage);
  EXPECT_EQ(message.opcode, Opcode::kPing);
  ASSERT_EQ(decoder.next(wire, &message), FrameParse::kMessage);
  EXPECT_EQ(message.opcode, Opcode::kText);
  EXPECT_EQ(message.payload, "hello");
}

TEST(FrameDecoder, RefusesWhatAServerMustRefuse) {
  WsMessage message;
  {
    std::string unmasked = encode_frame(Opcode::kText, "hi", false);
    FrameDecoder decoder(true, 100);
    EXPECT_EQ(decoder.next(unmasked, &message), FrameParse::kProtocolError);
  }
  {
    std::string reserved = encode_frame(Opcode::kText, "hi", true, 9);
    reserved[0] = static_cast<char>(reserved[0] | 0x40);
    FrameDecoder decoder(true, 100);
    EXPECT_EQ(decoder.next(reserved, &message), FrameParse::kProtocolError);
  }
  {
    std::string opcode = encode_frame(Opcode::kText, "hi", true, 9);
    opcode[0] = static_cast<char>(0x83);
    FrameDecoder decoder(true, 100);
    EXPECT_EQ(decoder.next(opcode, &message), FrameParse::kProtocolError);
  }
  {
    std::string long_ping = encode_frame(Opcode::kPing, std::string(126, 'x'), true, 9);
    FrameDecoder decoder(true, 1000);
    EXPECT_EQ(decoder.next(long_ping, &message), FrameParse::kProtocolError);
  }
  {
    std::string stray = encode_frame(Opcode::kContinuation, "x", true, 9);
    FrameDecoder decoder(true, 100);
    EXPECT_EQ(decoder.next(stray, &message), FrameParse::kProtocolError);
  }
}

TEST(FrameDecoder, RefusesAnOversizedMessageFromItsHeaderAlone) {
  // Only the 10-byte header of a 1 GiB frame: refused before any payload arrives.
  std::string header = encode_frame(Opcode::kText, std::string(70000, 'x'), true, 5).substr(0, 14);
  header[2] = header[3] = header[4] = header[5] = 0;
  header[6] = 0x40;  // 2^30 bytes
  header[7] = header[8] = header[9] = 0;
  FrameDecoder decoder(true, 16384);
  WsMessage message;
  EXPECT_EQ(decoder.next(header, &message), FrameParse::kTooLarge);
}

TEST(FrameDecoder, CountsFragmentsTowardsTheLimit) {
  std::string wire;
  for (int i = 0; i < 3; ++i) {
    std::string part =
        encode_frame(i == 0 ? Opcode::kText : Opcode::kContinuation, std::string(60, 'x'), true, 1);
    part[0] = static_cast<char>(part[0] & 0x7f);  // none final
    wire += part;
  }
  FrameDecoder decoder(true, 150);
  WsMessage message;
  EXPECT_EQ(decoder.next(wire, &message), FrameParse::kTooLarge);
}
