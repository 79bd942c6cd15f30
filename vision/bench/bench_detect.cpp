// Detection figures of bench_vision: none until the detectors land.
#include "bench_detect.hpp"

void bench_detection(const ardop::RobotDescription&, const ardop::vision::VisionConfig&,
                     std::map<std::string, double>*) {}
