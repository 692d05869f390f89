// Frame -> object poses: header validation, grey conversion, detection (optionally in a tracking
// window around the last detection), planar pose, object offset, quality gate.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "unoperception/camera.hpp"
#include "unoperception/contract.hpp"
#include "unoperception/detector.hpp"
#include "unoperception/tags.hpp"

namespace unop {

struct FrameHeader {
  std::string camera;
  long long seq = 0;
  double stamp_s = 0;
  double publish_wall_s = 0;
  int width = 0, height = 0;
  std::string encoding;  // mono8 | rgb8
  int step = 0;
  int channels() const { return encoding == contract::image_header::kRgb8 ? 3 : 1; }
};

// Validate an ImageHeader attachment against the payload size. "" or the reason.
std::string parse_image_header(const std::string& attachment, size_t payload_size, const std::string& expected_camera,
                               FrameHeader& out);

struct GateParams {
  double max_jump_m = 0.030;            // between consecutive accepted poses ...
  double max_jump_rad = 20.0 * M_PI / 180.0;
  double reset_after_s = 0.5;           // ... closer than this in capture time
  int relock_frames = 3;                // consistent outliers in a row that become the new reference
};

// Jump gate per object. check() returns "" to accept (and updates the reference) or a reason.
class OutlierGate {
 public:
  explicit OutlierGate(GateParams p = {}) : p_(p) {}
  std::string check(const Planar& pose, double stamp_s);
  void reset() { has_ = has_cand_ = false; }

 private:
  bool close(const Planar& a, const Planar& b) const;
  GateParams p_;
  bool has_ = false;
  Planar last_;
  double last_stamp_ = 0;
  bool has_cand_ = false;
  Planar cand_;
  int cand_n_ = 0;
};

struct PipelineParams {
  DetectorParams detector;
  GateParams gate;
  double min_margin = 30.0;  // decision margin below this -> quality.ok = false
  bool roi = true;           // detect in a window around the last detection first
  int full_every = 0;        // with roi: also run a full-frame detection every N frames (0 = only on a miss)
};

struct PoseResult {
  Planar pose;        // object pose in the table frame
  Planar tag_pose;    // tag pose in the table frame
  int tag_id = -1;
  std::string object;
  bool valid = true;  // false: no finite pose could be computed (never published)
  bool ok = true;
  std::string reason;
  double decision_margin = 0;
};

struct FrameResult {
  std::vector<PoseResult> poses;
  std::string skip_reason;  // non-empty: no poses could be computed (no/bad camera info ...)
  double detect_ms = 0;     // detection only (grey conversion excluded)
  int detections = 0;
  int unknown_ids = 0;
  bool used_roi = false;
};

class Pipeline {
 public:
  Pipeline(const PipelineParams& p, TagConfig tags);

  // Thread-safe: may be called from another thread than process().
  void set_camera(const CameraModel& cam);
  void clear_camera(const std::string& reason);
  std::string camera_reason() const;  // "" when a valid camera model is set
  std::shared_ptr<const CameraModel> camera() const;

  // data: step*height bytes as described by h (validated by parse_image_header).
  FrameResult process(const FrameHeader& h, const uint8_t* data);
  // Detection + pose on a grey image (used by process() and the offline bench).
  FrameResult process_grey(const cv::Mat& grey, double stamp_s);

  const TagConfig& tags() const { return tags_; }
  const PipelineParams& params() const { return p_; }

 private:
  PipelineParams p_;
  TagConfig tags_;
  Detector detector_;
  mutable std::mutex cam_mu_;
  std::shared_ptr<const CameraModel> cam_;
  std::string cam_reason_ = "no camera info received yet";
  std::map<std::string, OutlierGate> gates_;
  cv::Mat grey_buf_;
  std::optional<cv::Rect> track_;
  long long frames_ = 0;
};

// Rolling percentiles of recent samples.
class Percentiles {
 public:
  explicit Percentiles(size_t window = 1000) : window_(window) {}
  void add(double v);
  double quantile(double q) const;  // 0 when empty
  size_t size() const { return v_.size(); }

 private:
  size_t window_;
  std::deque<double> v_;
};

}  // namespace unop
