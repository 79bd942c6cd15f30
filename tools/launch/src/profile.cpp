// Launch profile parsing and validation (see profile.hpp for the format).
#include "ardop/launch/profile.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

namespace ardop::launch {
namespace {

[[noreturn]] void fail(const std::string& source, const std::string& key,
                       const std::string& problem) {
  throw ProfileError(source + ": " + key + ": " + problem);
}

void check_keys(const YAML::Node& node, const std::set<std::string>& known,
                const std::string& source, const std::string& where) {
  for (const auto& entry : node) {
    const std::string key = entry.first.as<std::string>();
    if (known.count(key) == 0) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      fail(source, where + key, "unknown key (known: " + list + ")");
    }
  }
}

std::string scalar(const YAML::Node& node, const std::string& source, const std::string& key) {
  if (!node.IsScalar()) fail(source, key, "must be a single value");
  return node.as<std::string>();
}

bool boolean(const YAML::Node& node, const std::string& source, const std::string& key) {
  const std::string text = scalar(node, source, key);
  if (text == "true") return true;
  if (text == "false") return false;
  fail(source, key, "must be true or false, not '" + text + "'");
}

double positive_seconds(const YAML::Node& node, const std::string& source, const std::string& key) {
  const std::string text = scalar(node, source, key);
  double value = 0;
  try {
    size_t used = 0;
    value = std::stod(text, &used);
    if (used != text.size()) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    fail(source, key, "must be a number of seconds, not '" + text + "'");
  }
  if (!std::isfinite(value) || value <= 0) fail(source, key, "must be > 0 s, not " + text);
  return value;
}

RestartPolicy parse_policy(const std::string& text, const std::string& source,
                           const std::string& key) {
  if (text == "never") return RestartPolicy::kNever;
  if (text == "manual") return RestartPolicy::kManual;
  if (text == "on-failure") return RestartPolicy::kOnFailure;
  if (text == "always") return RestartPolicy::kAlways;
  fail(source, key, "'" + text + "' is not a policy (never, manual, on-failure, always)");
}

bool valid_name(const std::string& name) {
  if (name.empty()) return false;
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  }
  return true;
}

}  // namespace

const char* to_string(RestartPolicy policy) {
  switch (policy) {
    case RestartPolicy::kNever:
      return "never";
    case RestartPolicy::kManual:
      return "manual";
    case RestartPolicy::kOnFailure:
      return "on-failure";
    case RestartPolicy::kAlways:
      return "always";
  }
  return "?";
}

Profile parse_profile(const std::string& yaml_text, const std::string& source,
                      const std::string& profile_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ProfileError(source + ": not valid YAML: " + e.what());
  }
  Profile profile;
  profile.name = profile_name;
  if (root.IsNull()) return profile;  // an empty profile supervises nothing
  if (!root.IsMap()) throw ProfileError(source + ": must be a mapping with a 'processes' list");
  check_keys(root, {"description", "record", "processes"}, source, "");
  if (root["description"]) profile.description = scalar(root["description"], source, "description");
  if (root["record"]) profile.record = boolean(root["record"], source, "record");
  const YAML::Node list = root["processes"];
  if (!list) return profile;
  if (!list.IsSequence()) fail(source, "processes", "must be a list");
  std::set<std::string> names;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node entry = list[i];
    const std::string where = "processes[" + std::to_string(i) + "]";
    if (!entry.IsMap()) fail(source, where, "must be a mapping (name, binary, ...)");
    check_keys(entry,
               {"name", "binary", "args", "restart", "optional", "ready", "ready_timeout_s",
                "stop_timeout_s", "backoff_initial_s", "backoff_max_s", "healthy_after_s"},
               source, where + ".");
    ProcessSpec spec;
    if (!entry["name"]) fail(source, where + ".name", "missing");
    if (!entry["binary"]) fail(source, where + ".binary", "missing");
    spec.name = scalar(entry["name"], source, where + ".name");
    if (!valid_name(spec.name)) {
      fail(source, where + ".name", "'" + spec.name + "' must be letters, digits, - or _");
    }
    if (!names.insert(spec.name).second) {
      fail(source, where + ".name", "'" + spec.name + "' is used twice");
    }
    const std::string at = "processes." + spec.name + ".";
    spec.binary = scalar(entry["binary"], source, at + "binary");
    if (spec.binary.empty()) fail(source, at + "binary", "empty");
    if (const YAML::Node args = entry["args"]) {
      if (!args.IsSequence()) fail(source, at + "args", "must be a list of strings");
      for (const auto& arg : args) spec.args.push_back(scalar(arg, source, at + "args"));
    }
    if (entry["restart"]) {
      spec.restart =
          parse_policy(scalar(entry["restart"], source, at + "restart"), source, at + "restart");
    }
    if (entry["optional"]) spec.optional = boolean(entry["optional"], source, at + "optional");
    if (entry["ready"]) {
      const std::string ready = scalar(entry["ready"], source, at + "ready");
      if (ready == "none") {
        spec.ready = Readiness::kNone;
      } else if (ready == "heartbeat") {
        spec.ready = Readiness::kHeartbeat;
      } else if (ready.rfind("file:", 0) == 0 && ready.size() > 5) {
        spec.ready = Readiness::kFile;
        spec.ready_file = ready.substr(5);
      } else {
        fail(source, at + "ready", "'" + ready + "' is not none, heartbeat or file:PATH");
      }
    }
    auto seconds = [&](const char* key, double* value) {
      if (entry[key]) *value = positive_seconds(entry[key], source, at + key);
    };
    seconds("ready_timeout_s", &spec.ready_timeout_s);
    seconds("stop_timeout_s", &spec.stop_timeout_s);
    seconds("backoff_initial_s", &spec.backoff.initial_s);
    seconds("backoff_max_s", &spec.backoff.max_s);
    seconds("healthy_after_s", &spec.backoff.healthy_after_s);
    if (spec.backoff.max_s < spec.backoff.initial_s) {
      fail(source, at + "backoff_max_s", "must be >= backoff_initial_s");
    }
    profile.processes.push_back(spec);
  }
  return profile;
}

Profile select_processes(const Profile& profile, const std::vector<std::string>& only) {
  Profile selected = profile;
  selected.processes.clear();
  for (const auto& wanted : only) {
    bool found = false;
    for (const auto& spec : profile.processes) {
      found = found || spec.name == wanted || spec.binary == wanted;
    }
    if (!found) {
      std::string known;
      for (const auto& spec : profile.processes) {
        known += (known.empty() ? "" : ", ") + spec.name + " (" + spec.binary + ")";
      }
      throw ProfileError("--only " + wanted + ": profile " + profile.name +
                         " has no such process (it has: " + (known.empty() ? "none" : known) + ")");
    }
  }
  for (const auto& spec : profile.processes) {
    for (const auto& wanted : only) {
      if (spec.name == wanted || spec.binary == wanted) {
        selected.processes.push_back(spec);
        break;
      }
    }
  }
  return selected;
}

std::string expand_variables(const std::string& text, const std::vector<Variable>& variables) {
  std::string out;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t start = text.find("${", pos);
    if (start == std::string::npos) break;
    const size_t end = text.find('}', start);
    if (end == std::string::npos) throw ProfileError("'" + text + "': unterminated ${");
    const std::string key = text.substr(start + 2, end - start - 2);
    const Variable* match = nullptr;
    for (const auto& variable : variables) {
      if (variable.key == key) match = &variable;
    }
    if (match == nullptr) {
      std::string known;
      for (const auto& variable : variables) known += (known.empty() ? "" : ", ") + variable.key;
      throw ProfileError("'" + text + "': unknown variable ${" + key + "} (known: " + known + ")");
    }
    out += text.substr(pos, start - pos) + match->value;
    pos = end + 1;
  }
  return out + text.substr(pos);
}

std::string resolve_argument(
    const std::string& arg,
    const std::function<bool(const std::string&, std::string*)>& read_first_line) {
  const std::string prefix = "@file:";
  if (arg.rfind(prefix, 0) != 0) return arg;
  const std::string path = arg.substr(prefix.size());
  std::string line;
  if (!read_first_line(path, &line) || line.empty()) {
    throw ProfileError(arg + ": " + path + " is missing or empty");
  }
  return line;
}

}  // namespace ardop::launch
