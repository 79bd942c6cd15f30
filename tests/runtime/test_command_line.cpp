// Option parsing: --help, the shared options, typed process options, errors.
#include <gtest/gtest.h>

#include <vector>

#include "ardop/runtime/command_line.hpp"

namespace {

std::optional<int> parse(ardop::runtime::CommandLine& cli, std::vector<std::string> args) {
  args.insert(args.begin(), "ardop-test");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return cli.parse(static_cast<int>(argv.size()), argv.data());
}

TEST(CommandLine, HelpStopsWithExitZeroAndListsSharedOptions) {
  ardop::runtime::CommandLine cli("ardop-test", "A test.");
  testing::internal::CaptureStdout();
  EXPECT_EQ(parse(cli, {"--help"}), 0);
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("--lcm-url"), std::string::npos);
  EXPECT_NE(out.find("--config"), std::string::npos);
  EXPECT_NE(out.find("A test."), std::string::npos);
}

TEST(CommandLine, ParsesSharedAndTypedOptionsInBothForms) {
  ardop::runtime::CommandLine cli("ardop-test", "A test.");
  double rate = 1.0;
  int count = 0;
  bool verbose = false;
  std::string name;
  cli.add_option("--rate", &rate, "Hz");
  cli.add_option("--count", &count, "n");
  cli.add_flag("--verbose", &verbose, "more");
  cli.add_option("--name", &name, "a name");
  EXPECT_EQ(parse(cli, {"--lcm-url", "memq://", "--config=/x.yaml", "--rate=2.5", "--count", "7",
                        "--verbose", "--name", "n1"}),
            std::nullopt);
  EXPECT_EQ(cli.lcm_url(), "memq://");
  EXPECT_EQ(cli.config_path(), "/x.yaml");
  EXPECT_DOUBLE_EQ(rate, 2.5);
  EXPECT_EQ(count, 7);
  EXPECT_TRUE(verbose);
  EXPECT_EQ(name, "n1");
}

TEST(CommandLine, BadInputGivesExitTwo) {
  ardop::runtime::CommandLine cli("ardop-test", "A test.");
  double rate = 1.0;
  cli.add_option("--rate", &rate, "Hz");
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(cli, {"--bogus"}), 2);
  EXPECT_EQ(parse(cli, {"--rate", "fast"}), 2);
  EXPECT_EQ(parse(cli, {"--rate"}), 2);
  EXPECT_EQ(parse(cli, {"stray"}), 2);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("--bogus"), std::string::npos);
  EXPECT_NE(err.find("fast"), std::string::npos);
  EXPECT_DOUBLE_EQ(rate, 1.0);
}

TEST(CommandLine, PositionalArgumentsWithinDeclaredCount) {
  ardop::runtime::CommandLine cli("ardop-test", "A test.");
  cli.set_positional_usage("[CHANNEL]", 0, 1);
  EXPECT_EQ(parse(cli, {"ARDOP_HEALTH"}), std::nullopt);
  ASSERT_EQ(cli.positional().size(), 1u);
  EXPECT_EQ(cli.positional()[0], "ARDOP_HEALTH");
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(cli, {"A", "B"}), 2);
  testing::internal::GetCapturedStderr();
}

TEST(CommandLine, NumberOptionsRefuseNonFiniteAndOutOfRangeValues) {
  ardop::runtime::CommandLine cli("ardop-test", "A test.");
  double budget_s = 0.05;
  double margin_m = 0.005;
  double free = 1.0;
  cli.add_option("--budget", &budget_s, "s", ardop::runtime::NumberRange::positive());
  cli.add_option("--margin", &margin_m, "m", ardop::runtime::NumberRange::non_negative());
  cli.add_option("--free", &free, "any finite number");
  testing::internal::CaptureStderr();
  for (const char* bad : {"-1", "0", "nan", "inf"}) EXPECT_EQ(parse(cli, {"--budget", bad}), 2);
  for (const char* bad : {"-5", "nan", "-0.001"}) EXPECT_EQ(parse(cli, {"--margin", bad}), 2);
  EXPECT_EQ(parse(cli, {"--free", "nan"}), 2);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("bad value '-1' for --budget: expected a number > 0"), std::string::npos)
      << err;
  EXPECT_NE(err.find("bad value '-5' for --margin: expected a number >= 0"), std::string::npos)
      << err;
  EXPECT_DOUBLE_EQ(budget_s, 0.05);
  EXPECT_DOUBLE_EQ(margin_m, 0.005);
  EXPECT_EQ(parse(cli, {"--budget", "0.2", "--margin", "0", "--free", "-3"}), std::nullopt);
  EXPECT_DOUBLE_EQ(budget_s, 0.2);
  EXPECT_DOUBLE_EQ(margin_m, 0.0);
  EXPECT_DOUBLE_EQ(free, -3.0);
  ardop::runtime::NumberRange unit{0.0, 1.0, true};
  EXPECT_TRUE(unit.contains(1.0));
  EXPECT_FALSE(unit.contains(0.0));
  EXPECT_EQ(unit.text(), "> 0 and <= 1");
}

TEST(CommandLine, SplitListSkipsEmptyItems) {
  using ardop::runtime::split_list;
  EXPECT_EQ(split_list("a,b,,c"), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(split_list("").empty());
  EXPECT_EQ(split_list("one"), (std::vector<std::string>{"one"}));
  EXPECT_EQ(split_list("x;y;", ';'), (std::vector<std::string>{"x", "y"}));
}

}  // namespace
