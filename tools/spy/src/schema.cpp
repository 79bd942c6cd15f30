// Parser of the LCM type language and LCM's fingerprint algorithm. The hash
// follows the LCM type specification ("Fingerprint computation"): start from
// 0x12345678, fold in each member's name, its type name when primitive, and
// its dimensions (count, mode, size text); the fingerprint then adds the
// fingerprints of nested types and rotates left by one bit.
#include "ardop/spy/schema.hpp"

#include <cctype>
#include <cstdlib>
#include <set>

namespace ardop::spy {
namespace {

// LCM's dimension modes as they enter the hash.
constexpr signed char kDimensionModeConstant = 0;
constexpr signed char kDimensionModeVariable = 1;
constexpr int64_t kHashSeed = 0x12345678;

struct PrimitiveInfo {
  const char* name;
  Primitive primitive;
  size_t encoded_size;  // bytes on the wire; strings: the smallest (length + NUL)
};
constexpr PrimitiveInfo kPrimitives[] = {
    {"int8_t", Primitive::kInt8, 1},     {"int16_t", Primitive::kInt16, 2},
    {"int32_t", Primitive::kInt32, 4},   {"int64_t", Primitive::kInt64, 8},
    {"byte", Primitive::kByte, 1},       {"float", Primitive::kFloat, 4},
    {"double", Primitive::kDouble, 8},   {"string", Primitive::kString, 5},
    {"boolean", Primitive::kBoolean, 1},
};

const PrimitiveInfo* find_primitive(const std::string& type_name) {
  for (const PrimitiveInfo& info : kPrimitives) {
    if (type_name == info.name) return &info;
  }
  return nullptr;
}

bool is_integer_type(const std::string& type_name) {
  return type_name == "int8_t" || type_name == "int16_t" || type_name == "int32_t" ||
         type_name == "int64_t";
}

struct Token {
  std::string text;
  int line = 0;
};

// Splits .lcm text into words and punctuation, keeping // comments by line so
// members can carry their documentation (units, "one of MODE_*").
class Tokenizer {
 public:
  Tokenizer(const std::string& source, const std::string& text) : source_(source) {
    int line = 1;
    size_t i = 0;
    while (i < text.size()) {
      const char c = text[i];
      if (c == '\n') {
        ++line;
        ++i;
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        ++i;
      } else if (text.compare(i, 2, "//") == 0) {
        const size_t end = text.find('\n', i);
        std::string comment = text.substr(i + 2, end == std::string::npos ? end : end - i - 2);
        const size_t first = comment.find_first_not_of(" \t");
        const size_t last = comment.find_last_not_of(" \t\r");
        comments_[line] = first == std::string::npos ? "" : comment.substr(first, last - first + 1);
        i = end == std::string::npos ? text.size() : end;
      } else if (text.compare(i, 2, "/*") == 0) {
        const size_t end = text.find("*/", i + 2);
        if (end == std::string::npos) throw SchemaError(where(line) + "unterminated /* comment");
        for (size_t k = i; k < end; ++k) line += text[k] == '\n';
        i = end + 2;
      } else if (std::string("{}[];,=").find(c) != std::string::npos) {
        tokens_.push_back({std::string(1, c), line});
        ++i;
      } else {
        size_t end = i;
        while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end])) &&
               std::string("{}[];,=/").find(text[end]) == std::string::npos) {
          ++end;
        }
        tokens_.push_back({text.substr(i, end - i), line});
        i = end;
      }
    }
  }

  bool done() const { return next_ >= tokens_.size(); }
  const Token& peek() const {
    if (done()) throw SchemaError(where(last_line()) + "unexpected end of file");
    return tokens_[next_];
  }
  Token take() {
    Token token = peek();
    ++next_;
    return token;
  }
  void expect(const std::string& text) {
    const Token token = take();
    if (token.text != text) {
      throw SchemaError(where(token.line) + "expected '" + text + "', found '" + token.text + "'");
    }
  }
  bool accept(const std::string& text) {
    if (!done() && peek().text == text) {
      ++next_;
      return true;
    }
    return false;
  }
  std::string comment_on(int line) const {
    const auto it = comments_.find(line);
    return it == comments_.end() ? "" : it->second;
  }
  std::string where(int line) const { return source_ + ":" + std::to_string(line) + ": "; }

 private:
  int last_line() const { return tokens_.empty() ? 1 : tokens_.back().line; }

  std::string source_;
  std::vector<Token> tokens_;
  size_t next_ = 0;
  std::map<int, std::string> comments_;
};

bool is_identifier(const std::string& text) {
  if (text.empty() || !(std::isalpha(static_cast<unsigned char>(text[0])) || text[0] == '_')) {
    return false;
  }
  for (char c : text) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  return true;
}

std::string take_identifier(Tokenizer& tokens, const char* what) {
  const Token token = tokens.take();
  if (!is_identifier(token.text)) {
    throw SchemaError(tokens.where(token.line) + "expected " + what + ", found '" + token.text +
                      "'");
  }
  return token.text;
}

void parse_constants(Tokenizer& tokens, StructType& type) {
  const Token type_token = tokens.take();
  const bool integer = is_integer_type(type_token.text);
  if (!integer && type_token.text != "float" && type_token.text != "double") {
    throw SchemaError(tokens.where(type_token.line) + "const of type '" + type_token.text +
                      "': only integer, float and double constants exist");
  }
  do {
    Constant constant;
    constant.type_name = type_token.text;
    constant.next_member = type.members.size();
    constant.name = take_identifier(tokens, "a constant name");
    tokens.expect("=");
    const Token value = tokens.take();
    constant.value_text = value.text;
    char* end = nullptr;
    if (integer) {
      constant.integer = std::strtoll(value.text.c_str(), &end, 0);
      constant.real = static_cast<double>(constant.integer);
    } else {
      constant.real = std::strtod(value.text.c_str(), &end);
    }
    if (value.text.empty() || *end != '\0') {
      throw SchemaError(tokens.where(value.line) + "constant " + constant.name + ": '" +
                        value.text + "' is not a " + type_token.text);
    }
    type.constants.push_back(constant);
  } while (tokens.accept(","));
  tokens.expect(";");
}

Dimension parse_dimension(Tokenizer& tokens, const StructType& type) {
  const Token size = tokens.take();
  Dimension dimension;
  if (std::isdigit(static_cast<unsigned char>(size.text[0]))) {
    char* end = nullptr;
    dimension.constant_size = std::strtoll(size.text.c_str(), &end, 0);
    if (*end != '\0' || dimension.constant_size <= 0) {
      throw SchemaError(tokens.where(size.line) + "array size '" + size.text +
                        "' must be a positive integer");
    }
    dimension.size_text = size.text;
    tokens.expect("]");
    return dimension;
  }
  for (const Constant& constant : type.constants) {
    if (constant.name == size.text && is_integer_type(constant.type_name)) {
      // lcm-gen hashes a const-sized dimension as the constant's literal text.
      dimension.constant_size = constant.integer;
      dimension.size_text = constant.value_text;
      tokens.expect("]");
      return dimension;
    }
  }
  for (size_t i = 0; i < type.members.size(); ++i) {
    const Member& member = type.members[i];
    if (member.name == size.text) {
      if (!member.dimensions.empty() || !is_integer_type(member.type_name)) {
        throw SchemaError(tokens.where(size.line) + "array size '" + size.text +
                          "' must be an integer scalar member");
      }
      dimension.variable = true;
      dimension.size_text = size.text;
      dimension.size_member = i;
      tokens.expect("]");
      return dimension;
    }
  }
  throw SchemaError(tokens.where(size.line) + "array size '" + size.text +
                    "' is neither a number, a const nor an earlier member");
}

void parse_members(Tokenizer& tokens, StructType& type) {
  const Token type_token = tokens.take();
  std::string type_name = type_token.text;
  const PrimitiveInfo* primitive = find_primitive(type_name);
  if (primitive == nullptr && type_name.find('.') == std::string::npos) {
    type_name = type.package.empty() ? type_name : type.package + "." + type_name;
  }
  do {
    const Token name = tokens.peek();
    Member member;
    member.name = take_identifier(tokens, "a member name");
    member.type_name = type_name;
    member.primitive = primitive != nullptr ? primitive->primitive : Primitive::kStruct;
    member.comment = tokens.comment_on(name.line);
    if (type.member(member.name) != nullptr) {
      throw SchemaError(tokens.where(name.line) + "duplicate member '" + member.name + "'");
    }
    while (tokens.accept("[")) member.dimensions.push_back(parse_dimension(tokens, type));
    type.members.push_back(member);
  } while (tokens.accept(","));
  tokens.expect(";");
}

void parse_file(const SourceFile& file, std::vector<StructType>& types) {
  Tokenizer tokens(file.name, file.text);
  std::string package;
  if (tokens.accept("package")) {
    package = tokens.take().text;
    tokens.expect(";");
  }
  while (!tokens.done()) {
    const Token keyword = tokens.take();
    if (keyword.text != "struct") {
      throw SchemaError(tokens.where(keyword.line) + "expected 'struct', found '" + keyword.text +
                        "' (enums are not supported)");
    }
    StructType type;
    type.package = package;
    type.name = take_identifier(tokens, "a struct name");
    type.full_name = package.empty() ? type.name : package + "." + type.name;
    type.source = file.name;
    tokens.expect("{");
    while (!tokens.accept("}")) {
      if (tokens.accept("const")) {
        parse_constants(tokens, type);
      } else {
        parse_members(tokens, type);
      }
    }
    types.push_back(std::move(type));
  }
}

uint64_t base_hash(const StructType& type) {
  int64_t hash = kHashSeed;
  for (const Member& member : type.members) {
    hash = lcm_hash_string_update(hash, member.name);
    // Nested types contribute their own fingerprint instead of their name, so
    // renaming a type keeps every message that contains it compatible.
    if (member.primitive != Primitive::kStruct) {
      hash = lcm_hash_string_update(hash, member.type_name);
    }
    hash = lcm_hash_update(hash, static_cast<signed char>(member.dimensions.size()));
    for (const Dimension& dimension : member.dimensions) {
      hash = lcm_hash_update(hash,
                             dimension.variable ? kDimensionModeVariable : kDimensionModeConstant);
      hash = lcm_hash_string_update(hash, dimension.size_text);
    }
  }
  return static_cast<uint64_t>(hash);
}

// As the generated _computeHash: a type already being hashed further up
// contributes 0, which is what makes recursive types terminate.
uint64_t fingerprint(const std::vector<StructType>& types, size_t index,
                     std::vector<size_t>& parents) {
  for (size_t parent : parents) {
    if (parent == index) return 0;
  }
  parents.push_back(index);
  uint64_t hash = types[index].base_hash;
  for (const Member& member : types[index].members) {
    if (member.primitive == Primitive::kStruct) {
      hash += fingerprint(types, member.struct_index, parents);
    }
  }
  parents.pop_back();
  return (hash << 1) + ((hash >> 63) & 1);
}

size_t min_encoded_size(std::vector<StructType>& types, size_t index, std::set<size_t>& visiting) {
  if (!visiting.insert(index).second) return 0;
  size_t total = 0;
  for (const Member& member : types[index].members) {
    size_t count = 1;
    for (const Dimension& dimension : member.dimensions) {
      count = dimension.variable ? 0 : count * static_cast<size_t>(dimension.constant_size);
    }
    const PrimitiveInfo* primitive = find_primitive(member.type_name);
    const size_t element = primitive != nullptr
                               ? primitive->encoded_size
                               : min_encoded_size(types, member.struct_index, visiting);
    total += count * element;
  }
  visiting.erase(index);
  return total;
}

}  // namespace

int64_t lcm_hash_update(int64_t hash, signed char c) {
  // ((v << 8) ^ (v >> 55)) + c on a signed 64-bit value, with the shift
  // right arithmetic, done in unsigned arithmetic so no step is undefined.
  const uint64_t v = static_cast<uint64_t>(hash);
  const uint64_t shifted_right = (v >> 55) | ((v >> 63) != 0 ? ~(~uint64_t{0} >> 55) : 0);
  return static_cast<int64_t>(((v << 8) ^ shifted_right) + static_cast<uint64_t>(int64_t{c}));
}

int64_t lcm_hash_string_update(int64_t hash, const std::string& text) {
  hash = lcm_hash_update(hash, static_cast<signed char>(text.size()));
  for (char c : text) hash = lcm_hash_update(hash, static_cast<signed char>(c));
  return hash;
}

const char* primitive_name(Primitive primitive) {
  for (const PrimitiveInfo& info : kPrimitives) {
    if (info.primitive == primitive) return info.name;
  }
  return "struct";
}

const Member* StructType::member(const std::string& member_name) const {
  for (const Member& m : members) {
    if (m.name == member_name) return &m;
  }
  return nullptr;
}

const StructType* Schema::find(const std::string& full_name) const {
  const auto it = by_name_.find(full_name);
  return it == by_name_.end() ? nullptr : &types_[it->second];
}

const StructType* Schema::find_by_fingerprint(uint64_t fingerprint_value) const {
  const auto it = by_fingerprint_.find(fingerprint_value);
  return it == by_fingerprint_.end() ? nullptr : &types_[it->second];
}

Schema parse_schema(const std::vector<SourceFile>& files) {
  Schema schema;
  for (const SourceFile& file : files) parse_file(file, schema.types_);
  for (size_t i = 0; i < schema.types_.size(); ++i) {
    const StructType& type = schema.types_[i];
    if (!schema.by_name_.emplace(type.full_name, i).second) {
      throw SchemaError(type.source + ": type " + type.full_name + " is defined twice");
    }
  }
  for (StructType& type : schema.types_) {
    for (Member& member : type.members) {
      if (member.primitive != Primitive::kStruct) continue;
      const auto it = schema.by_name_.find(member.type_name);
      if (it == schema.by_name_.end()) {
        throw SchemaError(type.source + ": member " + type.full_name + "." + member.name +
                          " has unknown type " + member.type_name);
      }
      member.struct_index = it->second;
    }
    type.base_hash = base_hash(type);
  }
  for (size_t i = 0; i < schema.types_.size(); ++i) {
    std::vector<size_t> parents;
    std::set<size_t> visiting;
    StructType& type = schema.types_[i];
    type.fingerprint = fingerprint(schema.types_, i, parents);
    type.min_encoded_size = min_encoded_size(schema.types_, i, visiting);
    // Two types with identical members share a fingerprint (LCM allows it);
    // the wire cannot tell them apart, so the first one names both.
    schema.by_fingerprint_.emplace(type.fingerprint, i);
  }
  return schema;
}

}  // namespace ardop::spy
