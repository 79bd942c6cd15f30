// ardop-spy's pure core against LCM's own generated code: for every catalogue
// type (and a test schema with every array form) the fingerprint computed
// from the .lcm text equals getHash(), a generated message decodes
// dynamically to the values put in and re-encodes to the same bytes, and any
// malformed input is a status, never a crash or a read past the buffer.
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>

#include "ardop/spy/catalogue.hpp"
#include "ardop/spy/codec.hpp"
#include "ardop/spy/format.hpp"
#include "ardop/spy/schema.hpp"
#include "sample_messages.hpp"
#include "spytest/outer_t.hpp"
#include "spytest/shapes_t.hpp"

namespace {

using namespace ardop::spy;
using ardop::testing::catalogue_samples;
using ardop::testing::fill_sample;
using ardop::testing::SampleType;

const Schema& catalogue() {
  static const Schema schema = parse_schema(embedded_catalogue());
  return schema;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

const Schema& test_schema() {
  static const Schema schema = [] {
    std::vector<SourceFile> files;
    for (const char* name :
         {"point_t.lcm", "every_primitive_t.lcm", "shapes_t.lcm", "outer_t.lcm"}) {
      files.push_back({name, read_text(std::string(SPY_TEST_TYPES_DIR) + "/" + name)});
    }
    return parse_schema(files);
  }();
  return schema;
}

Value decode_ok(const Schema& schema, const std::vector<uint8_t>& bytes) {
  DecodedMessage decoded;
  const DecodeStatus status = decode_message(schema, bytes.data(), bytes.size(), &decoded);
  EXPECT_EQ(status, DecodeStatus::kOk) << to_string(status);
  return decoded.value;
}

const Value& at(const Value& value, const std::string& field) {
  const Value* found = value.field(field);
  if (found == nullptr) throw std::runtime_error("no field " + field);
  return *found;
}

spytest::shapes_t make_shapes() {
  spytest::shapes_t msg;
  msg.utime = 1765640000000001;
  msg.kind = spytest::shapes_t::KIND_PATH;
  msg.flags = spytest::shapes_t::FLAG_RED | spytest::shapes_t::FLAG_BIG;
  msg.rows = 2;
  msg.cols = 3;
  msg.grid = {{1.5, -2.5, 3.25}, {4.0, 5.125, -6.0}};
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 3; ++j) msg.fixed[i][j] = -100 * i + j;
  }
  msg.mixed = {{0.5f, 0.25f, 0.125f}, {-1.0f, 2.0f, -3.0f}};
  for (int i = 0; i < 4; ++i) msg.corners[i] = {0.1 * i, -0.2 * i, 0.5f + i};
  msg.num_points = 2;
  msg.path = {{7.0, 8.0, 0.75f}, {-9.0, 10.5, 1.0f}};
  msg.labels = {{"a", "bb"}, {"ccc", ""}, {"dddd", "e"}};
  msg.blob = {0x00, 0xff};
  msg.all.utime = 42;
  msg.all.i8 = -8;
  msg.all.i16 = -1600;
  msg.all.i32 = -320000;
  msg.all.i64 = -6400000000000LL;
  msg.all.b = 0xab;
  msg.all.f = 1.25f;
  msg.all.d = -2.0e-7;
  msg.all.s = "h\xc3\xa9llo";
  msg.all.flag = 1;
  msg.origin = {0.0, -0.0, -1.5f};
  return msg;
}

TEST(SpySchema, FingerprintOfEveryCatalogueTypeEqualsGeneratedGetHash) {
  ASSERT_EQ(catalogue().types().size(), catalogue_samples().size());
  for (const SampleType& sample : catalogue_samples()) {
    const StructType* type = catalogue().find("ardop." + sample.name);
    ASSERT_NE(type, nullptr) << sample.name;
    EXPECT_EQ(type->fingerprint, sample.fingerprint) << sample.name;
    EXPECT_EQ(catalogue().find_by_fingerprint(sample.fingerprint), type) << sample.name;
  }
}

TEST(SpySchema, FingerprintsOfEveryArrayFormEqualGeneratedGetHash) {
  EXPECT_EQ(test_schema().find("spytest.point_t")->fingerprint,
            static_cast<uint64_t>(spytest::point_t::getHash()));
  EXPECT_EQ(test_schema().find("spytest.every_primitive_t")->fingerprint,
            static_cast<uint64_t>(spytest::every_primitive_t::getHash()));
  EXPECT_EQ(test_schema().find("spytest.shapes_t")->fingerprint,
            static_cast<uint64_t>(spytest::shapes_t::getHash()));
  EXPECT_EQ(test_schema().find("spytest.outer_t")->fingerprint,
            static_cast<uint64_t>(spytest::outer_t::getHash()));
}

TEST(SpySchema, ConstNamedDimensionHashesAsItsValue) {
  // Newer lcm-gen accepts a const as an array size and hashes its literal
  // value; the fingerprint must not depend on which spelling was used.
  const std::string with_const = "package p; struct a_t { const int32_t N = 4; double v[N]; }";
  const std::string with_number = "package p; struct a_t { double v[4]; }";
  const Schema a = parse_schema({{"a.lcm", with_const}});
  const Schema b = parse_schema({{"b.lcm", with_number}});
  EXPECT_EQ(a.find("p.a_t")->fingerprint, b.find("p.a_t")->fingerprint);
  EXPECT_FALSE(a.find("p.a_t")->members[0].dimensions[0].variable);
  EXPECT_EQ(a.find("p.a_t")->members[0].dimensions[0].constant_size, 4);
}

TEST(SpySchema, ConstDeclarationsAreParsedWithTheirValues) {
  const StructType& type = *test_schema().find("spytest.shapes_t");
  ASSERT_EQ(type.constants.size(), 6u);
  EXPECT_EQ(type.constants[0].name, "NUM_CORNERS");
  EXPECT_EQ(type.constants[0].integer, int64_t{spytest::shapes_t::NUM_CORNERS});
  EXPECT_EQ(type.constants[3].name, "KIND_PATH");
  EXPECT_EQ(type.constants[3].integer, int64_t{spytest::shapes_t::KIND_PATH});
  EXPECT_EQ(type.constants[5].name, "FLAG_BIG");
  EXPECT_EQ(type.constants[5].integer, int64_t{spytest::shapes_t::FLAG_BIG});

  // lcm-gen 1.3.1's C++ cannot compile a double const, so that form is checked here alone.
  const Schema reals =
      parse_schema({{"r.lcm",
                     "package p; struct r_t { const double SCALE = 2.5e-3; const float G = -9.81; "
                     "int8_t x; }"}});
  ASSERT_EQ(reals.find("p.r_t")->constants.size(), 2u);
  EXPECT_DOUBLE_EQ(reals.find("p.r_t")->constants[0].real, 2.5e-3);
  EXPECT_DOUBLE_EQ(reals.find("p.r_t")->constants[1].real, -9.81);
}

TEST(SpySchema, ErrorNamesTheFileAndLine) {
  const std::string text = "package p;\nstruct a_t {\n  int32_t n;\n  double v[m];\n}\n";
  try {
    parse_schema({{"bad_t.lcm", text}});
    FAIL() << "an undeclared array size was accepted";
  } catch (const SchemaError& error) {
    EXPECT_NE(std::string(error.what()).find("bad_t.lcm:4:"), std::string::npos) << error.what();
  }
  EXPECT_THROW(parse_schema({{"x.lcm", "package p; struct a_t { q_t inner; }"}}), SchemaError);
  EXPECT_THROW(parse_schema({{"y.lcm", "package p; struct a_t { int32_t n }"}}), SchemaError);
}

TEST(SpyCodec, EveryCatalogueSampleDecodesAndReencodesToTheSameBytes) {
  for (const SampleType& sample : catalogue_samples()) {
    DecodedMessage decoded;
    ASSERT_EQ(decode_message(catalogue(), sample.encoded.data(), sample.encoded.size(), &decoded),
              DecodeStatus::kOk)
        << sample.name;
    ASSERT_NE(decoded.type, nullptr);
    EXPECT_EQ(decoded.type->name, sample.name);
    EXPECT_EQ(encode_message(catalogue(), *decoded.type, decoded.value), sample.encoded)
        << sample.name;
  }
}

TEST(SpyCodec, CatalogueFieldsHoldTheValuesPutIn) {
  ardop::joint_state_t state;
  fill_sample(&state);
  const Value js = decode_ok(catalogue(), ardop::testing::encode(state));
  EXPECT_EQ(at(js, "utime").integer, state.utime);
  EXPECT_EQ(at(js, "num_joints").integer, state.num_joints);
  ASSERT_EQ(at(js, "name").elements.size(), state.name.size());
  for (size_t i = 0; i < state.name.size(); ++i) {
    EXPECT_EQ(at(js, "name").elements[i].text, state.name[i]);
    EXPECT_EQ(at(js, "position").elements[i].real, state.position[i]);
    EXPECT_EQ(at(js, "effort").elements[i].real, state.effort[i]);
  }

  ardop::detections_t detections;
  fill_sample(&detections);
  const Value det = decode_ok(catalogue(), ardop::testing::encode(detections));
  for (size_t i = 0; i < detections.bbox.size(); ++i) {
    EXPECT_EQ(at(det, "confidence").elements[i].real, detections.confidence[i]);
    for (size_t k = 0; k < 4; ++k) {
      EXPECT_EQ(at(det, "bbox").elements[i].elements[k].integer, detections.bbox[i][k]);
    }
    for (size_t k = 0; k < 9; ++k) {
      EXPECT_EQ(at(det, "covariance").elements[i].elements[k].real, detections.covariance[i][k]);
    }
  }

  ardop::plan_response_t plan;
  fill_sample(&plan);
  const Value pr = decode_ok(catalogue(), ardop::testing::encode(plan));
  EXPECT_EQ(at(pr, "error_code").integer, plan.error_code);
  EXPECT_EQ(at(pr, "executed").boolean, plan.executed != 0);
  const Value& trajectory = at(pr, "trajectory");
  EXPECT_EQ(trajectory.kind, Value::Kind::kStruct);
  EXPECT_EQ(at(trajectory, "trajectory_id").integer, plan.trajectory.trajectory_id);
  EXPECT_EQ(at(trajectory, "joint_names").elements[2].text, plan.trajectory.joint_names[2]);
  for (int p = 0; p < plan.trajectory.num_points; ++p) {
    for (int j = 0; j < plan.trajectory.num_joints; ++j) {
      EXPECT_EQ(at(trajectory, "positions").elements[p].elements[j].real,
                plan.trajectory.positions[p][j]);
      EXPECT_EQ(at(trajectory, "velocities").elements[p].elements[j].real,
                plan.trajectory.velocities[p][j]);
    }
  }

  ardop::ik_request_t ik;
  fill_sample(&ik);
  const Value ikv = decode_ok(catalogue(), ardop::testing::encode(ik));
  EXPECT_EQ(at(ikv, "arm").integer, ik.arm);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(at(ikv, "seed").elements[i].real, ik.seed[i]);

  ardop::image_t image;
  fill_sample(&image);
  const Value img = decode_ok(catalogue(), ardop::testing::encode(image));
  EXPECT_EQ(at(img, "data").kind, Value::Kind::kBytes);
  EXPECT_EQ(at(img, "data").text, std::string(image.data.begin(), image.data.end()));
}

TEST(SpyCodec, EveryArrayFormHoldsTheValuesPutIn) {
  const spytest::shapes_t msg = make_shapes();
  const Value v = decode_ok(test_schema(), ardop::testing::encode(msg));
  for (int i = 0; i < msg.rows; ++i) {
    for (int j = 0; j < msg.cols; ++j) {
      EXPECT_EQ(at(v, "grid").elements[i].elements[j].real, msg.grid[i][j]);
    }
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(at(v, "mixed").elements[i].elements[j].real, msg.mixed[i][j]);
    }
  }
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 3; ++j)
      EXPECT_EQ(at(v, "fixed").elements[i].elements[j].integer, msg.fixed[i][j]);
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(at(at(v, "corners").elements[i], "y").real, msg.corners[i].y);
    EXPECT_EQ(at(at(v, "corners").elements[i], "weight").real, msg.corners[i].weight);
  }
  EXPECT_EQ(at(at(v, "path").elements[1], "x").real, msg.path[1].x);
  EXPECT_EQ(at(v, "labels").elements[2].elements[0].text, "dddd");
  EXPECT_EQ(at(v, "labels").elements[1].elements[1].text, "");
  EXPECT_EQ(at(v, "blob").text, std::string("\x00\xff", 2));
  const Value& all = at(v, "all");
  EXPECT_EQ(at(all, "i8").integer, msg.all.i8);
  EXPECT_EQ(at(all, "i16").integer, msg.all.i16);
  EXPECT_EQ(at(all, "i32").integer, msg.all.i32);
  EXPECT_EQ(at(all, "i64").integer, msg.all.i64);
  EXPECT_EQ(at(all, "b").integer, msg.all.b);
  EXPECT_EQ(at(all, "f").real, msg.all.f);
  EXPECT_EQ(at(all, "d").real, msg.all.d);
  EXPECT_EQ(at(all, "s").text, msg.all.s);
  EXPECT_TRUE(at(all, "flag").boolean);
  EXPECT_EQ(at(at(v, "origin"), "weight").real, msg.origin.weight);

  spytest::outer_t outer;
  outer.num_shapes = 2;
  outer.shapes = {make_shapes(), make_shapes()};
  outer.shapes[1].path.push_back({1.0, 2.0, 3.0f});
  outer.shapes[1].blob.push_back(7);
  outer.shapes[1].num_points = 3;
  outer.pairs = {{{1, 2, 3}, {4, 5, 6}}, {{7, 8, 9}, {10, 11, 12}}};
  const std::vector<uint8_t> bytes = ardop::testing::encode(outer);
  const Value o = decode_ok(test_schema(), bytes);
  EXPECT_EQ(at(at(o, "shapes").elements[1], "path").elements.size(), 3u);
  EXPECT_EQ(at(at(o, "pairs").elements[1].elements[0], "y").real, 8.0);
  EXPECT_EQ(encode_message(test_schema(), *test_schema().find("spytest.outer_t"), o), bytes);
}

TEST(SpyCodec, EveryTruncationIsAnErrorNeverACrash) {
  for (const SampleType& sample : catalogue_samples()) {
    // Every cut of the small messages; a spread of cuts of the big image.
    const size_t step = sample.encoded.size() > 4096 ? 97 : 1;
    for (size_t size = 0; size < sample.encoded.size(); size += step) {
      DecodedMessage decoded;
      const DecodeStatus status =
          decode_message(catalogue(), sample.encoded.data(), size, &decoded);
      EXPECT_NE(status, DecodeStatus::kOk) << sample.name << " cut at " << size;
      if (size < 8) {
        EXPECT_EQ(status, DecodeStatus::kTooShort);
      }
    }
    std::vector<uint8_t> longer = sample.encoded;
    longer.push_back(0);
    DecodedMessage decoded;
    EXPECT_EQ(decode_message(catalogue(), longer.data(), longer.size(), &decoded),
              DecodeStatus::kTrailingBytes)
        << sample.name;
  }
}

TEST(SpyCodec, RandomBodiesBehindEveryFingerprintDecodeConsistentlyOrFail) {
  std::mt19937 random(20261213);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> length(0, 300);
  for (const SampleType& sample : catalogue_samples()) {
    for (int trial = 0; trial < 300; ++trial) {
      std::vector<uint8_t> data(sample.encoded.begin(), sample.encoded.begin() + 8);
      const int body = length(random);
      for (int i = 0; i < body; ++i) data.push_back(static_cast<uint8_t>(byte(random)));
      DecodedMessage decoded;
      if (decode_message(catalogue(), data.data(), data.size(), &decoded) == DecodeStatus::kOk) {
        // What the spy accepts, the generated code accepts too, and the
        // values the spy read encode to what the generated code reads back.
        std::vector<uint8_t> reencoded;
        ASSERT_TRUE(sample.decode_and_reencode(data.data(), data.size(), &reencoded))
            << sample.name << ": the spy accepted what the generated code rejects";
        const std::vector<uint8_t> spy_bytes =
            encode_message(catalogue(), *decoded.type, decoded.value);
        ASSERT_TRUE(sample.decode_and_reencode(spy_bytes.data(), spy_bytes.size(), &reencoded));
        EXPECT_EQ(spy_bytes, reencoded) << sample.name;
      }
    }
  }
}

TEST(SpyCodec, HugeLengthIsRejectedWithoutAllocating) {
  ardop::joint_state_t state;
  fill_sample(&state);
  std::vector<uint8_t> bytes = ardop::testing::encode(state);
  // num_joints follows the fingerprint and utime: make it 2^31 - 1.
  bytes[16] = 0x7f;
  bytes[17] = bytes[18] = bytes[19] = 0xff;
  DecodedMessage decoded;
  EXPECT_EQ(decode_message(catalogue(), bytes.data(), bytes.size(), &decoded),
            DecodeStatus::kTruncated);
  bytes[16] = 0x80;  // negative
  EXPECT_EQ(decode_message(catalogue(), bytes.data(), bytes.size(), &decoded),
            DecodeStatus::kBadLength);

  // An int64_t length of 2^62 structs, whose byte count would overflow 64 bits.
  std::vector<uint8_t> shapes = ardop::testing::encode(make_shapes());
  const size_t num_points_at = 8 + 8 + 1 + 2 + 2 + 1 + 2 * 3 * 8 + 2 * 3 * 4 + 2 * 3 * 4 + 4 * 20;
  ASSERT_EQ(shapes[num_points_at + 7], 2);  // the sample has 2 points
  shapes[num_points_at] = 0x40;
  EXPECT_EQ(decode_message(test_schema(), shapes.data(), shapes.size(), &decoded),
            DecodeStatus::kTruncated);
}

TEST(SpyCodec, UnknownFingerprintIsReportedWithTheFingerprint) {
  const std::vector<uint8_t> bytes = {0x01, 0x23, 0x45, 0x67, 0x89, 0xab, 0xcd, 0xef, 0x00};
  DecodedMessage decoded;
  EXPECT_EQ(decode_message(catalogue(), bytes.data(), bytes.size(), &decoded),
            DecodeStatus::kUnknownFingerprint);
  EXPECT_EQ(decoded.fingerprint, 0x0123456789abcdefULL);
  EXPECT_EQ(decoded.type, nullptr);
}

TEST(SpyFormat, PrintsEveryFieldByNameWithConstNames) {
  ardop::controller_status_t status;
  fill_sample(&status);
  const std::string text =
      format_fields(decode_ok(catalogue(), ardop::testing::encode(status)), FormatOptions{});
  const StructType& type = *catalogue().find("ardop.controller_status_t");
  for (const Member& member : type.members) {
    EXPECT_NE(text.find("  " + member.name + ": "), std::string::npos) << member.name;
  }
  EXPECT_NE(text.find("mode: 2 (MODE_FOLLOWING)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("faults: 5 (FAULT_SERIAL_LINK|FAULT_LIMIT)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("link_state: 2 (LINK_DEGRADED)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("fault_text: \"left_s1 at its upper limit\"\n"), std::string::npos) << text;
}

TEST(SpyFormat, NestedTypesIndentAndLongArraysShorten) {
  ardop::plan_response_t plan;
  fill_sample(&plan);
  FormatOptions options;
  options.max_array_elements = 2;
  const std::string text =
      format_fields(decode_ok(catalogue(), ardop::testing::encode(plan)), options);
  EXPECT_NE(text.find("  trajectory:\n    utime: "), std::string::npos) << text;
  EXPECT_NE(text.find("    joint_names: [\"right_s0\", \"right_s1\", ... (1 more)]\n"),
            std::string::npos)
      << text;
  EXPECT_NE(
      text.find("    positions: [[-0.5, -0.375, ... (1 more)], [-0.25, -0.125, ... (1 more)], "
                "... (2 more)]\n"),
      std::string::npos)
      << text;

  ardop::detections_t detections;
  fill_sample(&detections);
  const std::string det =
      format_fields(decode_ok(catalogue(), ardop::testing::encode(detections)), FormatOptions{});
  EXPECT_NE(det.find("confidence: [0.97, 0.5, 0.125]\n"), std::string::npos) << det;
}

}  // namespace
