// Detection figures of bench_vision (filled in by bench_detect.cpp).
#pragma once
#include <map>
#include <string>

#include "ardop/description.hpp"
#include "ardop/vision/vision_config.hpp"

void bench_detection(const ardop::RobotDescription& robot,
                     const ardop::vision::VisionConfig& config,
                     std::map<std::string, double>* figures);
