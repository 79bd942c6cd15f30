// Text rendering of decoded messages for ardop-spy: one line per field, by
// name, nested types indented, long arrays shortened, and integer fields
// annotated with the const names the catalogue documents for them
// ("mode: 2 (MODE_FOLLOWING)", "faults: 5 (FAULT_SERIAL_LINK|FAULT_LIMIT)").
#pragma once

#include <cstddef>
#include <string>

#include "ardop/spy/codec.hpp"
#include "ardop/spy/schema.hpp"

namespace ardop::spy {

struct FormatOptions {
  size_t max_array_elements = 16;  // longer arrays show this many, then "... (N more)"
  std::string indent = "  ";       // prefix of every line
};

// Every field of a decoded struct, one "name: value" line each (nested structs
// and arrays of structs as indented blocks); ends with a newline.
std::string format_fields(const Value& message, const FormatOptions& options);

// The const declarations that name an integer member's values: those its
// comment points to ("one of MODE_*", "bit set of FAULT_*", "FORMAT_*"), else
// those declared just before it (the catalogue's convention), else those
// whose name starts with the member's name in capitals; empty if none.
// For a bit set (the comment says so) the names of the bits set, joined by |.
std::string const_names(const StructType& type, const Member& member, int64_t value);

// Shortest text that reads back to the same double (and float).
std::string format_real(double value, bool is_float);

}  // namespace ardop::spy
