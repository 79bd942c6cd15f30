// YOLO through OpenCV DNN (see learned_detector.hpp).
#include "ardop/vision/learned_detector.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/dnn.hpp>

namespace ardop::vision {
namespace {

std::string resolve(const std::string& path, const std::string& dir) {
  if (path.empty() || path.front() == '/' || dir.empty()) return path;
  return dir + "/" + path;
}

bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void require_file(const std::string& path, const char* key) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw VisionConfigError(std::string("detection.yolo.") + key + ": cannot read '" + path + "'");
  }
}

struct Candidate {
  int class_id;
  float score;
  cv::Rect box;
};

}  // namespace

struct LearnedDetector::Net {
  cv::dnn::Net net;
  std::vector<std::string> output_names;
};

std::string yolo_class_name(int class_id, const std::vector<std::string>& class_names) {
  if (class_id >= 0 && class_id < static_cast<int>(class_names.size()))
    return "yolo:" + class_names[class_id];
  return "yolo:class" + std::to_string(class_id);
}

std::vector<ImageBox> decode_yolo(const std::vector<cv::Mat>& outputs, YoloLayout layout,
                                  cv::Size image_size, int input_size, double confidence,
                                  double nms, const std::vector<std::string>& class_names) {
  std::vector<Candidate> candidates;
  for (const cv::Mat& output : outputs) {
    if (output.type() != CV_32F || output.total() == 0) continue;
    // Rows of 5 + classes values, whatever the leading dimensions.
    const int row_length = output.size[output.dims - 1];
    if (row_length < 6) continue;
    const int rows = static_cast<int>(output.total() / row_length);
    const cv::Mat table(rows, row_length, CV_32F, const_cast<float*>(output.ptr<float>()));
    // Darknet: normalised to the image; ONNX: network-input pixels.
    const double sx =
        layout == YoloLayout::kDarknet ? image_size.width : image_size.width / double(input_size);
    const double sy =
        layout == YoloLayout::kDarknet ? image_size.height : image_size.height / double(input_size);
    for (int r = 0; r < rows; ++r) {
      const float* row = table.ptr<float>(r);
      const float* scores = row + 5;
      const int classes = row_length - 5;
      const int best = static_cast<int>(std::max_element(scores, scores + classes) - scores);
      const float score = layout == YoloLayout::kDarknet ? scores[best] : row[4] * scores[best];
      if (!(score >= confidence)) continue;
      const double w = row[2] * sx, h = row[3] * sy;
      const double x = row[0] * sx - 0.5 * w, y = row[1] * sy - 0.5 * h;
      if (!(w > 0 && h > 0)) continue;
      candidates.push_back(
          {best, score,
           cv::Rect(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)),
                    static_cast<int>(std::lround(w)), static_cast<int>(std::lround(h)))});
    }
  }
  // Non-maximum suppression within each class.
  std::map<int, std::vector<size_t>> by_class;
  for (size_t i = 0; i < candidates.size(); ++i) by_class[candidates[i].class_id].push_back(i);
  std::vector<ImageBox> out;
  for (const auto& [class_id, members] : by_class) {
    std::vector<cv::Rect> rects;
    std::vector<float> scores;
    for (size_t i : members) {
      rects.push_back(candidates[i].box);
      scores.push_back(candidates[i].score);
    }
    std::vector<int> kept;
    cv::dnn::NMSBoxes(rects, scores, static_cast<float>(confidence), static_cast<float>(nms), kept);
    for (int k : kept) {
      ImageBox b;
      b.class_id = class_id;
      b.class_name = yolo_class_name(class_id, class_names);
      b.confidence = std::min(1.0f, scores[k]);
      b.box = rects[k];
      out.push_back(b);
    }
  }
  std::sort(out.begin(), out.end(),
            [](const ImageBox& a, const ImageBox& b) { return a.confidence > b.confidence; });
  return out;
}

LearnedDetector::LearnedDetector(const YoloConfig& config, const std::string& relative_to_dir)
    : net_(std::make_unique<Net>()), config_(config) {
  if (config.model.empty()) throw VisionConfigError("detection.yolo.model: empty (no model)");
  const std::string model = resolve(config.model, relative_to_dir);
  require_file(model, "model");
  if (ends_with(model, ".onnx")) {
    layout_ = YoloLayout::kOnnxYoloV5;
  } else if (ends_with(model, ".weights")) {
    layout_ = YoloLayout::kDarknet;
    if (config.model_config.empty()) {
      throw VisionConfigError("detection.yolo.model_config: a Darknet model needs its .cfg");
    }
  } else {
    throw VisionConfigError("detection.yolo.model: '" + model +
                            "': a Darknet .weights (with model_config .cfg) or an .onnx");
  }
  const std::string cfg = resolve(config.model_config, relative_to_dir);
  if (layout_ == YoloLayout::kDarknet) require_file(cfg, "model_config");
  if (!config.classes.empty()) {
    const std::string classes = resolve(config.classes, relative_to_dir);
    std::ifstream in(classes);
    if (!in) throw VisionConfigError("detection.yolo.classes: cannot read '" + classes + "'");
    for (std::string line; std::getline(in, line);) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (!line.empty()) class_names_.push_back(line);
    }
  }
  try {
    net_->net = layout_ == YoloLayout::kDarknet ? cv::dnn::readNetFromDarknet(cfg, model)
                                                : cv::dnn::readNetFromONNX(model);
  } catch (const cv::Exception& e) {
    throw VisionConfigError("detection.yolo.model: '" + model +
                            "': OpenCV cannot load it: " + e.what());
  }
  if (net_->net.empty()) {
    throw VisionConfigError("detection.yolo.model: '" + model + "': OpenCV loaded no network");
  }
  net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  net_->output_names = net_->net.getUnconnectedOutLayersNames();
}

LearnedDetector::~LearnedDetector() = default;

std::vector<ImageBox> LearnedDetector::detect(const cv::Mat& rgb) {
  if (rgb.empty() || rgb.type() != CV_8UC3) return {};
  // The image is RGB already: no channel swap.
  const cv::Mat blob =
      cv::dnn::blobFromImage(rgb, 1.0 / 255.0, cv::Size(config_.input_size, config_.input_size),
                             cv::Scalar(), false, false);
  net_->net.setInput(blob);
  std::vector<cv::Mat> outputs;
  net_->net.forward(outputs, net_->output_names);
  return decode_yolo(outputs, layout_, rgb.size(), config_.input_size, config_.confidence,
                     config_.nms, class_names_);
}

}  // namespace ardop::vision
