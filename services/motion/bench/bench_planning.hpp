// The planning and move-timing parts of bench_motion (see bench_motion.cpp).
#pragma once

#include <map>
#include <string>

#include "ardop/description.hpp"

namespace bench {

void planning_figures(const ardop::RobotDescription& robot, const std::string& source_dir,
                      std::map<std::string, double>& out);
// The pick-and-place experiment's arm moves (bench_moves.cpp): trajectory durations.
void move_figures(const ardop::RobotDescription& robot, const std::string& source_dir,
                  std::map<std::string, double>& out);

}  // namespace bench
