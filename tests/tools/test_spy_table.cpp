// ardop-spy's channel table, fed with event times instead of a clock: the
// rate and bandwidth of steady, young and stopped channels, and the counts
// that subscribers report in their heartbeats.
#include <gtest/gtest.h>

#include "ardop/spy/channel_table.hpp"

namespace {

using ardop::spy::ChannelRow;
using ardop::spy::ChannelTable;
using ardop::spy::format_table;

const ChannelRow* find_row(const std::vector<ChannelRow>& rows, const std::string& channel) {
  for (const ChannelRow& row : rows) {
    if (row.channel == channel) return &row;
  }
  return nullptr;
}

void feed(ChannelTable& table, const std::string& channel, double rate_hz, double from_s,
          double to_s, size_t bytes) {
  const int count = static_cast<int>((to_s - from_s) * rate_hz);
  for (int i = 0; i <= count; ++i) {
    table.on_message(channel, from_s + i / rate_hz, bytes, "ardop.joint_state_t", true);
  }
}

TEST(ChannelTable, SteadyStreamShowsItsRateAndBandwidth) {
  ChannelTable table(2.0);
  feed(table, "ARDOP_JOINT_STATE", 100.0, 0.0, 10.0, 250);
  const auto rows = table.rows(10.0);
  const ChannelRow* row = find_row(rows, "ARDOP_JOINT_STATE");
  ASSERT_NE(row, nullptr);
  EXPECT_NEAR(row->rate_hz, 100.0, 1.0);
  EXPECT_NEAR(row->bandwidth_Bps, 25000.0, 250.0);
  EXPECT_EQ(row->messages, 1001);
  EXPECT_EQ(row->type, "ardop.joint_state_t");
}

TEST(ChannelTable, YoungChannelShowsItsTrueRateAtOnce) {
  ChannelTable table(2.0);
  feed(table, "KINECT_RGB", 30.0, 5.0, 5.5, 1000);
  const ChannelRow* row = find_row(table.rows(5.5), "KINECT_RGB");
  ASSERT_NE(row, nullptr);
  EXPECT_NEAR(row->rate_hz, 30.0, 0.5);
  EXPECT_NEAR(row->bandwidth_Bps, 30000.0, 500.0);
}

TEST(ChannelTable, StoppedChannelDecaysToZeroButStaysListed) {
  ChannelTable table(2.0);
  feed(table, "ARDOP_TRAJECTORY", 10.0, 0.0, 5.0, 100);
  const ChannelRow* row = find_row(table.rows(8.0), "ARDOP_TRAJECTORY");
  ASSERT_NE(row, nullptr);
  EXPECT_EQ(row->rate_hz, 0.0);
  EXPECT_NEAR(row->age_s, 3.0, 1e-9);
  EXPECT_EQ(row->messages, 51);
}

TEST(ChannelTable, MalformedMessagesAreCountedPerChannel) {
  ChannelTable table;
  table.on_message("BAD", 0.0, 3, "? (no fingerprint)", false);
  table.on_message("BAD", 0.1, 30, "ardop.joint_state_t", false);
  table.on_message("BAD", 0.2, 30, "ardop.joint_state_t", true);
  const ChannelRow* row = find_row(table.rows(0.3), "BAD");
  ASSERT_NE(row, nullptr);
  EXPECT_EQ(row->messages, 3);
  EXPECT_EQ(row->decode_errors, 2);
}

TEST(ChannelTable, HeartbeatCountsAreSummedOverProcessesAndReplacedByNewerOnes) {
  ChannelTable table;
  table.on_heartbeat("laptop:10", {{"ARDOP_JOINT_STATE", 1, 5}, {"ARDOP_ESTOP", 0, 0}});
  table.on_heartbeat("laptop:11", {{"ARDOP_JOINT_STATE", 2, 7}});
  table.on_heartbeat("laptop:10", {{"ARDOP_JOINT_STATE", 3, 9}, {"ARDOP_ESTOP", 0, 0}});
  const auto rows = table.rows(1.0);
  const ChannelRow* row = find_row(rows, "ARDOP_JOINT_STATE");
  ASSERT_NE(row, nullptr);
  EXPECT_EQ(row->reported_decode_errors, 5);
  EXPECT_EQ(row->reported_dropped, 16);
  EXPECT_EQ(row->messages, 0);
  ASSERT_NE(find_row(rows, "ARDOP_ESTOP"), nullptr);
}

TEST(ChannelTable, TableHasAHeaderAndOneLinePerChannelSortedByName) {
  ChannelTable table;
  table.on_message("ZETA", 0.0, 10, "? 0x0123456789abcdef", true);
  table.on_message("ALPHA", 0.0, 10, "ardop.estop_t", true);
  const std::string text = format_table(table.rows(1.0));
  const size_t header = text.find("CHANNEL");
  const size_t alpha = text.find("ALPHA");
  const size_t zeta = text.find("ZETA");
  EXPECT_EQ(header, 0u);
  EXPECT_LT(alpha, zeta);
  EXPECT_NE(text.find("? 0x0123456789abcdef"), std::string::npos);
}

}  // namespace
