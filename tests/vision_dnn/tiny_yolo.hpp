// A tiny Darknet YOLO written by the tests themselves (no download), shared
// by the learned detector's tests and ardop-vision's service test.
#pragma once

#include <cstdint>
#include <fstream>
#include <string>

#include "ardop/vision/vision_config.hpp"

namespace ardop::vision::testing {

// The network: 64 x 64 input, a 16 x 16 max-pool (a 4 x 4 grid), a 1 x 1
// convolution giving [tx ty tw th objectness class0 class1] per cell, a yolo
// layer with one 16 x 16 anchor: each box is exactly its grid cell. The
// objectness logit is 20 R - 10 G - 10 B - 5 (R, G, B the cell's maxima in
// 0..1): red cells fire, white, grey and dark ones do not; class 0 always wins.
inline constexpr const char* kCfg =
    "[net]\nwidth=64\nheight=64\nchannels=3\n\n"
    "[maxpool]\nsize=16\nstride=16\npadding=0\n\n"
    "[convolutional]\nsize=1\nstride=1\npad=0\nfilters=7\nactivation=linear\n\n"
    "[yolo]\nmask=0\nanchors=16,16\nclasses=2\nnum=1\n";

inline void write_model(const std::string& cfg_path, const std::string& weights_path,
                        const std::string& names_path) {
  std::ofstream(cfg_path) << kCfg;
  std::ofstream weights(weights_path, std::ios::binary);
  const int32_t version[3] = {0, 2, 0};  // major, minor, revision: 64-bit "seen" follows
  const uint64_t seen = 0;
  weights.write(reinterpret_cast<const char*>(version), sizeof(version));
  weights.write(reinterpret_cast<const char*>(&seen), sizeof(seen));
  const float biases[7] = {0, 0, 0, 0, -5, 10, -10};
  float kernel[7][3] = {};  // filters x input channels (1 x 1)
  kernel[4][0] = 20;        // R: blobFromImage keeps the image's RGB order
  kernel[4][1] = -10;
  kernel[4][2] = -10;
  weights.write(reinterpret_cast<const char*>(biases), sizeof(biases));
  weights.write(reinterpret_cast<const char*>(kernel), sizeof(kernel));
  std::ofstream(names_path) << "red thing\nnever\n";
}

// Writes tiny.cfg, tiny.weights and tiny.names into dir; the config names them
// relative to dir.
inline YoloConfig write_tiny_yolo(const std::string& dir) {
  write_model(dir + "/tiny.cfg", dir + "/tiny.weights", dir + "/tiny.names");
  YoloConfig c;
  c.model = "tiny.weights";  // relative to the directory given to the detector
  c.model_config = "tiny.cfg";
  c.classes = "tiny.names";
  c.input_size = 64;
  c.confidence = 0.5;
  c.nms = 0.4;
  return c;
}

}  // namespace ardop::vision::testing
