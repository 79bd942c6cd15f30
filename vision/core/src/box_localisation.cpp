// Image boxes to base-frame detections (see box_localisation.hpp).
#include "ardop/vision/box_localisation.hpp"

#include <algorithm>
#include <cmath>

namespace ardop::vision {

Eigen::Matrix3d surface_covariance(double mean_depth_m, double divisor,
                                   const DepthNoiseConfig& noise, const Intrinsics& camera,
                                   const Eigen::Isometry3d& base_from_optical) {
  const double z = mean_depth_m;
  const double sz = noise.sigma_z_per_m2 * z * z;
  const double sx = z * noise.sigma_pixel / camera.fx, sy = z * noise.sigma_pixel / camera.fy;
  const Eigen::Matrix3d optical = Eigen::Vector3d(sx * sx, sy * sy, sz * sz).asDiagonal();
  const Eigen::Matrix3d R = base_from_optical.linear();
  // Quantisation (1 mm) bounds the variance from below.
  const double floor_m2 = 1e-6 / 12.0;
  return R * optical * R.transpose() / std::max(divisor, 1.0) +
         floor_m2 * Eigen::Matrix3d::Identity();
}

std::vector<Detection> localise_boxes(const std::vector<ImageBox>& boxes, const DepthView& depth,
                                      const Intrinsics& camera,
                                      const Eigen::Isometry3d& base_from_optical,
                                      const DetectionConfig& config, const DepthNoiseConfig& noise,
                                      size_t* unlocalised) {
  std::vector<Detection> out;
  size_t missed = 0;
  const cv::Rect image(0, 0, depth.width, depth.height);
  std::vector<double> depths, sorted;
  std::vector<cv::Point> pixels;
  for (const ImageBox& b : boxes) {
    const cv::Rect box = b.box & image;
    // The central half of the box in each direction.
    const cv::Rect centre = cv::Rect(box.x + box.width / 4, box.y + box.height / 4,
                                     std::max(1, box.width / 2), std::max(1, box.height / 2)) &
                            image;
    depths.clear();
    pixels.clear();
    for (int v = centre.y; v < centre.y + centre.height; ++v) {
      for (int u = centre.x; u < centre.x + centre.width; ++u) {
        const double z = depth.depth_m(u, v);
        if (!(z >= camera.depth_min_m && z <= camera.depth_max_m)) continue;
        depths.push_back(z);
        pixels.emplace_back(u, v);
      }
    }
    if (box.area() == 0 || depths.size() < kMinBoxDepthPixels) {
      ++missed;
      continue;
    }
    sorted = depths;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double depth_sum = 0;
    size_t kept = 0;
    for (size_t i = 0; i < depths.size(); ++i) {
      if (std::fabs(depths[i] - median) > config.max_depth_rejection_m) continue;
      sum += deproject_base(camera, base_from_optical, pixels[i].x, pixels[i].y, depths[i]);
      depth_sum += depths[i];
      ++kept;
    }
    if (kept < kMinBoxDepthPixels) {
      ++missed;
      continue;
    }
    Detection d;
    d.class_name = b.class_name;
    d.confidence = b.confidence;
    d.box = box;
    d.position = sum / static_cast<double>(kept);
    d.covariance = surface_covariance(depth_sum / kept, static_cast<double>(kept), noise, camera,
                                      base_from_optical);
    out.push_back(d);
  }
  if (unlocalised != nullptr) *unlocalised = missed;
  return out;
}

}  // namespace ardop::vision
