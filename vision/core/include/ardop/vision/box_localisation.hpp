// 3D localisation of image boxes, the path a learned detector's boxes take
// into the same Detection list the colour detectors fill (detectors.hpp).
// As the paper does with YOLOv3's boxes (eq. 18): the depth pixels of the
// box's central part (half its width and height, so the background at a round
// object's corners stays out) are taken, those farther than
// max_depth_rejection from their median are background, and the rest are
// deprojected: the position is the centroid of the visible surface, as for
// the colour blobs and tokens. The covariance is the colour detectors' depth
// noise model (surface_covariance, shared with Detector). Pure.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ardop/vision/camera.hpp"
#include "ardop/vision/depth_frame.hpp"
#include "ardop/vision/detectors.hpp"
#include "ardop/vision/vision_config.hpp"

namespace ardop::vision {

// One box of a detector that sees only the colour image.
struct ImageBox {
  std::string class_name;  // as reported, e.g. "yolo:sports ball"
  int class_id = -1;       // index in the detector's class list
  float confidence = 0;    // 0..1
  cv::Rect box;            // px in the colour image
};

// Covariance (m^2, base frame) of a position averaged over `divisor` depth
// pixels at mean depth mean_depth_m: Kinect axial noise k z^2 and a lateral
// pixel sigma in the optical frame, rotated into the base frame, floored by
// the 1 mm depth quantisation.
Eigen::Matrix3d surface_covariance(double mean_depth_m, double divisor,
                                   const DepthNoiseConfig& noise, const Intrinsics& camera,
                                   const Eigen::Isometry3d& base_from_optical);

// Fewer valid depth pixels than this in a box's central part: not localised.
constexpr size_t kMinBoxDepthPixels = 5;

// One Detection per box that has depth (class, confidence and box copied,
// cell -1, size 0 = unknown); boxes without enough depth are left out and
// counted in *unlocalised (may be null). Boxes are clipped to the image.
std::vector<Detection> localise_boxes(const std::vector<ImageBox>& boxes, const DepthView& depth,
                                      const Intrinsics& camera,
                                      const Eigen::Isometry3d& base_from_optical,
                                      const DetectionConfig& config, const DepthNoiseConfig& noise,
                                      size_t* unlocalised);

}  // namespace ardop::vision
