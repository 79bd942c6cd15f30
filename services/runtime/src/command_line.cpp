// Option parsing for every process: --help, --lcm-url, --config and the
// process's own options, each `--name value` or `--name=value`.
#include "ardop/runtime/command_line.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "ardop/description.hpp"

namespace ardop::runtime {

CommandLine::CommandLine(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {
  const char* url = std::getenv("LCM_DEFAULT_URL");
  lcm_url_ = url != nullptr ? url : "";
  config_path_ = default_robot_description_path();
  add({"--lcm-url", "LCM URL (default: $LCM_DEFAULT_URL, else LCM's udpm default)",
       lcm_url_.empty() ? "" : lcm_url_, true, [this](const std::string& v) {
         lcm_url_ = v;
         return true;
       }});
  add({"--config", "robot description file", config_path_, true, [this](const std::string& v) {
         config_path_ = v;
         return !v.empty();
       }});
  add({"--sim-time", "take time from the simulator (channel SIM_CLOCK) instead of the wall clock",
       "", false, [this](const std::string&) {
         sim_time_ = true;
         return true;
       }});
}

void CommandLine::add(Option option) {
  options_.push_back(std::move(option));
}

void CommandLine::add_option(const std::string& name, std::string* value, const std::string& help) {
  add({name, help, *value, true, [value](const std::string& v) {
         *value = v;
         return true;
       }});
}

std::string NumberRange::text() const {
  std::ostringstream out;
  const double none = std::numeric_limits<double>::max();
  if (max == none) {
    out << (min_exclusive ? "> " : ">= ") << min;
  } else if (min == -none) {
    out << "<= " << max;
  } else {
    out << (min_exclusive ? "> " : ">= ") << min << " and <= " << max;
  }
  return out.str();
}

void CommandLine::add_option(const std::string& name, double* value, const std::string& help) {
  add_option(name, value, help, NumberRange{});
}

void CommandLine::add_option(const std::string& name, double* value, const std::string& help,
                             const NumberRange& range) {
  std::ostringstream text;
  text << *value;
  const bool bounded = range.min != NumberRange{}.min || range.max != NumberRange{}.max;
  Option option{name, help + (bounded ? ", " + range.text() : ""), text.str(), true,
                [value, range](const std::string& v) {
                  char* end = nullptr;
                  const double parsed = std::strtod(v.c_str(), &end);
                  if (v.empty() || *end != '\0') return false;
                  if (!std::isfinite(parsed) || !range.contains(parsed)) return false;
                  *value = parsed;
                  return true;
                }};
  option.accepted = bounded ? "a number " + range.text() : "a finite number";
  add(option);
}

void CommandLine::add_option(const std::string& name, int* value, const std::string& help) {
  add({name, help, std::to_string(*value), true, [value](const std::string& v) {
         char* end = nullptr;
         const long parsed = std::strtol(v.c_str(), &end, 10);
         if (v.empty() || *end != '\0') return false;
         *value = static_cast<int>(parsed);
         return true;
       }});
}

void CommandLine::add_flag(const std::string& name, bool* value, const std::string& help) {
  add({name, help, "", false, [value](const std::string&) {
         *value = true;
         return true;
       }});
}

void CommandLine::set_positional_usage(const std::string& usage, size_t min_count,
                                       size_t max_count) {
  positional_usage_ = usage;
  positional_min_ = min_count;
  positional_max_ = max_count;
}

std::string CommandLine::usage() const {
  std::ostringstream out;
  out << "usage: " << program_ << " [options]";
  if (!positional_usage_.empty()) out << " " << positional_usage_;
  out << "\n\n" << summary_ << "\n\noptions:\n";
  out << "  --help                 show this help and exit\n";
  for (const Option& o : options_) {
    std::string left = "  " + o.name + (o.takes_value ? " VALUE" : "");
    if (left.size() < 25) left.resize(25, ' ');
    out << left << o.help;
    if (!o.default_text.empty()) out << " [" << o.default_text << "]";
    out << "\n";
  }
  return out.str();
}

std::optional<int> CommandLine::parse(int argc, char** argv) {
  positional_.clear();
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(usage().c_str(), stdout);
      return 0;
    }
    if (arg.rfind("--", 0) != 0 || arg == "--") {
      positional_.push_back(arg);
      continue;
    }
    std::string value;
    bool has_value = false;
    const size_t equals = arg.find('=');
    if (equals != std::string::npos) {
      value = arg.substr(equals + 1);
      arg = arg.substr(0, equals);
      has_value = true;
    }
    const Option* option = nullptr;
    for (const Option& o : options_) {
      if (o.name == arg) option = &o;
    }
    if (option == nullptr) {
      std::fprintf(stderr, "%s: unknown option '%s' (see --help)\n", program_.c_str(), arg.c_str());
      return 2;
    }
    if (option->takes_value && !has_value) {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: option %s needs a value\n", program_.c_str(), arg.c_str());
        return 2;
      }
      value = argv[++i];
    }
    if (!option->set(value)) {
      std::fprintf(stderr, "%s: bad value '%s' for %s%s%s\n", program_.c_str(), value.c_str(),
                   arg.c_str(), option->accepted.empty() ? "" : ": expected ",
                   option->accepted.c_str());
      return 2;
    }
  }
  if (positional_.size() < positional_min_ || positional_.size() > positional_max_) {
    std::fprintf(stderr, "%s: expected %s (see --help)\n", program_.c_str(),
                 positional_usage_.empty() ? "no arguments" : positional_usage_.c_str());
    return 2;
  }
  return std::nullopt;
}

std::vector<std::string> split_list(const std::string& text, char separator) {
  std::vector<std::string> items;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(separator, start);
    if (end == std::string::npos) end = text.size();
    if (end > start) items.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return items;
}

}  // namespace ardop::runtime
