#include "unoperception/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "unoperception/contract.hpp"
#include "unoperception/json.hpp"

namespace unop {

std::string parse_image_header(const std::string& att, size_t payload_size, const std::string& expected_camera,
                               FrameHeader& out) {
  namespace f = contract::image_header;
  if (att.empty()) return "missing attachment (ImageHeader)";
  if (att.size() > 64 * 1024) return "attachment too large";
  json::Json v;
  try {
    v = json::parse(att);
  } catch (const json::JsonError& e) {
    return std::string("attachment: ") + e.what();
  }
  if (!v.is_object()) return "attachment: not a JSON object";
  const json::Json* schema = json::find(v, f::kSchema);
  if (!schema || !schema->is_number() || schema->get<double>() != contract::kSchemaVersion)
    return "attachment: schema must be " + std::to_string(contract::kSchemaVersion);
  FrameHeader h;
  auto num = [&](std::string_view k, double& dst) -> bool {
    const json::Json* field = json::find(v, k);
    if (!field || !field->is_number()) return false;
    dst = field->get<double>();
    return true;
  };
  auto integer = [&](std::string_view k, long long lo, long long hi, long long& dst) -> bool {
    const json::Json* field = json::find(v, k);
    if (!field || !field->is_number_integer()) return false;
    double d = field->get<double>();
    if (d < lo || d > hi) return false;
    dst = static_cast<long long>(d);
    return true;
  };
  auto missing = [](std::string_view k, const char* what) { return "attachment: " + std::string(k) + what; };
  if (const json::Json* c = json::find(v, f::kCamera); c && c->is_string()) h.camera = c->get<std::string>();
  else return missing(f::kCamera, " missing");
  if (!expected_camera.empty() && h.camera != expected_camera) return "frame from camera '" + h.camera + "'";
  long long w = 0, ht = 0, step = 0;
  if (!integer(f::kSeq, -(1LL << 53), 1LL << 53, h.seq)) return missing(f::kSeq, " missing or not an integer");
  if (!num(f::kStampS, h.stamp_s)) return missing(f::kStampS, " missing");
  if (!num(f::kPublishWallS, h.publish_wall_s)) return missing(f::kPublishWallS, " missing");
  if (!integer(f::kWidth, 1, f::kMaxSide, w) || !integer(f::kHeight, 1, f::kMaxSide, ht))
    return "attachment: " + std::string(f::kWidth) + "/" + std::string(f::kHeight) + " invalid";
  if (!integer(f::kStep, 1, f::kMaxSide * 4LL, step)) return missing(f::kStep, " invalid");
  const json::Json* e = json::find(v, f::kEncoding);
  if (!e || !e->is_string()) return missing(f::kEncoding, " missing");
  h.encoding = e->get<std::string>();
  if (h.encoding != f::kMono8 && h.encoding != f::kRgb8) return "unsupported encoding '" + h.encoding + "'";
  h.width = static_cast<int>(w);
  h.height = static_cast<int>(ht);
  h.step = static_cast<int>(step);
  if (h.step < h.width * h.channels()) return "step smaller than width * channels";
  size_t expect = static_cast<size_t>(h.step) * static_cast<size_t>(h.height);
  if (payload_size == 0) return "empty payload";
  if (payload_size != expect)
    return "payload of " + std::to_string(payload_size) + " bytes, header says " + std::to_string(expect);
  out = std::move(h);
  return "";
}

bool OutlierGate::close(const Planar& a, const Planar& b) const {
  return std::hypot(a.x - b.x, a.y - b.y) <= p_.max_jump_m && std::abs(wrap_angle(a.theta - b.theta)) <= p_.max_jump_rad;
}

std::string OutlierGate::check(const Planar& p, double stamp) {
  bool fresh = !has_ || stamp - last_stamp_ > p_.reset_after_s || stamp < last_stamp_ - p_.reset_after_s;
  if (fresh || close(p, last_)) {
    has_ = true;
    last_ = p;
    last_stamp_ = stamp;
    has_cand_ = false;
    return "";
  }
  if (has_cand_ && close(p, cand_)) {
    ++cand_n_;
  } else {
    has_cand_ = true;
    cand_n_ = 1;
  }
  cand_ = p;
  if (cand_n_ >= p_.relock_frames) {  // the object really moved (e.g. a scene reset): follow it
    has_ = true;
    last_ = p;
    last_stamp_ = stamp;
    has_cand_ = false;
    return "";
  }
  char buf[160];
  std::snprintf(buf, sizeof buf, "jump of %.1f mm / %.1f deg since the last pose (limit %.0f mm / %.0f deg)",
                1000 * std::hypot(p.x - last_.x, p.y - last_.y), std::abs(wrap_angle(p.theta - last_.theta)) * 180 / M_PI,
                1000 * p_.max_jump_m, p_.max_jump_rad * 180 / M_PI);
  return buf;
}

Pipeline::Pipeline(const PipelineParams& p, TagConfig tags) : p_(p), tags_(std::move(tags)), detector_([&] {
  DetectorParams d = p.detector;
  d.family = tags_.family;
  return d;
}()) {
  for (const auto& t : tags_.tags) gates_.emplace(t.object, OutlierGate(p_.gate));
}

void Pipeline::set_camera(const CameraModel& cam) {
  std::string r = validate_camera(cam);
  std::lock_guard<std::mutex> lk(cam_mu_);
  if (r.empty()) {
    cam_ = std::make_shared<const CameraModel>(cam);
    cam_reason_.clear();
  } else {
    cam_.reset();
    cam_reason_ = r;
  }
}

void Pipeline::clear_camera(const std::string& reason) {
  std::lock_guard<std::mutex> lk(cam_mu_);
  cam_.reset();
  cam_reason_ = reason;
}

std::string Pipeline::camera_reason() const {
  std::lock_guard<std::mutex> lk(cam_mu_);
  return cam_reason_;
}

std::shared_ptr<const CameraModel> Pipeline::camera() const {
  std::lock_guard<std::mutex> lk(cam_mu_);
  return cam_;
}

FrameResult Pipeline::process(const FrameHeader& h, const uint8_t* data) {
  cv::Mat grey;
  if (h.encoding == contract::image_header::kMono8) {
    grey = cv::Mat(h.height, h.width, CV_8UC1, const_cast<uint8_t*>(data), static_cast<size_t>(h.step));
  } else {
    cv::Mat rgb(h.height, h.width, CV_8UC3, const_cast<uint8_t*>(data), static_cast<size_t>(h.step));
    cv::cvtColor(rgb, grey_buf_, cv::COLOR_RGB2GRAY);
    grey = grey_buf_;
  }
  return process_grey(grey, h.stamp_s);
}

FrameResult Pipeline::process_grey(const cv::Mat& grey, double stamp_s) {
  FrameResult r;
  std::shared_ptr<const CameraModel> cam = camera();
  if (!cam) {
    r.skip_reason = "no valid camera info: " + camera_reason();
    return r;
  }
  if (cam->width != grey.cols || cam->height != grey.rows) {
    r.skip_reason = "camera info is " + std::to_string(cam->width) + "x" + std::to_string(cam->height) +
                    " but frames are " + std::to_string(grey.cols) + "x" + std::to_string(grey.rows);
    return r;
  }
  ++frames_;
  auto t0 = std::chrono::steady_clock::now();
  std::vector<Detection> dets;
  auto wanted = [&](const std::vector<Detection>& ds) {
    for (const auto& d : ds)
      if (tags_.find(d.id)) return true;
    return false;
  };
  bool full_due = p_.full_every > 0 && frames_ % p_.full_every == 0;
  if (p_.roi && track_ && !full_due) {
    dets = detector_.detect(grey(*track_), cv::Point2d(track_->x, track_->y));
    r.used_roi = true;
    if (!wanted(dets)) {
      dets = detector_.detect(grey);
      r.used_roi = false;
    }
  } else {
    dets = detector_.detect(grey);
  }
  r.detect_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  r.detections = static_cast<int>(dets.size());

  // best detection (highest margin) per object
  std::map<std::string, std::pair<const Detection*, const TagSpec*>> best;
  double bx0 = 1e18, by0 = 1e18, bx1 = -1e18, by1 = -1e18;
  bool have_box = false;
  for (const auto& d : dets) {
    const TagSpec* spec = tags_.find(d.id);
    if (!spec) {
      ++r.unknown_ids;
      continue;
    }
    for (const auto& c : d.corners) {
      bx0 = std::min(bx0, c.x), by0 = std::min(by0, c.y), bx1 = std::max(bx1, c.x), by1 = std::max(by1, c.y);
      have_box = true;
    }
    auto it = best.find(spec->object);
    if (it == best.end() || d.decision_margin > it->second.first->decision_margin) best[spec->object] = {&d, spec};
  }
  if (p_.roi) {
    if (have_box) {
      // window: the tags' bounding box grown by 3/4 of its size (at least 40 px) on every side
      double m = std::max(40.0, 0.75 * std::max(bx1 - bx0, by1 - by0));
      int x0 = static_cast<int>(std::floor(bx0 - m)), y0 = static_cast<int>(std::floor(by0 - m));
      int x1 = static_cast<int>(std::ceil(bx1 + m)), y1 = static_cast<int>(std::ceil(by1 + m));
      cv::Rect roi(x0, y0, x1 - x0, y1 - y0);
      roi &= cv::Rect(0, 0, grey.cols, grey.rows);
      if (roi.area() > 0 && roi.area() < 0.6 * grey.cols * grey.rows) track_ = roi;
      else track_.reset();
    } else {
      track_.reset();
    }
  }

  for (const auto& [object, pr] : best) {
    const Detection& d = *pr.first;
    const TagSpec& spec = *pr.second;
    PoseResult pose;
    pose.tag_id = d.id;
    pose.object = object;
    pose.decision_margin = d.decision_margin;
    Planar tag;
    std::string why = planar_tag_pose(*cam, d.corners, cam->table_height_m + spec.height_m, tag);
    if (!why.empty()) {
      pose.valid = pose.ok = false;
      pose.reason = why;
      r.poses.push_back(pose);
      continue;
    }
    pose.tag_pose = tag;
    pose.pose = compose(tag, inverse(spec.object_from_tag()));
    if (d.decision_margin < p_.min_margin) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "decision margin %.1f below %.1f", d.decision_margin, p_.min_margin);
      pose.ok = false;
      pose.reason = buf;
    } else {
      pose.reason = gates_[object].check(pose.pose, stamp_s);
      pose.ok = pose.reason.empty();
    }
    r.poses.push_back(pose);
  }
  return r;
}

void Percentiles::add(double v) {
  v_.push_back(v);
  while (v_.size() > window_) v_.pop_front();
}

double Percentiles::quantile(double q) const {
  if (v_.empty()) return 0.0;
  std::vector<double> s(v_.begin(), v_.end());
  size_t k = static_cast<size_t>(std::clamp(q, 0.0, 1.0) * (s.size() - 1) + 0.5);
  std::nth_element(s.begin(), s.begin() + k, s.end());
  return s[k];
}

}  // namespace unop
