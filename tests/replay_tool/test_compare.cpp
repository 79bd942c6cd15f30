// The replay comparison: messages encoded by lcm-gen's code and decoded from
// the catalogue compare equal to themselves, the first difference names the
// field path with indices and both values, tolerances and ignore rules apply
// by the most specific path, and the schedule pairs each input with the
// outputs recorded after it.
#include <gtest/gtest.h>

#include "ardop/ik_response_t.hpp"
#include "ardop/plan_response_t.hpp"
#include "ardop/replay/compare.hpp"
#include "ardop/spy/catalogue.hpp"

namespace {

using namespace ardop;
using namespace ardop::replay;

const spy::Schema& schema() {
  static const spy::Schema s = spy::parse_schema(spy::embedded_catalogue());
  return s;
}

template <class Msg>
spy::Value decoded(const Msg& msg) {
  std::vector<uint8_t> bytes(msg.getEncodedSize());
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  spy::DecodedMessage out;
  EXPECT_EQ(spy::decode_message(schema(), bytes.data(), bytes.size(), &out),
            spy::DecodeStatus::kOk);
  return out.value;
}

ik_response_t sample_ik() {
  ik_response_t msg{};
  msg.utime = 1000;
  msg.request_id = 7;
  msg.error_code = ik_response_t::OK;
  msg.num_solutions = 2;
  msg.solutions = {{0.1, 0.2, 0.3, 0.4, 0.5, 0.6}, {0.6, 0.5, 0.4, 0.3, 0.2, 0.1}};
  msg.solve_time_s = 1e-4;
  return msg;
}

TEST(ReplayCompare, SameMessageHasNoDifference) {
  EXPECT_FALSE(first_difference(decoded(sample_ik()), decoded(sample_ik()), Tolerances{}));
}

TEST(ReplayCompare, FirstDifferenceNamesTheFieldWithIndices) {
  ik_response_t changed = sample_ik();
  changed.solutions[1][3] += 1e-6;
  changed.solve_time_s = 2e-4;  // also differs, but comes after solutions
  const auto d = first_difference(decoded(sample_ik()), decoded(changed), Tolerances{});
  ASSERT_TRUE(d);
  EXPECT_EQ(d->field, "solutions[1][3]");
  EXPECT_EQ(std::stod(d->recorded), sample_ik().solutions[1][3]);  // printed to round-trip
  EXPECT_EQ(std::stod(d->replayed), changed.solutions[1][3]);
}

TEST(ReplayCompare, TolerancesAndIgnoreRulesApply) {
  ik_response_t changed = sample_ik();
  changed.utime = 99999;
  changed.solutions[1][3] += 1e-6;
  changed.solve_time_s = 5;
  EXPECT_TRUE(first_difference(decoded(sample_ik()), decoded(changed),
                               Tolerances::parse("utime=ignore,solve_time_s=ignore", 0)));
  const auto d = first_difference(decoded(sample_ik()), decoded(changed),
                                  Tolerances::parse("utime=ignore,solve_time_s=ignore", 0));
  EXPECT_EQ(d->field, "solutions[1][3]");
  EXPECT_FALSE(first_difference(decoded(sample_ik()), decoded(changed),
                                Tolerances::parse("utime=ignore,solve_time_s=ignore", 1e-5)));
  EXPECT_FALSE(
      first_difference(decoded(sample_ik()), decoded(changed),
                       Tolerances::parse("utime=ignore,solve_time_s=ignore,solutions=2e-6", 0)));
}

TEST(ReplayCompare, ArrayLengthsAndStringsCompareExactly) {
  ik_response_t fewer = sample_ik();
  fewer.num_solutions = 1;
  fewer.solutions.resize(1);
  auto d = first_difference(decoded(sample_ik()), decoded(fewer), Tolerances::parse("", 1.0));
  ASSERT_TRUE(d);
  EXPECT_EQ(d->field, "num_solutions");  // the length field comes first
  ik_response_t message = sample_ik();
  message.error_message = "unreachable";
  d = first_difference(decoded(sample_ik()), decoded(message), Tolerances::parse("", 1.0));
  ASSERT_TRUE(d);
  EXPECT_EQ(d->field, "error_message");
  EXPECT_EQ(d->replayed, "\"unreachable\"");
}

TEST(ReplayCompare, NestedFieldsAndMostSpecificRuleWins) {
  plan_response_t a{};
  a.trajectory.utime = 5;
  a.utime = 5;
  plan_response_t b = a;
  b.trajectory.utime = 6;
  b.utime = 6;
  // "utime=ignore" covers both; "trajectory.utime=0" is more specific and is checked.
  const auto d = first_difference(decoded(a), decoded(b),
                                  Tolerances::parse("utime=ignore,trajectory.utime=0", 0));
  ASSERT_TRUE(d);
  EXPECT_EQ(d->field, "trajectory.utime");
  EXPECT_FALSE(first_difference(decoded(a), decoded(b), Tolerances::parse("utime=ignore", 0)));
}

TEST(ReplayCompare, BadToleranceTextIsRefused) {
  EXPECT_THROW(Tolerances::parse("utime", 0), std::invalid_argument);
  EXPECT_THROW(Tolerances::parse("utime=soon", 0), std::invalid_argument);
  EXPECT_THROW(Tolerances::parse("utime=-1", 0), std::invalid_argument);
  EXPECT_THROW(Tolerances::parse("=1", 0), std::invalid_argument);
  EXPECT_EQ(Tolerances::parse("a=ignore,b=0.5", 0).describe(),
            "numbers within 0; a ignored; b within 0.5");
}

TEST(ReplayCompare, ScheduleGivesEachInputTheOutputsRecordedAfterIt) {
  const std::vector<Event> log = {
      {"OUT", 0, {}},  // before any input: answers nothing we send, skipped
      {"IN", 1, {}},  {"OTHER", 2, {}}, {"OUT", 3, {}}, {"OUT", 4, {}},
      {"IN", 5, {}},  {"IN", 6, {}},    {"OUT", 7, {}},
  };
  const Schedule s = make_schedule(log, {"IN"}, {"OUT"});
  ASSERT_EQ(s.inputs.size(), 3u);
  ASSERT_EQ(s.outputs.at("OUT").size(), 3u);
  EXPECT_EQ(s.outputs.at("OUT")[0].log_utime, 3);
  ASSERT_EQ(s.steps.size(), 3u);
  EXPECT_EQ(s.steps[0].outputs_done.at("OUT"), 2u);
  EXPECT_EQ(s.steps[1].outputs_done.at("OUT"), 2u);
  EXPECT_EQ(s.steps[2].outputs_done.at("OUT"), 3u);
  EXPECT_THROW(make_schedule(log, {"IN"}, {"IN"}), std::invalid_argument);
}

}  // namespace
