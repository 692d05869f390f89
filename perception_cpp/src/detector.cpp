#include "unoperception/detector.hpp"

#include <stdexcept>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>
}

namespace unop {

namespace {
struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};
const FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
};
const FamilyEntry* lookup(const std::string& n) {
  for (const auto& f : kFamilies)
    if (n == f.name) return &f;
  return nullptr;
}
}  // namespace

bool family_supported(const std::string& name) { return lookup(name) != nullptr; }

Detector::Detector(const DetectorParams& p) : p_(p) {
  const FamilyEntry* f = lookup(p.family);
  if (!f) throw std::invalid_argument("unsupported tag family " + p.family);
  tf_ = f->create();
  destroy_family_ = f->destroy;
  td_ = apriltag_detector_create();
  apriltag_detector_add_family_bits(td_, tf_, p.max_hamming);
  td_->quad_decimate = static_cast<float>(p.decimate);
  td_->quad_sigma = static_cast<float>(p.sigma);
  td_->nthreads = p.threads;
  td_->refine_edges = p.refine_edges;
  td_->decode_sharpening = p.sharpening;
  td_->debug = false;
}

Detector::~Detector() {
  if (td_) apriltag_detector_destroy(td_);
  if (tf_) destroy_family_(tf_);
}

std::vector<Detection> Detector::detect(const cv::Mat& grey, cv::Point2d offset) {
  std::vector<Detection> out;
  if (grey.empty() || grey.type() != CV_8UC1) return out;
  image_u8_t im{grey.cols, grey.rows, static_cast<int32_t>(grey.step[0]), grey.data};
  zarray_t* dets = apriltag_detector_detect(td_, &im);
  // libapriltag's pixel centres sit at +0.5 (pixel i covers [i, i+1)); OpenCV's at integers.
  const double sx = offset.x - 0.5, sy = offset.y - 0.5;
  for (int i = 0; i < zarray_size(dets); ++i) {
    apriltag_detection_t* d = nullptr;
    zarray_get(dets, i, &d);
    Detection r;
    r.id = d->id;
    r.hamming = d->hamming;
    r.decision_margin = d->decision_margin;
    r.centre = {d->c[0] + sx, d->c[1] + sy};
    for (int k = 0; k < 4; ++k) r.corners[k] = {d->p[k][0] + sx, d->p[k][1] + sy};
    out.push_back(r);
  }
  apriltag_detections_destroy(dets);
  return out;
}

}  // namespace unop
