// Test and benchmark support for ardop-view (not linked into the process):
// a blocking WebSocket/HTTP client on POSIX sockets that can also misbehave
// on purpose (raw bytes, unmasked frames), child processes with captured
// stderr, headless Chromium driven over the DevTools protocol, PNG decoding
// (libpng) and the pinhole projection three.js uses, for pixel checks.
#pragma once

#include <sys/types.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "ardop/viewer/websocket.hpp"

namespace ardop::viewer::testing {

struct HttpResponse {
  int status = 0;  // 0: no answer (connection refused or closed)
  std::string head;
  std::string body;
};

// One GET with extra header lines ("Name: value"); Host defaults to host:port.
HttpResponse http_get(const std::string& host, int port, const std::string& target,
                      const std::vector<std::string>& headers = {}, double timeout_s = 5.0);

class WsClient {
 public:
  WsClient() = default;
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  // Connects and upgrades; origin "" sends no Origin header. Returns the HTTP
  // status of the answer (101 on success, 0 if the connection failed).
  int connect(const std::string& host, int port, const std::string& target,
              const std::string& origin, const std::string& host_header = "",
              double timeout_s = 5.0);
  bool send_text(const std::string& text);
  bool send_raw(const std::string& bytes);
  // The next data message (pings answered, pongs skipped); nothing on timeout
  // or close (then closed() and close_code() tell).
  std::optional<WsMessage> receive(double timeout_s);
  // The next text message that parses as JSON with this "type".
  std::optional<nlohmann::json> receive_type(const std::string& type, double timeout_s);
  void close_abruptly();  // no close frame: a vanished client
  bool closed() const { return closed_; }
  int close_code() const { return close_code_; }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
  std::string in_;
  FrameDecoder decoder_{false, 64u << 20};
  bool closed_ = false;
  int close_code_ = 0;
};

// A child process; stderr goes to a file so tests can read its log. It gets
// SIGTERM when its parent dies, however that dies (PR_SET_PDEATHSIG).
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::string& stderr_path);
  ~Child();  // SIGTERM, then SIGKILL after 5 s
  pid_t pid() const { return pid_; }
  // Waits for exit after SIGTERM; returns the exit status or -1.
  int stop(int signal_number = 15);
  bool running();
  std::string log() const;
  // Waits until the log contains text; false after timeout_s.
  bool wait_for_log(const std::string& text, double timeout_s) const;

 private:
  pid_t pid_ = -1;
  std::string stderr_path_;
  int status_ = -1;
};

// Headless Chromium with its DevTools protocol on 127.0.0.1:devtools_port.
class Browser {
 public:
  Browser(const std::string& url, int width_px, int height_px, int devtools_port,
          const std::string& work_dir);
  ~Browser();
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  // A DevTools command; the "result" object, or nothing (error_ set).
  std::optional<nlohmann::json> call(const std::string& method, const nlohmann::json& params,
                                     double timeout_s = 10.0);
  // Evaluates a JavaScript expression in the page; its value.
  std::optional<nlohmann::json> evaluate(const std::string& expression, double timeout_s = 10.0);
  // Polls a JavaScript condition until it is true.
  bool wait_until(const std::string& condition, double timeout_s);
  std::optional<std::string> screenshot_png();
  bool click(double x, double y);
  // Left button down at (x0, y0), moved in steps to (x1, y1), released there.
  bool drag(double x0, double y0, double x1, double y1, int steps = 10);
  pid_t pid() const { return child_ ? child_->pid() : -1; }

 private:
  std::unique_ptr<Child> child_;
  WsClient devtools_;
  int next_id_ = 1;
  bool ok_ = false;
  std::string error_;
};

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // row-major, 4 bytes per pixel
  std::array<int, 3> rgb(int x, int y) const;
};
bool decode_png(const std::string& png, Image* out);

// three.js PerspectiveCamera with up = +z looking from eye at target: pixel
// (x right, y down) of a point in the base frame; nothing if behind the camera.
std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& point, const Eigen::Vector3d& eye,
                                       const Eigen::Vector3d& target, double fov_y_deg,
                                       int width_px, int height_px);

double monotonic_s();
void sleep_s(double seconds);

}  // namespace ardop::viewer::testing
