// uno-perception: AprilTag -> planar object pose sidecar of UNO Push (see docs/perception.md).
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "unoperception/camera.hpp"
#include "unoperception/contract.hpp"
#include "unoperception/json.hpp"
#include "unoperception/pipeline.hpp"
#include "unoperception/synthetic.hpp"
#include "unoperception/tags.hpp"
#include "zenoh_transport.hpp"

#ifndef UNOP_SITE_PACKAGES
#define UNOP_SITE_PACKAGES ""
#endif
#ifndef UNOP_VERSION
#define UNOP_VERSION "0.1.0"
#endif

using namespace unop;
using Clock = std::chrono::steady_clock;

namespace {

double wall_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Options {
  TransportOptions transport;
  std::string tags = "deploy/tags.json";
  PipelineParams pipe;
  int bench = 0;
  bool check_config = false;
};

void usage(FILE* f) {
  std::fprintf(f,
               "usage: uno-perception [-e/--connect tcp/127.0.0.1:7447]... [-l/--listen EP]... [-m/--mode client]\n"
               "                      [-c/--zenoh-config FILE.json5] [--cfg KEY:VALUE]...\n"
               "                      [--prefix uno/panda] [--camera top]\n"
               "                      [--tags deploy/tags.json] [--decimate 2.0] [--threads 1] [--sharpening 0.25]\n"
               "                      [--min-margin 30] [--max-jump-mm 30] [--max-jump-deg 20] [--no-roi]\n"
               "                      [--full-every 0] [--pythonpath DIRS] [--bench N] [--check-config]\n"
               "\n"
               "Zenoh: command line > environment > config file > default, as the unopush commands:\n"
               "  UNOPUSH_CONNECT, UNOPUSH_PREFIX, ZENOH_CONFIG, and the router credentials\n"
               "  UNOPUSH_ZENOH_USER / UNOPUSH_ZENOH_PASSWORD (else those of the config file, if any).\n"
               "--check-config: parse the options, load the tag map, build the Zenoh config, print a summary, exit.\n");
}

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

// the environment's Zenoh settings (the systemd units' EnvironmentFile); the command line goes over them
void read_environment(TransportOptions& t) {
  t.connect = env_or("UNOPUSH_CONNECT", t.connect);
  t.prefix = env_or("UNOPUSH_PREFIX", t.prefix);
  t.config_file = env_or("ZENOH_CONFIG", t.config_file);
  t.user = env_or("UNOPUSH_ZENOH_USER", "");
  t.password = t.user.empty() ? "" : env_or("UNOPUSH_ZENOH_PASSWORD", "");
}

bool parse_args(int argc, char** argv, Options& o) {
  const char* env = std::getenv("UNOPUSH_PYTHONPATH");
  o.transport.pythonpath = env && *env ? env : UNOP_SITE_PACKAGES;
  o.pipe.detector.threads = 1;
  read_environment(o.transport);
  bool connect_given = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i], v;
    bool has_eq = false;
    if (auto eq = a.find('='); a.rfind("--", 0) == 0 && eq != std::string::npos) {
      v = a.substr(eq + 1);
      a = a.substr(0, eq);
      has_eq = true;
    }
    auto val = [&]() -> std::string {
      if (has_eq) return v;
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    auto num = [&]() {
      std::string s = val();
      char* end = nullptr;
      double d = std::strtod(s.c_str(), &end);
      if (end == s.c_str() || *end) throw std::invalid_argument(a + ": not a number: " + s);
      return d;
    };
    if (a == "--help" || a == "-h") {
      usage(stdout);
      std::exit(0);
    } else if (a == "--connect" || a == "-e") {  // repeatable, as zenoh's tools; the command line replaces
      if (!connect_given) o.transport.connect.clear();  // UNOPUSH_CONNECT
      connect_given = true;
      o.transport.connect += (o.transport.connect.empty() ? "" : ",") + val();
    } else if (a == "--listen" || a == "-l") {
      o.transport.listen += (o.transport.listen.empty() ? "" : ",") + val();
    } else if (a == "--mode" || a == "-m") {
      o.transport.mode = val();
      if (o.transport.mode != "peer" && o.transport.mode != "client" && o.transport.mode != "router")
        throw std::invalid_argument("--mode: one of peer, client, router, not " + o.transport.mode);
    } else if (a == "--cfg") {
      o.transport.cfg.push_back(val());
    }
    else if (a == "--zenoh-config" || a == "-c" || a == "--config") o.transport.config_file = val();
    else if (a == "--check-config") o.check_config = true;
    else if (a == "--prefix") o.transport.prefix = val();
    else if (a == "--camera") o.transport.camera = val();
    else if (a == "--tags") o.tags = val();
    else if (a == "--pythonpath") o.transport.pythonpath = val();
    else if (a == "--decimate") o.pipe.detector.decimate = num();
    else if (a == "--threads") o.pipe.detector.threads = static_cast<int>(num());
    else if (a == "--sharpening") o.pipe.detector.sharpening = num();
    else if (a == "--min-margin") o.pipe.min_margin = num();
    else if (a == "--max-jump-mm") o.pipe.gate.max_jump_m = num() / 1000.0;
    else if (a == "--max-jump-deg") o.pipe.gate.max_jump_rad = num() * M_PI / 180.0;
    else if (a == "--no-roi") o.pipe.roi = false;
    else if (a == "--full-every") o.pipe.full_every = static_cast<int>(num());
    else if (a == "--bench") o.bench = static_cast<int>(num());
    else throw std::invalid_argument("unknown argument " + a);
  }
  const auto& d = o.pipe.detector;
  if (!(d.decimate >= 1.0 && d.decimate <= 8.0)) throw std::invalid_argument("--decimate must be in [1, 8]");
  if (d.threads < 1 || d.threads > 16) throw std::invalid_argument("--threads must be in [1, 16]");
  if (!(d.sharpening >= 0 && d.sharpening <= 2)) throw std::invalid_argument("--sharpening must be in [0, 2]");
  if (!(o.pipe.min_margin >= 0)) throw std::invalid_argument("--min-margin must be >= 0");
  if (!(o.pipe.gate.max_jump_m > 0) || !(o.pipe.gate.max_jump_rad > 0)) throw std::invalid_argument("jump limits must be > 0");
  if (o.bench < 0) throw std::invalid_argument("--bench must be >= 0");
  return true;
}

// ---------------------------------------------------------------------------------------------
// offline bench: detection alone on synthetic 640x480 frames of a tag moving on a circle

int run_bench(const Options& o, const TagConfig& tags) {
  const TagSpec& spec = tags.tags.front();
  CameraModel cam = top_camera(640, 480, 600, 0.7, 0.05, -0.03);
  const int kFrames = 60;
  std::vector<cv::Mat> frames;
  std::vector<Planar> truth;
  for (int k = 0; k < kFrames; ++k) {
    double a = 2 * M_PI * k / kFrames;
    Planar obj{0.08 * std::cos(a), 0.06 * std::sin(a), wrap_angle(a + 0.3)};
    Planar tag = compose(obj, spec.object_from_tag());
    RenderOptions ro;
    ro.family = tags.family;
    ro.noise_sigma = 1.5;
    ro.seed = k + 1;
    frames.push_back(render_scene(cam, {SceneTag{spec.id, spec.size_m, tag.x, tag.y, spec.height_m, tag.theta}}, ro));
    truth.push_back(obj);
  }
  int roi_frames = 0;
  auto run = [&](PipelineParams pp, double& p50, double& p99, double& err_mm, double& err_deg, int& missed) {
    pp.gate.max_jump_m = 1;  // a fixed bench sequence: no gate
    Pipeline pipe(pp, tags);
    pipe.set_camera(cam);
    Percentiles t(static_cast<size_t>(o.bench) + 1), e(static_cast<size_t>(o.bench) + 1), y(static_cast<size_t>(o.bench) + 1);
    missed = 0;
    for (int i = 0; i < o.bench; ++i) {
      FrameResult r = pipe.process_grey(frames[i % kFrames], 0.05 * i);
      t.add(r.detect_ms);
      roi_frames += r.used_roi;
      if (r.poses.empty() || !r.poses[0].valid) {
        ++missed;
        continue;
      }
      const Planar& p = r.poses[0].pose;
      const Planar& g = truth[i % kFrames];
      e.add(1000 * std::hypot(p.x - g.x, p.y - g.y));
      y.add(std::abs(wrap_angle(p.theta - g.theta)) * 180 / M_PI);
    }
    p50 = t.quantile(0.5);
    p99 = t.quantile(0.99);
    err_mm = e.quantile(0.5);
    err_deg = y.quantile(0.5);
  };
  double p50, p99, em, ed, f50, f99, fem, fed;
  int missed, fmissed;
  run(o.pipe, p50, p99, em, ed, missed);
  PipelineParams full = o.pipe;
  full.roi = false;
  run(full, f50, f99, fem, fed, fmissed);
  json::Json out;
  out["bench"] = "perception_detect";
  out["frames"] = o.bench;
  out["width"] = 640;
  out["height"] = 480;
  out["decimate"] = o.pipe.detector.decimate;
  out["threads"] = o.pipe.detector.threads;
  out["roi"] = o.pipe.roi;
  out["roi_frames"] = roi_frames;
  out["detect_ms_p50"] = p50;
  out["detect_ms_p99"] = p99;
  out["full_frame_detect_ms_p50"] = f50;
  out["full_frame_detect_ms_p99"] = f99;
  out["position_error_mm_p50"] = em;
  out["yaw_error_deg_p50"] = ed;
  out["missed"] = missed + fmissed;
  std::printf("%s\n", json::dump(std::move(out)).c_str());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// the sidecar

struct Frame {
  FrameHeader h;
  std::vector<uint8_t> data;
};

struct App {
  Options opt;
  Pipeline pipe;
  Clock::time_point t_start = Clock::now();

  // latest-frame slot (Zenoh thread -> worker)
  std::mutex slot_mu;
  std::condition_variable slot_cv;
  Frame pending;
  bool has_pending = false;
  bool stopping = false;

  std::atomic<long long> frames_in{0}, bad_frames{0}, dropped{0}, processed{0}, poses_out{0}, rejected{0},
      no_detection{0}, unknown_tags{0}, skipped{0}, info_received{0}, info_rejected{0};
  std::atomic<double> last_frame_wall{0.0};

  std::mutex stat_mu;  // guards the fields below
  Percentiles detect_ms{1000}, process_ms{1000}, frame_to_pose_ms{1000};
  std::string last_bad_frame, last_skip, last_info_error, last_reject;
  std::string last_info_text;

  App(const Options& o, TagConfig tags) : opt(o), pipe(o.pipe, std::move(tags)) {}

  // Zenoh thread, GIL held: validate the header (so every bad frame is counted), copy, hand over.
  void on_frame(const uint8_t* data, size_t n, const std::optional<std::string>& att) {
    ++frames_in;
    FrameHeader h;
    std::string why = att ? parse_image_header(*att, n, opt.transport.camera, h) : "missing attachment (ImageHeader)";
    if (!why.empty()) {
      ++bad_frames;
      std::lock_guard<std::mutex> lk(stat_mu);
      last_bad_frame = why;
      return;
    }
    last_frame_wall = wall_now();
    {
      std::lock_guard<std::mutex> lk(slot_mu);
      if (has_pending) ++dropped;
      pending.h = std::move(h);
      pending.data.assign(data, data + n);  // one memcpy into a reused buffer
      has_pending = true;
    }
    slot_cv.notify_one();
  }

  void on_info(const std::string& text) {
    ++info_received;
    {
      std::lock_guard<std::mutex> lk(stat_mu);
      if (text == last_info_text) return;  // the 1 Hz repeat of the same message
      last_info_text = text;
    }
    CameraModel cam;
    std::string why = parse_camera_info(text, opt.transport.camera, cam);
    if (why.empty()) {
      pipe.set_camera(cam);
    } else {
      ++info_rejected;
      pipe.clear_camera(why);
    }
    std::lock_guard<std::mutex> lk(stat_mu);
    last_info_error = why;
  }

  bool take(Frame& f) {
    std::unique_lock<std::mutex> lk(slot_mu);
    slot_cv.wait(lk, [&] { return has_pending || stopping; });
    if (stopping) return false;
    std::swap(f, pending);  // the worker's old buffer becomes the next pending buffer
    has_pending = false;
    return true;
  }

  void stop() {
    {
      std::lock_guard<std::mutex> lk(slot_mu);
      stopping = true;
    }
    slot_cv.notify_all();
  }

  std::string pose_json(const FrameHeader& h, const PoseResult& p) {
    namespace f = contract::object_pose;
    namespace q = contract::pose_quality;
    json::Json quality;
    quality[q::kOk] = p.ok;
    quality[q::kReason] = p.reason;
    quality[q::kDecisionMargin] = p.decision_margin;
    json::Json m;
    m[f::kSchema] = contract::kSchemaVersion;
    m[f::kSeq] = h.seq;
    m[f::kStampS] = h.stamp_s;
    m[f::kPublishWallS] = wall_now();
    m[f::kX] = p.pose.x;
    m[f::kY] = p.pose.y;
    m[f::kTheta] = p.pose.theta;
    m[f::kTagId] = p.tag_id;
    m[f::kObject] = p.object;
    m[f::kSource] = f::kSourcePerception;
    m[f::kQuality] = std::move(quality);
    return json::dump(std::move(m));
  }

  void worker(ZenohTransport* tx) {
    Frame f;
    while (take(f)) {
      auto t0 = Clock::now();
      FrameResult r;
      try {
        r = pipe.process(f.h, f.data.data());
      } catch (const std::exception& e) {
        ++bad_frames;
        std::lock_guard<std::mutex> lk(stat_mu);
        last_bad_frame = std::string("processing failed: ") + e.what();
        continue;
      }
      ++processed;
      for (const PoseResult& p : r.poses) {
        if (!p.valid) {
          ++rejected;
          std::lock_guard<std::mutex> lk(stat_mu);
          last_reject = p.reason;
          continue;
        }
        tx->publish_pose(pose_json(f.h, p));
        if (p.ok) {
          ++poses_out;
        } else {
          ++rejected;
          std::lock_guard<std::mutex> lk(stat_mu);
          last_reject = p.reason;
        }
      }
      double done_wall = wall_now();
      double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      if (!r.skip_reason.empty()) ++skipped;
      else if (r.detections == 0) ++no_detection;
      unknown_tags += r.unknown_ids;
      std::lock_guard<std::mutex> lk(stat_mu);
      last_skip = r.skip_reason;
      if (r.skip_reason.empty()) {
        detect_ms.add(r.detect_ms);
        process_ms.add(ms);
        if (!r.poses.empty()) frame_to_pose_ms.add(1000.0 * (done_wall - f.h.publish_wall_s));
      }
    }
  }

  // The keys inside counters, timing and detail are this sidecar's own (docs/perception.md).
  json::Json counters_json() const {
    json::Json c;
    c["frames_in"] = frames_in.load();
    c["poses_out"] = poses_out.load();
    c["rejected"] = rejected.load();
    c["bad_frames"] = bad_frames.load();
    c["frames_processed"] = processed.load();
    c["frames_dropped"] = dropped.load();
    c["no_detection"] = no_detection.load();
    c["unknown_tags"] = unknown_tags.load();
    c["skipped_no_camera_info"] = skipped.load();
    c["camera_info_received"] = info_received.load();
    c["camera_info_rejected"] = info_rejected.load();
    return c;
  }

  json::Json timing_json() const {  // stat_mu held
    json::Json t;
    t["detect_ms_p50"] = detect_ms.quantile(0.5);
    t["detect_ms_p99"] = detect_ms.quantile(0.99);
    t["process_ms_p50"] = process_ms.quantile(0.5);
    t["process_ms_p99"] = process_ms.quantile(0.99);
    t["frame_to_pose_ms_p50"] = frame_to_pose_ms.quantile(0.5);
    t["frame_to_pose_ms_p99"] = frame_to_pose_ms.quantile(0.99);
    return t;
  }

  json::Json detail_json(const std::string& reason, const std::string& cam_reason) const {  // stat_mu held
    const auto& d = opt.pipe.detector;
    json::Json ids = json::Json::array();
    for (const TagSpec& t : pipe.tags().tags) ids.push_back(t.id);
    json::Json detail;
    detail["reason"] = reason;
    detail["camera"] = opt.transport.camera;
    detail["camera_info"] = cam_reason.empty() ? "ok" : cam_reason;
    detail["last_bad_frame"] = last_bad_frame;
    detail["last_rejected"] = last_reject;
    detail["connect"] = opt.transport.describe();
    detail["family"] = pipe.tags().family;
    detail["tag_ids"] = std::move(ids);
    detail["decimate"] = d.decimate;
    detail["threads"] = d.threads;
    detail["sharpening"] = d.sharpening;
    detail["min_margin"] = opt.pipe.min_margin;
    detail["max_jump_mm"] = 1000 * opt.pipe.gate.max_jump_m;
    detail["max_jump_deg"] = opt.pipe.gate.max_jump_rad * 180 / M_PI;
    detail["roi"] = opt.pipe.roi;
    return detail;
  }

  std::string status_json() {
    namespace f = contract::component_status;
    const std::string& prefix = opt.transport.prefix;
    const std::string& camera = opt.transport.camera;
    std::string cam_reason = pipe.camera_reason();
    double uptime = std::chrono::duration<double>(Clock::now() - t_start).count();
    double last = last_frame_wall.load();
    std::lock_guard<std::mutex> lk(stat_mu);
    std::string state, reason;
    if (!cam_reason.empty()) {
      state = "waiting_camera_info";
      reason = "no valid camera info on " + contract::key_expr(prefix, contract::kCameraInfo, camera) + ": " +
               cam_reason;
    } else if (last == 0.0 || wall_now() - last > 2.0) {
      state = "waiting_frames";
      reason = "no valid frame on " + contract::key_expr(prefix, contract::kCameraImage, camera) + " for 2 s";
    } else if (!last_skip.empty()) {
      state = "camera_info_mismatch";
      reason = last_skip;
    } else {
      state = "running";
    }
    json::Json m;
    m[f::kSchema] = contract::kSchemaVersion;
    m[f::kComponent] = contract::kComponent;
    m[f::kState] = state;
    m[f::kVersion] = UNOP_VERSION;
    m[f::kPid] = getpid();
    m[f::kUptimeS] = uptime;
    m[f::kCounters] = counters_json();
    m[f::kTiming] = timing_json();
    m[f::kDetail] = detail_json(reason, cam_reason);
    return json::dump(std::move(m));
  }
};

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  try {
    parse_args(argc, argv, opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "uno-perception: %s\n", e.what());
    usage(stderr);
    return 2;
  }
  TagConfig tags;
  if (std::string r = load_tag_config(opt.tags, tags); !r.empty()) {
    std::fprintf(stderr, "uno-perception: %s\n", r.c_str());
    return 2;
  }
  if (!family_supported(tags.family)) {
    std::fprintf(stderr, "uno-perception: unsupported tag family %s\n", tags.family.c_str());
    return 2;
  }
  if (opt.bench > 0) return run_bench(opt, tags);
  if (opt.check_config) {
    try {
      std::printf("uno-perception: configuration ok: %zu tags, prefix %s, camera %s, %s\n", tags.tags.size(),
                  opt.transport.prefix.c_str(), opt.transport.camera.c_str(),
                  ZenohTransport::check(opt.transport).c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "uno-perception: %s\n", e.what());
      return 2;
    }
    return 0;
  }

  // SIGINT/SIGTERM are blocked in every thread (Zenoh's included, they inherit the mask) and taken
  // synchronously by the main loop with sigtimedwait, which doubles as the 1 Hz heartbeat timer.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  App app(opt, tags);
  std::unique_ptr<ZenohTransport> tx;
  try {
    tx = std::make_unique<ZenohTransport>(
        opt.transport, TransportHandlers{
                           [&](const uint8_t* d, size_t n, const std::optional<std::string>& a) { app.on_frame(d, n, a); },
                           [&](const std::string& s) { app.on_info(s); },
                           [&]() { return app.status_json(); },
                       });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "uno-perception: %s\n", e.what());
    return 1;
  }
  std::thread worker([&] { app.worker(tx.get()); });
  tx->query_info();
  std::string pose_key = contract::key_expr(opt.transport.prefix, contract::kObjectPose, opt.transport.camera);
  std::printf("READY perception %s\n", pose_key.c_str());
  std::fflush(stdout);

  auto next = Clock::now();
  int sig = 0;
  for (;;) {
    auto now = Clock::now();
    if (now >= next) {
      if (!app.pipe.camera()) tx->query_info();
      tx->publish_status(app.status_json());
      next = now + std::chrono::seconds(1);
    }
    auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(next - Clock::now()).count();
    if (left < 0) left = 0;
    timespec ts{static_cast<time_t>(left / 1000000000), static_cast<long>(left % 1000000000)};
    sig = sigtimedwait(&sigs, nullptr, &ts);
    if (sig == SIGINT || sig == SIGTERM) break;
  }
  std::printf("uno-perception: signal %d, stopping\n", sig);
  std::fflush(stdout);
  app.stop();
  worker.join();
  tx->close();
  tx.reset();
  return 0;
}
