// Rendering of decoded messages as indented "name: value" lines.
#include "ardop/spy/format.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <regex>

namespace ardop::spy {
namespace {

std::string upper(const std::string& text) {
  std::string out = text;
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (unsigned char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c == '\n') {
      out += "\\n";
    } else if (c < 0x20 || c == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", c);
      out += escaped;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

// The const group a member's comment refers to: "one of MODE_*" gives "MODE_".
std::string commented_prefix(const std::string& comment) {
  static const std::regex group("([A-Z][A-Z0-9_]*_)\\*");
  std::smatch match;
  return std::regex_search(comment, match, group) ? match[1].str() : "";
}

class Printer {
 public:
  Printer(const FormatOptions& options, std::string& out) : options_(options), out_(out) {}

  void fields(const Value& message, const std::string& indent) {
    if (message.type == nullptr) return;
    for (size_t i = 0; i < message.elements.size() && i < message.type->members.size(); ++i) {
      member(*message.type, message.type->members[i], message.elements[i], indent);
    }
  }

 private:
  void member(const StructType& type, const Member& m, const Value& value,
              const std::string& indent) {
    if (m.primitive == Primitive::kStruct) {
      if (value.kind == Value::Kind::kStruct) {
        out_ += indent + m.name + ":\n";
        fields(value, indent + options_.indent);
        return;
      }
      struct_array(m.name, value, indent);
      return;
    }
    out_ += indent + m.name + ": " + inline_value(value, m.primitive == Primitive::kFloat);
    if (value.kind == Value::Kind::kInteger && m.dimensions.empty()) {
      const std::string names = const_names(type, m, value.integer);
      if (!names.empty()) out_ += " (" + names + ")";
    }
    out_ += "\n";
  }

  // Arrays of structs: one indented block per element, named by its index.
  void struct_array(const std::string& name, const Value& value, const std::string& indent) {
    const size_t shown = std::min(value.elements.size(), options_.max_array_elements);
    if (value.elements.empty()) out_ += indent + name + ": []\n";
    for (size_t i = 0; i < shown; ++i) {
      const Value& element = value.elements[i];
      if (element.kind == Value::Kind::kStruct) {
        out_ += indent + name + "[" + std::to_string(i) + "]:\n";
        fields(element, indent + options_.indent);
      } else {
        struct_array(name + "[" + std::to_string(i) + "]", element, indent);
      }
    }
    if (shown < value.elements.size()) {
      out_ +=
          indent + name + ": ... (" + std::to_string(value.elements.size() - shown) + " more)\n";
    }
  }

  std::string inline_value(const Value& value, bool is_float) const {
    switch (value.kind) {
      case Value::Kind::kInteger:
        return std::to_string(value.integer);
      case Value::Kind::kReal:
        return format_real(value.real, is_float);
      case Value::Kind::kBoolean:
        return value.boolean ? "true" : "false";
      case Value::Kind::kString:
        return quoted(value.text);
      case Value::Kind::kBytes: {
        std::string out = "<" + std::to_string(value.text.size()) + " bytes>";
        const size_t shown = std::min(value.text.size(), options_.max_array_elements);
        for (size_t i = 0; i < shown; ++i) {
          char hex[4];
          std::snprintf(hex, sizeof hex, " %02x", static_cast<unsigned char>(value.text[i]));
          out += hex;
        }
        if (shown < value.text.size()) out += " ...";
        return out;
      }
      case Value::Kind::kArray: {
        std::string out = "[";
        const size_t shown = std::min(value.elements.size(), options_.max_array_elements);
        for (size_t i = 0; i < shown; ++i) {
          if (i > 0) out += ", ";
          out += inline_value(value.elements[i], is_float);
        }
        if (shown < value.elements.size()) {
          out += ", ... (" + std::to_string(value.elements.size() - shown) + " more)";
        }
        return out + "]";
      }
      case Value::Kind::kStruct:
        return "{...}";
    }
    return "?";
  }

  const FormatOptions& options_;
  std::string& out_;
};

}  // namespace

std::string format_real(double value, bool is_float) {
  char text[64];
  const auto result = is_float ? std::to_chars(text, text + sizeof text, static_cast<float>(value))
                               : std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

std::string const_names(const StructType& type, const Member& member, int64_t value) {
  std::vector<const Constant*> group;
  const std::string prefix = commented_prefix(member.comment);
  size_t index = type.members.size();
  for (size_t i = 0; i < type.members.size(); ++i) {
    if (type.members[i].name == member.name) index = i;
  }
  for (const Constant& constant : type.constants) {
    if (constant.type_name == "float" || constant.type_name == "double") continue;
    if (prefix.empty() ? constant.next_member == index
                       : constant.name.compare(0, prefix.size(), prefix) == 0) {
      group.push_back(&constant);
    }
  }
  if (group.empty() && prefix.empty()) {
    const std::string own = upper(member.name) + "_";
    for (const Constant& constant : type.constants) {
      if (constant.name.compare(0, own.size(), own) == 0) group.push_back(&constant);
    }
  }
  const bool bit_set = member.comment.find("bit set") != std::string::npos;
  std::string names;
  for (const Constant* constant : group) {
    const bool matches =
        bit_set && value != 0
            ? constant->integer != 0 && (value & constant->integer) == constant->integer
            : constant->integer == value;
    if (matches) names += (names.empty() ? "" : "|") + constant->name;
  }
  return names;
}

std::string format_fields(const Value& message, const FormatOptions& options) {
  std::string out;
  Printer(options, out).fields(message, options.indent);
  return out;
}

}  // namespace ardop::spy
