// Strict reading of the stack's YAML configuration (the robot description and
// the scene files): every mapping lists the keys it understands, so an unknown
// key (a typo such as `diretion`) or a key written twice is an error, and
// every error names the file, the line and the key path as written in the
// file (`joint_defaults.position`, `joints[3].direction`, `board.cell_size`).
// Header-only and templated on the exception type so each loader throws its
// own (DescriptionError, SceneError); used only at start-up, never in a tick.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <initializer_list>
#include <set>
#include <string>
#include <vector>

namespace ardop {

struct Lengths;
// Defined in description.cpp: numbers, `pi` and length names with + - * /.
double evaluate_expression(const std::string& text, const Lengths* lengths);

template <class Error>
class StrictYamlReader {
 public:
  explicit StrictYamlReader(std::string source) : source_(std::move(source)) {}

  const std::string& source() const { return source_; }

  // "<file>:<line>: <key>: <why>"; the line is left out when unknown.
  [[noreturn]] void fail(const std::string& key, const std::string& why,
                         const YAML::Node& where = YAML::Node()) const {
    std::string place = source_;
    if (where.IsDefined() && where.Mark().line >= 0) {
      place += ":" + std::to_string(where.Mark().line + 1);
    }
    throw Error(place + ": " + key + ": " + why);
  }

  // Parses the text and rejects duplicate keys anywhere in the document.
  YAML::Node load(const std::string& text) const {
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw Error(source_ + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
    }
    if (!root.IsMap()) fail("<file>", "must be a YAML mapping");
    reject_duplicates(root, "");
    return root;
  }

  // `node` (at `key`) must be a mapping whose keys all appear in `allowed`.
  void expect_map(const YAML::Node& node, const std::string& key,
                  std::initializer_list<const char*> allowed) const {
    if (!node.IsMap()) fail(display(key), "must be a mapping", node);
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string name = it->first.Scalar();
      bool known = false;
      for (const char* a : allowed) known = known || name == a;
      if (!known) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        fail(join(key, name), "unknown key (known here: " + list + ")", it->first);
      }
    }
  }

  // The child `name` of the mapping `parent` (at `parent_key`); it must exist.
  YAML::Node required(const YAML::Node& parent, const std::string& parent_key,
                      const std::string& name) const {
    if (!parent.IsMap()) fail(display(parent_key), "must be a mapping", parent);
    YAML::Node node = parent[name];
    if (!node.IsDefined() || node.IsNull()) fail(join(parent_key, name), "missing key", parent);
    return node;
  }

  static bool has(const YAML::Node& parent, const std::string& name) {
    return parent.IsMap() && parent[name].IsDefined() && !parent[name].IsNull();
  }

  double number(const YAML::Node& node, const std::string& key,
                const Lengths* lengths = nullptr) const {
    if (!node.IsScalar()) fail(key, "must be a number", node);
    double value = 0.0;
    try {
      value = evaluate_expression(node.Scalar(), lengths);
    } catch (const std::exception& e) {
      fail(key, e.what(), node);
    }
    if (!std::isfinite(value)) fail(key, "must be finite", node);
    return value;
  }

  double number(const YAML::Node& parent, const std::string& parent_key, const std::string& name,
                const Lengths* lengths = nullptr) const {
    return number(required(parent, parent_key, name), join(parent_key, name), lengths);
  }

  double positive(const YAML::Node& parent, const std::string& parent_key, const std::string& name,
                  const Lengths* lengths = nullptr) const {
    const double value = number(parent, parent_key, name, lengths);
    if (value <= 0.0) fail(join(parent_key, name), "must be positive", parent[name]);
    return value;
  }

  int integer(const YAML::Node& node, const std::string& key) const {
    const double value = number(node, key, nullptr);
    if (value != std::floor(value) || std::fabs(value) > 1e9) {
      fail(key, "must be an integer", node);
    }
    return static_cast<int>(value);
  }

  std::vector<double> numbers(const YAML::Node& node, const std::string& key, size_t count,
                              const Lengths* lengths = nullptr) const {
    if (!node.IsSequence() || node.size() != count) {
      fail(key, "must be a list of " + std::to_string(count) + " numbers", node);
    }
    std::vector<double> values;
    for (size_t i = 0; i < count; ++i) {
      values.push_back(number(node[i], index(key, i), lengths));
    }
    return values;
  }

  std::string text(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar() || node.Scalar().empty()) fail(key, "must be a non-empty text", node);
    return node.Scalar();
  }

  static std::string join(const std::string& parent, const std::string& name) {
    return parent.empty() ? name : parent + "." + name;
  }
  static std::string index(const std::string& key, size_t i) {
    return key + "[" + std::to_string(i) + "]";
  }

 private:
  static std::string display(const std::string& key) { return key.empty() ? "<top>" : key; }

  void reject_duplicates(const YAML::Node& node, const std::string& key) const {
    if (node.IsMap()) {
      std::set<std::string> seen;
      for (auto it = node.begin(); it != node.end(); ++it) {
        const std::string name = it->first.IsScalar() ? it->first.Scalar() : "?";
        if (!it->first.IsScalar()) fail(join(key, name), "keys must be plain names", it->first);
        if (!seen.insert(name).second) fail(join(key, name), "duplicate key", it->first);
        reject_duplicates(it->second, join(key, name));
      }
    } else if (node.IsSequence()) {
      for (size_t i = 0; i < node.size(); ++i) reject_duplicates(node[i], index(key, i));
    }
  }

  std::string source_;
};

}  // namespace ardop
