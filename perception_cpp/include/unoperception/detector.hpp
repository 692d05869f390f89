// libapriltag wrapper: detects tags in a grey cv::Mat without copying it and returns corners in
// OpenCV's pixel convention (libapriltag's are +0.5 px off in x and y).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

struct apriltag_detector;
struct apriltag_family;

namespace unop {

struct DetectorParams {
  std::string family = "tag36h11";
  double decimate = 2.0;    // quad_decimate
  int threads = 1;
  double sharpening = 0.25; // decode_sharpening
  double sigma = 0.0;       // quad_sigma
  bool refine_edges = true;
  int max_hamming = 1;      // bits corrected (memory grows steeply with 2+)
};

struct Detection {
  int id = -1;
  int hamming = 0;
  double decision_margin = 0.0;
  cv::Point2d centre;                 // OpenCV convention
  std::array<cv::Point2d, 4> corners; // OpenCV convention, libapriltag order (see camera.hpp)
};

class Detector {
 public:
  explicit Detector(const DetectorParams& p);
  ~Detector();
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  // grey: CV_8UC1, any step (ROIs work). offset is added to the results (ROI origin).
  std::vector<Detection> detect(const cv::Mat& grey, cv::Point2d offset = {0, 0});
  const DetectorParams& params() const { return p_; }

 private:
  DetectorParams p_;
  apriltag_detector* td_ = nullptr;
  apriltag_family* tf_ = nullptr;
  void (*destroy_family_)(apriltag_family*) = nullptr;
};

// Families libapriltag can create here; false for an unknown name.
bool family_supported(const std::string& name);

}  // namespace unop
