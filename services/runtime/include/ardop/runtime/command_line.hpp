// Command-line options shared by every ARDOP process: --help, --lcm-url,
// --config and --sim-time are always there; a process adds its own before parsing.
//
//   CommandLine cli("ardop-motion", "Kinematics, IK and planning service.");
//   double budget_s = 0.05;
//   cli.add_option("--time-budget", &budget_s, "s, default planning time budget");
//   if (auto exit_code = cli.parse(argc, argv)) return *exit_code;
#pragma once

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace ardop::runtime {

// The values a number option accepts: [min, max], or (min, max] with
// min_exclusive. NaN and infinities are never accepted.
struct NumberRange {
  double min = -std::numeric_limits<double>::max();
  double max = std::numeric_limits<double>::max();
  bool min_exclusive = false;
  static NumberRange positive() { return {0.0, std::numeric_limits<double>::max(), true}; }
  static NumberRange non_negative() { return {0.0, std::numeric_limits<double>::max(), false}; }
  bool contains(double v) const { return (min_exclusive ? v > min : v >= min) && v <= max; }
  std::string text() const;  // e.g. "> 0", "0..1"
};

class CommandLine {
 public:
  CommandLine(std::string program, std::string summary);

  void add_option(const std::string& name, std::string* value, const std::string& help);
  // A finite number; with a range, also within it (a bad value exits 2 naming the range).
  void add_option(const std::string& name, double* value, const std::string& help);
  void add_option(const std::string& name, double* value, const std::string& help,
                  const NumberRange& range);
  void add_option(const std::string& name, int* value, const std::string& help);
  void add_flag(const std::string& name, bool* value, const std::string& help);
  // Describes positional arguments in the usage line, e.g. "[CHANNEL]".
  void set_positional_usage(const std::string& usage, size_t min_count, size_t max_count);

  // Parses argv. Returns an exit code when the process should stop now: 0 after
  // --help (usage printed on stdout), 2 after a bad option (error on stderr).
  std::optional<int> parse(int argc, char** argv);

  const std::string& program() const { return program_; }
  // The LCM URL: --lcm-url, else $LCM_DEFAULT_URL, else "" (LCM's own default).
  const std::string& lcm_url() const { return lcm_url_; }
  // The robot description path: --config, else $ARDOP_CONFIG, else the source tree's.
  const std::string& config_path() const { return config_path_; }
  // --sim-time: take the runtime clock from SIM_CLOCK (clock.hpp).
  bool sim_time() const { return sim_time_; }
  const std::vector<std::string>& positional() const { return positional_; }
  std::string usage() const;

 private:
  struct Option {
    std::string name;
    std::string help;
    std::string default_text;
    bool takes_value;
    std::function<bool(const std::string&)> set;  // false: value not understood
    std::string accepted = "";                    // what set() accepts, for the error
  };
  void add(Option option);

  std::string program_;
  std::string summary_;
  std::vector<Option> options_;
  std::string lcm_url_;
  std::string config_path_;
  bool sim_time_ = false;
  std::vector<std::string> positional_;
  std::string positional_usage_;
  size_t positional_min_ = 0;
  size_t positional_max_ = 0;
};

// The items of a list-valued option ("a,b,,c" -> {"a", "b", "c"}): empty
// items are skipped, so trailing and doubled separators are harmless.
std::vector<std::string> split_list(const std::string& text, char separator = ',');

}  // namespace ardop::runtime
