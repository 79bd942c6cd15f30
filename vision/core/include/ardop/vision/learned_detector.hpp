// The optional learned detector (config/vision.yaml `detection.yolo`): a YOLO
// network run by OpenCV's DNN module, as the paper ran YOLOv3. Its boxes go
// through localise_boxes() (box_localisation.hpp) into the same detections
// as the colour classes, named "yolo:<class>".
//
// Two model layouts, chosen by the model file's extension:
//  - Darknet (.weights with its .cfg, e.g. yolov3.weights + yolov3.cfg): the
//    outputs of the [yolo] layers, rows [cx, cy, w, h] normalised to the
//    image, objectness, then per-class scores already multiplied by it;
//  - ONNX (.onnx, the YOLOv5 export layout): one output 1 x N x (5 + classes),
//    [cx, cy, w, h] in network-input pixels, objectness, class probabilities;
//    score = objectness * class probability.
// The image is resized (not letterboxed) to input_size x input_size, RGB,
// scaled to 0..1. Boxes below `confidence` are dropped, then non-maximum
// suppression per class at IoU `nms`.
// Loading throws VisionConfigError naming the file; detect() does not throw
// for a well-formed image (an empty or non-RGB8 image gives no boxes).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ardop/vision/box_localisation.hpp"
#include "ardop/vision/vision_config.hpp"

namespace ardop::vision {

enum class YoloLayout { kDarknet, kOnnxYoloV5 };

// Network outputs to image boxes (pure; what detect() does after forward()).
std::vector<ImageBox> decode_yolo(const std::vector<cv::Mat>& outputs, YoloLayout layout,
                                  cv::Size image_size, int input_size, double confidence,
                                  double nms, const std::vector<std::string>& class_names);

// "yolo:<name>" for a class id, "yolo:class<id>" without a name for it.
std::string yolo_class_name(int class_id, const std::vector<std::string>& class_names);

class LearnedDetector {
 public:
  // Relative model, model_config and classes paths are taken from
  // relative_to_dir (the directory of vision.yaml). Throws VisionConfigError.
  LearnedDetector(const YoloConfig& config, const std::string& relative_to_dir);
  ~LearnedDetector();
  LearnedDetector(const LearnedDetector&) = delete;
  LearnedDetector& operator=(const LearnedDetector&) = delete;

  // rgb: CV_8UC3 in RGB order.
  std::vector<ImageBox> detect(const cv::Mat& rgb);

  YoloLayout layout() const { return layout_; }
  const std::vector<std::string>& class_names() const { return class_names_; }

 private:
  struct Net;
  std::unique_ptr<Net> net_;
  YoloConfig config_;
  YoloLayout layout_;
  std::vector<std::string> class_names_;
};

// True when the configuration asks for a learned detector (model set).
inline bool learned_detector_configured(const YoloConfig& config) {
  return !config.model.empty();
}

}  // namespace ardop::vision
