// Field-by-field message comparison and the replay schedule (compare.hpp).
#include "ardop/replay/compare.hpp"

#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

namespace ardop::replay {
namespace {

using spy::Value;

std::string strip_indices(const std::string& path) {
  std::string out;
  int depth = 0;
  for (char c : path) {
    if (c == '[') ++depth;
    if (depth == 0) out += c;
    if (c == ']') --depth;
  }
  return out;
}

std::string text_of(const Value& v) {
  char buffer[64];
  switch (v.kind) {
    case Value::Kind::kInteger:
      return std::to_string(v.integer);
    case Value::Kind::kReal:
      std::snprintf(buffer, sizeof buffer, "%.17g", v.real);
      return buffer;
    case Value::Kind::kBoolean:
      return v.boolean ? "true" : "false";
    case Value::Kind::kString:
      return "\"" + v.text + "\"";
    case Value::Kind::kBytes:
      return std::to_string(v.text.size()) + " bytes";
    case Value::Kind::kArray:
      return std::to_string(v.elements.size()) + " elements";
    case Value::Kind::kStruct:
      return v.type != nullptr ? v.type->full_name : "struct";
  }
  return "?";
}

std::optional<Difference> compare(const Value& a, const Value& b, const std::string& path,
                                  const Tolerances& tolerances) {
  const Tolerances::Rule* rule = tolerances.rule_for(strip_indices(path));
  if (rule != nullptr && rule->ignore) return std::nullopt;
  const double tolerance = rule != nullptr ? rule->abs : tolerances.default_abs;
  if (a.kind != b.kind) return Difference{path, text_of(a), text_of(b), 0};
  switch (a.kind) {
    case Value::Kind::kInteger: {
      // Integers (ids, codes, lengths) are exact unless a rule names them.
      const double integer_tolerance = rule != nullptr ? rule->abs : 0.0;
      if (std::fabs(static_cast<double>(a.integer - b.integer)) > integer_tolerance) {
        return Difference{path, text_of(a), text_of(b), integer_tolerance};
      }
      return std::nullopt;
    }
    case Value::Kind::kReal: {
      if (std::isnan(a.real) && std::isnan(b.real)) return std::nullopt;
      if (!(std::fabs(a.real - b.real) <= tolerance)) {
        return Difference{path, text_of(a), text_of(b), tolerance};
      }
      return std::nullopt;
    }
    case Value::Kind::kBoolean:
      if (a.boolean != b.boolean) return Difference{path, text_of(a), text_of(b), 0};
      return std::nullopt;
    case Value::Kind::kString:
    case Value::Kind::kBytes:
      if (a.text != b.text) return Difference{path, text_of(a), text_of(b), 0};
      return std::nullopt;
    case Value::Kind::kArray:
      if (a.elements.size() != b.elements.size()) {
        return Difference{path + ".length", std::to_string(a.elements.size()),
                          std::to_string(b.elements.size()), 0};
      }
      for (size_t i = 0; i < a.elements.size(); ++i) {
        if (auto d = compare(a.elements[i], b.elements[i], path + "[" + std::to_string(i) + "]",
                             tolerances)) {
          return d;
        }
      }
      return std::nullopt;
    case Value::Kind::kStruct:
      if (a.type != b.type || a.elements.size() != b.elements.size()) {
        return Difference{path, text_of(a), text_of(b), 0};
      }
      for (size_t i = 0; i < a.elements.size(); ++i) {
        const std::string name = a.type != nullptr && i < a.type->members.size()
                                     ? a.type->members[i].name
                                     : std::to_string(i);
        if (auto d = compare(a.elements[i], b.elements[i], path.empty() ? name : path + "." + name,
                             tolerances)) {
          return d;
        }
      }
      return std::nullopt;
  }
  return std::nullopt;
}

}  // namespace

Tolerances Tolerances::parse(const std::string& text, double default_abs) {
  Tolerances t;
  t.default_abs = default_abs;
  size_t start = 0;
  while (start < text.size()) {
    size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    const std::string item = text.substr(start, comma - start);
    start = comma + 1;
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      throw std::invalid_argument("tolerance '" + item + "': must be FIELD=ignore or FIELD=NUMBER");
    }
    Rule rule;
    rule.path = item.substr(0, eq);
    const std::string value = item.substr(eq + 1);
    if (value == "ignore") {
      rule.ignore = true;
    } else {
      size_t used = 0;
      try {
        rule.abs = std::stod(value, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != value.size() || !(rule.abs >= 0) || !std::isfinite(rule.abs)) {
        throw std::invalid_argument("tolerance '" + item +
                                    "': the value must be ignore or a number >= 0");
      }
    }
    t.rules.push_back(rule);
  }
  return t;
}

const Tolerances::Rule* Tolerances::rule_for(const std::string& path) const {
  const Rule* best = nullptr;
  for (const auto& rule : rules) {
    const bool whole = path == rule.path;
    const bool suffix =
        path.size() > rule.path.size() &&
        path.compare(path.size() - rule.path.size(), rule.path.size(), rule.path) == 0 &&
        path[path.size() - rule.path.size() - 1] == '.';
    if ((whole || suffix) && (best == nullptr || rule.path.size() > best->path.size())) {
      best = &rule;
    }
  }
  return best;
}

std::string Tolerances::describe() const {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "numbers within %g", default_abs);
  std::string text = buffer;
  for (const auto& rule : rules) {
    if (rule.ignore) {
      text += "; " + rule.path + " ignored";
    } else {
      std::snprintf(buffer, sizeof buffer, " within %g", rule.abs);
      text += "; " + rule.path + buffer;
    }
  }
  return text;
}

std::optional<Difference> first_difference(const Value& recorded, const Value& replayed,
                                           const Tolerances& tolerances) {
  return compare(recorded, replayed, "", tolerances);
}

Schedule make_schedule(const std::vector<Event>& log,
                       const std::vector<std::string>& input_channels,
                       const std::vector<std::string>& output_channels) {
  const std::set<std::string> inputs(input_channels.begin(), input_channels.end());
  const std::set<std::string> outputs(output_channels.begin(), output_channels.end());
  for (const auto& channel : inputs) {
    if (outputs.count(channel) != 0) {
      throw std::invalid_argument("channel " + channel + " is both an input and an output");
    }
  }
  Schedule schedule;
  std::map<std::string, size_t> counts;
  for (const auto& channel : output_channels) counts[channel] = 0;
  for (const auto& event : log) {
    if (inputs.count(event.channel) != 0) {
      schedule.inputs.push_back(event);
      schedule.steps.push_back(Step{schedule.inputs.size() - 1, counts});
    } else if (outputs.count(event.channel) != 0 && !schedule.steps.empty()) {
      // Outputs recorded after input k (and before k+1) are its answers; any
      // before the first input answer nothing the replay sends, and are skipped.
      schedule.outputs[event.channel].push_back(event);
      ++counts[event.channel];
      schedule.steps.back().outputs_done = counts;
    }
  }
  return schedule;
}

}  // namespace ardop::replay
