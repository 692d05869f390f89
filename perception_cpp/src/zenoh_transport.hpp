// The only code of uno-perception that knows about Python: Zenoh through the eclipse-zenoh Python
// package in an embedded CPython interpreter (pybind11). Replace this one class (same interface) with
// zenoh-c / zenoh-cpp when those are packaged.
//
// Threading: the constructor starts the interpreter on the calling (main) thread, opens the session,
// declares everything and then releases the GIL for the object's lifetime. Callbacks run on Zenoh's
// threads holding the GIL and must return quickly (copy and hand over). publish_*() and query_info()
// take the GIL briefly from any thread. close() (or the destructor) must run on the constructing thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace unop {

inline constexpr const char* kDefaultEndpoint = "tcp/127.0.0.1:7447";

// The Zenoh settings are built as the Python processes build theirs (unopush.transport.session):
// without a config file, a client of `connect` (default kDefaultEndpoint) with multicast scouting off
// and a short link lease; a config file replaces those defaults, and `connect` and the credentials
// go on top of it.
struct TransportOptions {
  std::string connect;      // endpoints, ','-separated; empty: the config file's, else kDefaultEndpoint
  std::string listen;       // endpoints to listen on, ','-separated (-l/--listen); empty: none
  std::string mode;         // -m/--mode peer|client|router; empty: client (or the config file's)
  std::vector<std::string> cfg;  // zenohd-style KEY:VALUE inserts (--cfg), JSON5 values, applied last
  std::string config_file;  // a Zenoh JSON5 config file (-c/--zenoh-config, ZENOH_CONFIG)
  std::string user;         // router credentials (UNOPUSH_ZENOH_USER / UNOPUSH_ZENOH_PASSWORD); empty: the
  std::string password;     // config file's, if any
  std::string prefix = "uno/panda";
  std::string camera = "top";
  std::string pythonpath;  // extra site dirs, ':'-separated (default: the venv's site-packages, compiled in)
  int link_lease_ms = 3000;  // as unopush.transport.session.LINK_LEASE_MS

  // the endpoints in a few words, for messages and the status detail
  std::string describe() const {
    if (!connect.empty()) return connect;
    return config_file.empty() ? kDefaultEndpoint : "the endpoints of " + config_file;
  }
};

struct TransportHandlers {
  // a sample on contract::kCameraImage: raw payload bytes (valid during the call) and the
  // attachment text (nullopt when absent or not UTF-8)
  std::function<void(const uint8_t* data, size_t size, const std::optional<std::string>& attachment)> on_frame;
  // a CameraInfo payload (put on contract::kCameraInfo or a reply to query_info())
  std::function<void(const std::string& payload)> on_info;
  // the ComponentStatus JSON to answer a query on contract::kStatus
  std::function<std::string()> status;
};

class ZenohTransport {
 public:
  ZenohTransport(const TransportOptions& opt, TransportHandlers handlers);  // throws std::runtime_error
  // Build the Zenoh config without opening a session (--check-config): a one-line summary, or
  // std::runtime_error with Zenoh's reason. Starts and stops its own interpreter: call it alone.
  static std::string check(const TransportOptions& opt);
  ~ZenohTransport();
  ZenohTransport(const ZenohTransport&) = delete;
  ZenohTransport& operator=(const ZenohTransport&) = delete;

  void publish_pose(const std::string& json);
  void publish_status(const std::string& json);
  // Ask the camera-info queryable; replies arrive through on_info (non-blocking).
  void query_info();
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace unop
