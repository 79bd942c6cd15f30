// The .lcm files of the message catalogue (lcmtypes/), embedded in the binary
// at build time so ardop-spy decodes every ARDOP type wherever it is copied.
#pragma once

#include <vector>

#include "ardop/spy/schema.hpp"

namespace ardop::spy {

// Every lcmtypes/*.lcm file as it was when the binary was built.
const std::vector<SourceFile>& embedded_catalogue();

}  // namespace ardop::spy
