// The dynamic codec: LCM's wire format (big-endian integers and IEEE floats,
// strings as int32 length including the NUL, then the bytes and the NUL,
// booleans and bytes as one byte, arrays as their elements with no length
// prefix, nested structs without fingerprint) driven by the schema.
#include "ardop/spy/codec.hpp"

#include <cstring>
#include <stdexcept>

namespace ardop::spy {
namespace {

constexpr size_t kFingerprintSize = 8;

class Reader {
 public:
  Reader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  size_t remaining() const { return size_ - position_; }
  size_t position() const { return position_; }
  bool read_unsigned(size_t bytes, uint64_t* out) {
    if (remaining() < bytes) return false;
    uint64_t v = 0;
    for (size_t i = 0; i < bytes; ++i) v = (v << 8) | data_[position_ + i];
    position_ += bytes;
    *out = v;
    return true;
  }
  bool read_raw(size_t bytes, std::string* out) {
    if (remaining() < bytes) return false;
    out->assign(reinterpret_cast<const char*>(data_ + position_), bytes);
    position_ += bytes;
    return true;
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t position_ = 0;
};

int64_t sign_extend(uint64_t v, size_t bytes) {
  const unsigned bits = static_cast<unsigned>(bytes * 8);
  if (bits == 64) return static_cast<int64_t>(v);
  const uint64_t sign = uint64_t{1} << (bits - 1);
  return static_cast<int64_t>((v ^ sign) - sign);
}

size_t integer_size(Primitive primitive) {
  switch (primitive) {
    case Primitive::kInt8:
    case Primitive::kByte:
    case Primitive::kBoolean:
      return 1;
    case Primitive::kInt16:
      return 2;
    case Primitive::kInt32:
    case Primitive::kFloat:
      return 4;
    default:
      return 8;
  }
}

class Decoder {
 public:
  Decoder(const Schema& schema, Reader& reader) : schema_(schema), reader_(reader) {}

  DecodeStatus decode_struct(const StructType& type, Value* out) {
    out->kind = Value::Kind::kStruct;
    out->type = &type;
    out->elements.assign(type.members.size(), Value{});
    for (size_t i = 0; i < type.members.size(); ++i) {
      const DecodeStatus status = decode_dimensions(type.members[i], 0, *out, &out->elements[i]);
      if (status != DecodeStatus::kOk) return status;
    }
    return DecodeStatus::kOk;
  }

 private:
  DecodeStatus decode_dimensions(const Member& member, size_t depth, const Value& parent,
                                 Value* out) {
    if (depth == member.dimensions.size()) return decode_scalar(member, out);
    const Dimension& dimension = member.dimensions[depth];
    const int64_t count = dimension.variable ? parent.elements[dimension.size_member].integer
                                             : dimension.constant_size;
    if (count < 0) return DecodeStatus::kBadLength;
    const size_t n = static_cast<size_t>(count);
    // Refuse an impossible length before allocating for it: a garbage length
    // must not make the spy reserve gigabytes.
    if (n > reader_.remaining() / min_size(member, depth + 1)) {
      return DecodeStatus::kTruncated;
    }
    if (member.primitive == Primitive::kByte && depth + 1 == member.dimensions.size()) {
      out->kind = Value::Kind::kBytes;
      return reader_.read_raw(n, &out->text) ? DecodeStatus::kOk : DecodeStatus::kTruncated;
    }
    out->kind = Value::Kind::kArray;
    out->elements.assign(n, Value{});
    for (Value& element : out->elements) {
      const DecodeStatus status = decode_dimensions(member, depth + 1, parent, &element);
      if (status != DecodeStatus::kOk) return status;
    }
    return DecodeStatus::kOk;
  }

  // Smallest encoding of one element of member's array below depth; at least
  // 1 so that an empty struct cannot make a huge length cost nothing to check.
  size_t min_size(const Member& member, size_t depth) const {
    size_t element = 1;
    if (member.primitive == Primitive::kStruct) {
      element = schema_.types()[member.struct_index].min_encoded_size;
    } else if (member.primitive == Primitive::kString) {
      element = 5;
    } else {
      element = integer_size(member.primitive);
    }
    for (size_t d = depth; d < member.dimensions.size(); ++d) {
      element *= member.dimensions[d].variable
                     ? 0
                     : static_cast<size_t>(member.dimensions[d].constant_size);
    }
    return element == 0 ? 1 : element;
  }

  DecodeStatus decode_scalar(const Member& member, Value* out) {
    uint64_t raw = 0;
    switch (member.primitive) {
      case Primitive::kStruct:
        return decode_struct(schema_.types()[member.struct_index], out);
      case Primitive::kString: {
        if (!reader_.read_unsigned(4, &raw)) return DecodeStatus::kTruncated;
        const int64_t length = sign_extend(raw, 4);
        if (length < 1) return DecodeStatus::kBadString;
        if (!reader_.read_raw(static_cast<size_t>(length), &out->text)) {
          return DecodeStatus::kTruncated;
        }
        if (out->text.back() != '\0') return DecodeStatus::kBadString;
        out->text.pop_back();
        out->kind = Value::Kind::kString;
        return DecodeStatus::kOk;
      }
      case Primitive::kFloat: {
        if (!reader_.read_unsigned(4, &raw)) return DecodeStatus::kTruncated;
        const uint32_t bits = static_cast<uint32_t>(raw);
        float f;
        std::memcpy(&f, &bits, sizeof f);
        out->kind = Value::Kind::kReal;
        out->real = f;
        return DecodeStatus::kOk;
      }
      case Primitive::kDouble: {
        if (!reader_.read_unsigned(8, &raw)) return DecodeStatus::kTruncated;
        std::memcpy(&out->real, &raw, sizeof out->real);
        out->kind = Value::Kind::kReal;
        return DecodeStatus::kOk;
      }
      case Primitive::kBoolean:
        if (!reader_.read_unsigned(1, &raw)) return DecodeStatus::kTruncated;
        out->kind = Value::Kind::kBoolean;
        out->boolean = raw != 0;
        return DecodeStatus::kOk;
      case Primitive::kByte:
        if (!reader_.read_unsigned(1, &raw)) return DecodeStatus::kTruncated;
        out->kind = Value::Kind::kInteger;
        out->integer = static_cast<int64_t>(raw);
        return DecodeStatus::kOk;
      default: {
        const size_t bytes = integer_size(member.primitive);
        if (!reader_.read_unsigned(bytes, &raw)) return DecodeStatus::kTruncated;
        out->kind = Value::Kind::kInteger;
        out->integer = sign_extend(raw, bytes);
        return DecodeStatus::kOk;
      }
    }
  }

  const Schema& schema_;
  Reader& reader_;
};

class Encoder {
 public:
  Encoder(const Schema& schema, std::vector<uint8_t>& out) : schema_(schema), out_(out) {}

  void put_unsigned(uint64_t v, size_t bytes) {
    for (size_t i = bytes; i-- > 0;) out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }

  void encode_struct(const StructType& type, const Value& value) {
    if (value.kind != Value::Kind::kStruct || value.elements.size() != type.members.size()) {
      throw std::invalid_argument("value is not a " + type.full_name);
    }
    for (size_t i = 0; i < type.members.size(); ++i) {
      encode_dimensions(type.members[i], 0, value, value.elements[i]);
    }
  }

 private:
  void encode_dimensions(const Member& member, size_t depth, const Value& parent,
                         const Value& value) {
    if (depth == member.dimensions.size()) {
      encode_scalar(member, value);
      return;
    }
    const Dimension& dimension = member.dimensions[depth];
    const int64_t count = dimension.variable ? parent.elements[dimension.size_member].integer
                                             : dimension.constant_size;
    const bool bytes =
        member.primitive == Primitive::kByte && depth + 1 == member.dimensions.size();
    const size_t have = bytes ? value.text.size() : value.elements.size();
    if (count < 0 || have != static_cast<size_t>(count)) {
      throw std::invalid_argument(member.name + ": " + std::to_string(have) +
                                  " elements where the schema says " + std::to_string(count));
    }
    if (bytes) {
      out_.insert(out_.end(), value.text.begin(), value.text.end());
      return;
    }
    for (const Value& element : value.elements) {
      encode_dimensions(member, depth + 1, parent, element);
    }
  }

  void encode_scalar(const Member& member, const Value& value) {
    switch (member.primitive) {
      case Primitive::kStruct:
        encode_struct(schema_.types()[member.struct_index], value);
        return;
      case Primitive::kString:
        put_unsigned(value.text.size() + 1, 4);
        out_.insert(out_.end(), value.text.begin(), value.text.end());
        out_.push_back(0);
        return;
      case Primitive::kFloat: {
        const float f = static_cast<float>(value.real);
        uint32_t bits;
        std::memcpy(&bits, &f, sizeof bits);
        put_unsigned(bits, 4);
        return;
      }
      case Primitive::kDouble: {
        uint64_t bits;
        std::memcpy(&bits, &value.real, sizeof bits);
        put_unsigned(bits, 8);
        return;
      }
      case Primitive::kBoolean:
        put_unsigned(value.boolean ? 1 : 0, 1);
        return;
      default:
        put_unsigned(static_cast<uint64_t>(value.integer), integer_size(member.primitive));
        return;
    }
  }

  const Schema& schema_;
  std::vector<uint8_t>& out_;
};

}  // namespace

const Value* Value::field(const std::string& member_name) const {
  if (kind != Kind::kStruct || type == nullptr) return nullptr;
  for (size_t i = 0; i < type->members.size() && i < elements.size(); ++i) {
    if (type->members[i].name == member_name) return &elements[i];
  }
  return nullptr;
}

const char* to_string(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk:
      return "ok";
    case DecodeStatus::kTooShort:
      return "shorter than a fingerprint";
    case DecodeStatus::kUnknownFingerprint:
      return "unknown fingerprint";
    case DecodeStatus::kTruncated:
      return "truncated";
    case DecodeStatus::kBadLength:
      return "negative array length";
    case DecodeStatus::kBadString:
      return "malformed string";
    case DecodeStatus::kTrailingBytes:
      return "trailing bytes";
  }
  return "?";
}

bool read_fingerprint(const uint8_t* data, size_t size, uint64_t* fingerprint) {
  Reader reader(data, size);
  return reader.read_unsigned(kFingerprintSize, fingerprint);
}

DecodeStatus decode_body(const StructType& type, const Schema& schema, const uint8_t* data,
                         size_t size, Value* out) {
  Reader reader(data, size);
  Decoder decoder(schema, reader);
  const DecodeStatus status = decoder.decode_struct(type, out);
  if (status != DecodeStatus::kOk) return status;
  return reader.remaining() == 0 ? DecodeStatus::kOk : DecodeStatus::kTrailingBytes;
}

DecodeStatus decode_message(const Schema& schema, const uint8_t* data, size_t size,
                            DecodedMessage* out) {
  *out = DecodedMessage{};
  if (!read_fingerprint(data, size, &out->fingerprint)) return DecodeStatus::kTooShort;
  out->type = schema.find_by_fingerprint(out->fingerprint);
  if (out->type == nullptr) return DecodeStatus::kUnknownFingerprint;
  return decode_body(*out->type, schema, data + kFingerprintSize, size - kFingerprintSize,
                     &out->value);
}

std::vector<uint8_t> encode_message(const Schema& schema, const StructType& type,
                                    const Value& value) {
  std::vector<uint8_t> out;
  Encoder encoder(schema, out);
  encoder.put_unsigned(type.fingerprint, kFingerprintSize);
  encoder.encode_struct(type, value);
  return out;
}

}  // namespace ardop::spy
