// The message catalogue as data: a parser for LCM type definitions (.lcm
// files) and LCM's fingerprint algorithm, so ardop-spy can name and decode any
// message from its schema alone, with no generated code. Pure: text in,
// schema out; no files, no bus. Parsing happens at start-up, so a bad file is
// a SchemaError naming the file and line.
//
//   Schema schema = parse_schema({{"heartbeat_t.lcm", text}});
//   const StructType* type = schema.find_by_fingerprint(fingerprint_read_from_the_wire);
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace ardop::spy {

class SchemaError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The primitive types of the LCM type specification; kStruct for a nested type.
enum class Primitive {
  kInt8,
  kInt16,
  kInt32,
  kInt64,
  kByte,
  kFloat,
  kDouble,
  kString,
  kBoolean,
  kStruct
};

struct Dimension {
  bool variable = false;  // true: the length is the value of another member
  // As LCM hashes it: the member's name (variable) or the decimal count
  // (constant, also when the count is given by a const declaration).
  std::string size_text;
  int64_t constant_size = 0;  // the count, when !variable
  size_t size_member = 0;     // index of the member holding the length, when variable
};

struct Member {
  std::string name;
  std::string type_name;  // "double", or a qualified struct name such as "ardop.joint_trajectory_t"
  Primitive primitive = Primitive::kStruct;
  size_t struct_index = 0;            // into Schema::types(), when primitive == kStruct
  std::vector<Dimension> dimensions;  // outermost first; empty for a scalar
  std::string comment;                // the // comment on the member's line, without the slashes
};

struct Constant {
  std::string name;
  std::string type_name;
  std::string value_text;  // as written in the .lcm file
  int64_t integer = 0;     // for integer constants
  double real = 0.0;       // for float and double constants
  size_t next_member = 0;  // index of the member declared after it: the one it usually names
};

struct StructType {
  std::string package;
  std::string name;       // "heartbeat_t"
  std::string full_name;  // "ardop.heartbeat_t"
  std::string source;     // file it came from, for error messages
  std::vector<Member> members;
  std::vector<Constant> constants;
  uint64_t base_hash = 0;  // LCM's hash of the members alone
  uint64_t fingerprint =
      0;  // the first 8 bytes of every message: base hash with nested types folded in
  size_t min_encoded_size = 0;  // bytes of the smallest possible body (no fingerprint)

  const Member* member(const std::string& member_name) const;
};

struct SourceFile {
  std::string name;  // file name shown in errors
  std::string text;
};

class Schema {
 public:
  const std::vector<StructType>& types() const { return types_; }
  const StructType* find(const std::string& full_name) const;
  const StructType* find_by_fingerprint(uint64_t fingerprint) const;

 private:
  friend Schema parse_schema(const std::vector<SourceFile>& files);
  std::vector<StructType> types_;
  std::map<std::string, size_t> by_name_;
  std::map<uint64_t, size_t> by_fingerprint_;
};

// Parses every file, resolves nested types across files and computes every
// fingerprint. Throws SchemaError ("file:line: what") on a syntax error, an
// unknown type or a bad array dimension.
Schema parse_schema(const std::vector<SourceFile>& files);

// LCM's 64-bit hash step, exposed for tests of the algorithm itself.
int64_t lcm_hash_update(int64_t hash, signed char c);
int64_t lcm_hash_string_update(int64_t hash, const std::string& text);

const char* primitive_name(Primitive primitive);

}  // namespace ardop::spy
