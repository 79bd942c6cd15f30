// Shared by the detector tests and bench_vision: render a synthetic scene and
// run the Detector on it.
#pragma once

#include "ardop/vision/detectors.hpp"
#include "ardop/vision/synthetic.hpp"

namespace ardop::vision::testing {

struct Rendered {
  synthetic::Frame frame;
  Eigen::Isometry3d cam;
  DetectionResult result;
};

inline DepthView depth_view(const synthetic::Frame& f) {
  return DepthView{f.width, f.height, 2 * static_cast<size_t>(f.width),
                   DepthView::Format::kU16Millimetres,
                   reinterpret_cast<const uint8_t*>(f.depth_mm.data())};
}

inline void render_and_detect(const synthetic::Scene& scene, const Intrinsics& k,
                              const Eigen::Isometry3d& cam, const synthetic::Noise& noise,
                              const Detector& detector, Rendered* out) {
  out->cam = cam;
  synthetic::render(scene, k, cam, noise, &out->frame);
  const cv::Mat rgb(out->frame.height, out->frame.width, CV_8UC3, out->frame.rgb.data());
  detector.detect(rgb, depth_view(out->frame), cam, &out->result);
}

inline std::vector<const Detection*> of_class(const DetectionResult& r, const std::string& name) {
  std::vector<const Detection*> out;
  for (const Detection& d : r.detections)
    if (d.class_name == name) out.push_back(&d);
  return out;
}

}  // namespace ardop::vision::testing
