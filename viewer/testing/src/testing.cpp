// Test and benchmark support for ardop-view: see testing.hpp.
#include "ardop/viewer/testing.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <png.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

namespace ardop::viewer::testing {
namespace {

int connect_tcp(const std::string& host, int port, double timeout_s) {
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found) != 0) return -1;
  int fd = -1;
  for (addrinfo* a = found; a; a = a->ai_next) {
    fd = ::socket(a->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) continue;
    timeval tv{static_cast<time_t>(timeout_s),
               static_cast<suseconds_t>(std::fmod(timeout_s, 1.0) * 1e6)};
    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) break;
    ::close(fd);
    fd = -1;
  }
  freeaddrinfo(found);
  if (fd >= 0) {
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  }
  return fd;
}

bool send_all(int fd, const std::string& bytes) {
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) {
      if (n < 0 && errno == EINTR) continue;
      return false;
    }
    sent += static_cast<size_t>(n);
  }
  return true;
}

// Reads what is available within timeout_s; false when the peer closed.
bool read_some(int fd, std::string* into, double timeout_s) {
  pollfd p{fd, POLLIN, 0};
  const int ready = ::poll(&p, 1, static_cast<int>(timeout_s * 1000));
  if (ready <= 0) return true;
  char buffer[65536];
  const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
  if (n <= 0) return false;
  into->append(buffer, static_cast<size_t>(n));
  return true;
}

}  // namespace

double monotonic_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void sleep_s(double seconds) {
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
}

HttpResponse http_get(const std::string& host, int port, const std::string& target,
                      const std::vector<std::string>& headers, double timeout_s) {
  HttpResponse response;
  const int fd = connect_tcp(host, port, timeout_s);
  if (fd < 0) return response;
  std::string request = "GET " + target + " HTTP/1.1\r\n";
  bool has_host = false;
  for (const std::string& h : headers) {
    if (strncasecmp(h.c_str(), "host:", 5) == 0) has_host = true;
    request += h + "\r\n";
  }
  if (!has_host) request += "Host: " + host + ":" + std::to_string(port) + "\r\n";
  request += "Connection: close\r\n\r\n";
  std::string in;
  if (send_all(fd, request)) {
    const double deadline = monotonic_s() + timeout_s;
    while (monotonic_s() < deadline && read_some(fd, &in, 0.1)) {
    }
  }
  ::close(fd);
  const size_t end = in.find("\r\n\r\n");
  if (in.compare(0, 9, "HTTP/1.1 ") != 0 || end == std::string::npos) return response;
  response.status = std::atoi(in.c_str() + 9);
  response.head = in.substr(0, end);
  response.body = in.substr(end + 4);
  return response;
}

WsClient::~WsClient() {
  if (fd_ >= 0) ::close(fd_);
}

int WsClient::connect(const std::string& host, int port, const std::string& target,
                      const std::string& origin, const std::string& host_header, double timeout_s) {
  fd_ = connect_tcp(host, port, timeout_s);
  if (fd_ < 0) return 0;
  std::string key_bytes(16, '\0');
  std::random_device random;
  for (char& c : key_bytes) c = static_cast<char>(random());
  const std::string key = base64_encode(key_bytes);
  std::string request =
      "GET " + target + " HTTP/1.1\r\nHost: " +
      (host_header.empty() ? host + ":" + std::to_string(port) : host_header) +
      "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: " + key +
      "\r\nSec-WebSocket-Version: 13\r\n";
  if (!origin.empty()) request += "Origin: " + origin + "\r\n";
  request += "\r\n";
  if (!send_all(fd_, request)) return 0;
  const double deadline = monotonic_s() + timeout_s;
  size_t end = std::string::npos;
  while ((end = in_.find("\r\n\r\n")) == std::string::npos && monotonic_s() < deadline) {
    if (!read_some(fd_, &in_, 0.1)) break;
  }
  if (end == std::string::npos || in_.compare(0, 9, "HTTP/1.1 ") != 0) return 0;
  const int status = std::atoi(in_.c_str() + 9);
  if (status == 101 && in_.substr(0, end).find(websocket_accept_key(key)) == std::string::npos) {
    return -1;  // a server that did not hash our key
  }
  in_.erase(0, end + 4);
  return status;
}

bool WsClient::send_text(const std::string& text) {
  static std::mt19937 random(1);
  return send_raw(encode_frame(Opcode::kText, text, true, random()));
}

bool WsClient::send_raw(const std::string& bytes) {
  return fd_ >= 0 && send_all(fd_, bytes);
}

std::optional<WsMessage> WsClient::receive(double timeout_s) {
  const double deadline = monotonic_s() + timeout_s;
  while (!closed_) {
    WsMessage message;
    const FrameParse result = decoder_.next(in_, &message);
    if (result == FrameParse::kMessage) {
      if (message.opcode == Opcode::kPing) {
        send_raw(encode_frame(Opcode::kPong, message.payload, true, 7));
        continue;
      }
      if (message.opcode == Opcode::kPong) continue;
      if (message.opcode == Opcode::kClose) {
        closed_ = true;
        if (message.payload.size() >= 2) {
          close_code_ = (static_cast<uint8_t>(message.payload[0]) << 8) |
                        static_cast<uint8_t>(message.payload[1]);
        }
        return std::nullopt;
      }
      return message;
    }
    if (result != FrameParse::kIncomplete) {
      closed_ = true;
      return std::nullopt;
    }
    const double left = deadline - monotonic_s();
    if (left <= 0) return std::nullopt;
    if (!read_some(fd_, &in_, std::min(left, 0.1))) closed_ = true;
  }
  return std::nullopt;
}

std::optional<nlohmann::json> WsClient::receive_type(const std::string& type, double timeout_s) {
  const double deadline = monotonic_s() + timeout_s;
  while (monotonic_s() < deadline) {
    const auto message = receive(deadline - monotonic_s());
    if (!message) return std::nullopt;
    if (message->opcode != Opcode::kText) continue;
    nlohmann::json j = nlohmann::json::parse(message->payload, nullptr, false);
    if (j.is_object() && j.value("type", "") == type) return j;
  }
  return std::nullopt;
}

void WsClient::close_abruptly() {
  if (fd_ >= 0) {
    linger hard{1, 0};  // RST, not FIN
    setsockopt(fd_, SOL_SOCKET, SO_LINGER, &hard, sizeof hard);
    ::close(fd_);
  }
  fd_ = -1;
  closed_ = true;
}

Child::Child(const std::vector<std::string>& argv, const std::string& stderr_path)
    : stderr_path_(stderr_path) {
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ == 0) {
    // Dies with the test or benchmark, even when that crashes before its
    // destructors run (an orphaned ardop-view or Chromium would hold port
    // 8765 and the CPU for the next run).
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);
    const int err = ::open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) {
      dup2(err, STDERR_FILENO);
      dup2(err, STDOUT_FILENO);
    }
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
}

Child::~Child() {
  if (pid_ > 0 && running()) {
    kill(pid_, SIGTERM);
    for (int i = 0; i < 50 && running(); ++i) sleep_s(0.1);
    if (running()) kill(pid_, SIGKILL);
    waitpid(pid_, &status_, 0);
  }
}

bool Child::running() {
  if (pid_ <= 0 || status_ != -1) return false;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) {
    status_ = status;
    return false;
  }
  return true;
}

int Child::stop(int signal_number) {
  if (running()) {
    kill(pid_, signal_number);
    for (int i = 0; i < 100 && running(); ++i) sleep_s(0.05);
    if (running()) return -1;
  }
  return WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
}

std::string Child::log() const {
  std::ifstream file(stderr_path_);
  std::stringstream s;
  s << file.rdbuf();
  return s.str();
}

bool Child::wait_for_log(const std::string& text, double timeout_s) const {
  const double deadline = monotonic_s() + timeout_s;
  while (monotonic_s() < deadline) {
    if (log().find(text) != std::string::npos) return true;
    sleep_s(0.05);
  }
  return false;
}

Browser::Browser(const std::string& url, int width_px, int height_px, int devtools_port,
                 const std::string& work_dir) {
  child_ = std::make_unique<Child>(
      std::vector<std::string>{
          "chromium", "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
          "--enable-unsafe-swiftshader", "--disable-gpu-sandbox", "--no-first-run",
          "--disable-extensions", "--disable-background-timer-throttling",
          "--disable-renderer-backgrounding", "--hide-scrollbars",
          "--remote-debugging-address=127.0.0.1",
          "--remote-debugging-port=" + std::to_string(devtools_port),
          "--user-data-dir=" + work_dir + "/chromium-profile",
          "--window-size=" + std::to_string(width_px) + "," + std::to_string(height_px), url},
      work_dir + "/chromium.log");
  // The page's DevTools target appears once Chromium has started (slow on a
  // loaded machine: a minute is generous and still catches a broken start).
  const double deadline = monotonic_s() + 60.0;
  std::string ws_url;
  while (monotonic_s() < deadline && ws_url.empty()) {
    const HttpResponse list = http_get("127.0.0.1", devtools_port, "/json/list", {}, 1.0);
    if (list.status == 200) {
      const auto targets = nlohmann::json::parse(list.body, nullptr, false);
      if (targets.is_array()) {
        for (const auto& t : targets) {
          if (t.value("type", "") == "page") ws_url = t.value("webSocketDebuggerUrl", "");
        }
      }
    }
    if (ws_url.empty()) sleep_s(0.2);
  }
  if (ws_url.empty()) {
    error_ = "no DevTools page target: " + child_->log().substr(0, 2000);
    return;
  }
  const size_t path = ws_url.find('/', std::strlen("ws://"));
  if (devtools_.connect("127.0.0.1", devtools_port, ws_url.substr(path), "") != 101) {
    error_ = "cannot connect to DevTools at " + ws_url;
    return;
  }
  // The window includes the browser's frame: the page's viewport is set exactly.
  ok_ =
      call(
          "Emulation.setDeviceMetricsOverride",
          {{"width", width_px}, {"height", height_px}, {"deviceScaleFactor", 1}, {"mobile", false}})
          .has_value();
}

Browser::~Browser() = default;

std::optional<nlohmann::json> Browser::call(const std::string& method, const nlohmann::json& params,
                                            double timeout_s) {
  const int id = next_id_++;
  devtools_.send_text(nlohmann::json{{"id", id}, {"method", method}, {"params", params}}.dump());
  const double deadline = monotonic_s() + timeout_s;
  while (monotonic_s() < deadline) {
    const auto message = devtools_.receive(deadline - monotonic_s());
    if (!message) break;
    const auto j = nlohmann::json::parse(message->payload, nullptr, false);
    if (!j.is_object() || j.value("id", -1) != id) continue;  // events, other answers
    if (j.contains("error")) {
      error_ = j["error"].dump();
      return std::nullopt;
    }
    return j.value("result", nlohmann::json::object());
  }
  error_ = method + ": no answer";
  return std::nullopt;
}

std::optional<nlohmann::json> Browser::evaluate(const std::string& expression, double timeout_s) {
  const auto result = call(
      "Runtime.evaluate",
      {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}}, timeout_s);
  if (!result) return std::nullopt;
  if (result->contains("exceptionDetails")) {
    error_ = (*result)["exceptionDetails"].dump();
    return std::nullopt;
  }
  return (*result)["result"].value("value", nlohmann::json());
}

bool Browser::wait_until(const std::string& condition, double timeout_s) {
  const double deadline = monotonic_s() + timeout_s;
  while (monotonic_s() < deadline) {
    const auto value = evaluate("!!(" + condition + ")", 5.0);
    if (value && value->is_boolean() && value->get<bool>()) return true;
    sleep_s(0.05);
  }
  return false;
}

std::optional<std::string> Browser::screenshot_png() {
  const auto result = call("Page.captureScreenshot", {{"format", "png"}}, 20.0);
  if (!result || !result->contains("data")) return std::nullopt;
  std::string png;
  if (!base64_decode((*result)["data"].get<std::string>(), &png)) return std::nullopt;
  return png;
}

bool Browser::click(double x, double y) {
  for (const char* type : {"mousePressed", "mouseReleased"}) {
    if (!call("Input.dispatchMouseEvent",
              {{"type", type}, {"x", x}, {"y", y}, {"button", "left"}, {"clickCount", 1}})) {
      return false;
    }
  }
  return true;
}

bool Browser::drag(double x0, double y0, double x1, double y1, int steps) {
  const auto mouse = [&](const char* type, double x, double y, const char* button, int buttons) {
    return call("Input.dispatchMouseEvent", {{"type", type},
                                             {"x", x},
                                             {"y", y},
                                             {"button", button},
                                             {"buttons", buttons},
                                             {"clickCount", 1}})
        .has_value();
  };
  // Hover first: three.js controls pick their handle on mouse move.
  if (!mouse("mouseMoved", x0, y0, "none", 0) || !mouse("mousePressed", x0, y0, "left", 1)) {
    return false;
  }
  for (int i = 1; i <= steps; ++i) {
    const double f = double(i) / steps;
    if (!mouse("mouseMoved", x0 + f * (x1 - x0), y0 + f * (y1 - y0), "left", 1)) return false;
  }
  return mouse("mouseReleased", x1, y1, "left", 0);
}

std::array<int, 3> Image::rgb(int x, int y) const {
  if (x < 0 || y < 0 || x >= width || y >= height) return {-1, -1, -1};
  const uint8_t* p = &rgba[(size_t(y) * width + x) * 4];
  return {p[0], p[1], p[2]};
}

bool decode_png(const std::string& png, Image* out) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&image, png.data(), png.size())) return false;
  image.format = PNG_FORMAT_RGBA;
  out->width = static_cast<int>(image.width);
  out->height = static_cast<int>(image.height);
  out->rgba.assign(PNG_IMAGE_SIZE(image), 0);
  const bool ok = png_image_finish_read(&image, nullptr, out->rgba.data(), 0, nullptr) != 0;
  png_image_free(&image);
  return ok;
}

std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& point, const Eigen::Vector3d& eye,
                                       const Eigen::Vector3d& target, double fov_y_deg,
                                       int width_px, int height_px) {
  // Camera axes as three.js lookAt builds them: z back from the target, x = up × z.
  const Eigen::Vector3d z = (eye - target).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  const Eigen::Vector3d d = point - eye;
  const double cx = d.dot(x), cy = d.dot(y), cz = d.dot(z);
  if (cz >= 0) return std::nullopt;
  const double f = 1.0 / std::tan(fov_y_deg * M_PI / 360.0);
  const double aspect = double(width_px) / height_px;
  const double ndc_x = f / aspect * cx / -cz, ndc_y = f * cy / -cz;
  return Eigen::Vector2d((ndc_x + 1) / 2 * width_px, (1 - ndc_y) / 2 * height_px);
}

}  // namespace ardop::viewer::testing
