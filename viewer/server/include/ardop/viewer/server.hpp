// The HTTP + WebSocket server of ardop-view on plain POSIX sockets: one
// non-blocking listening socket and its connections, driven by the process's
// poll loop (no threads). It serves a fixed list of files (the page and
// three.js from libjs-three) and one WebSocket at /ws, and refuses, closes and
// counts whatever does not follow the rules: a peer that is not local when
// bound to loopback, a wrong or missing token, a Host or Origin that is not
// the served page (cross-site pages, DNS rebinding), malformed or oversized
// frames, floods of commands (the e-stop is never rate-limited), clients that
// stop reading (newest-wins for poses, then closed) or vanish (ping timeout).
#pragma once

#include <poll.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ardop/viewer/viewer_state.hpp"
#include "ardop/viewer/websocket.hpp"

namespace ardop::viewer {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";
  int port = 8765;                   // 0: any free port (see ViewerServer::port())
  std::string token;                 // required on the page and /ws when not empty
  bool loopback_only = true;         // refuse peers that are not 127.0.0.0/8 or ::1
  std::string web_root;              // index.html, viewer.js, viewer.css
  std::string three_dir;             // three.min.js and examples/js/controls/
  size_t max_connections = 32;       // HTTP and WebSocket together
  size_t max_clients = 8;            // WebSocket pages
  size_t max_request_bytes = 8192;   // HTTP request head
  size_t max_message_bytes = 16384;  // one page command
  double commands_per_s = 20.0;      // sustained rate of page commands
  double command_burst = 40.0;       // commands allowed at once
  int64_t flood_close_after = 400;   // dropped commands in a row before the client is closed
  size_t skip_droppable_above = 256u << 10;  // bytes queued: poses are skipped (newest wins)
  size_t max_queued_bytes = 16u << 20;       // bytes queued: the client is closed
  double ping_period_s = 2.0;                // s
  double client_timeout_s = 10.0;            // s without any frame: vanished
  double request_timeout_s = 5.0;            // s to send an HTTP request head
};

// What the server refused or dropped, since start.
struct ServerCounters {
  int64_t connections = 0;        // accepted sockets
  int64_t pages_served = 0;       // HTTP responses 200
  int64_t http_errors = 0;        // 400/404/405/431 responses
  int64_t non_local_refused = 0;  // peers refused by loopback_only
  int64_t bad_token = 0;          // 403 for a missing or wrong token
  int64_t bad_origin = 0;         // 403 for a Host or Origin that is not the served page
  int64_t too_many = 0;           // refused: connection or client limit
  int64_t malformed = 0;          // protocol errors, non-JSON or binary commands
  int64_t oversized = 0;          // messages over max_message_bytes
  int64_t flood_dropped = 0;      // commands over the rate limit
  int64_t flood_closed = 0;       // clients closed for flooding
  int64_t vanished = 0;           // clients gone without a close frame, or timed out
  int64_t slow_closed = 0;        // clients closed for not reading
  int64_t skipped = 0;            // droppable messages not sent to a slow client
  int64_t commands = 0;           // page commands passed on
};

class ViewerServer {
 public:
  using OpenHandler = std::function<void(int client)>;
  using TextHandler = std::function<void(int client, const std::string& text)>;

  ViewerServer() = default;
  ~ViewerServer();
  ViewerServer(const ViewerServer&) = delete;
  ViewerServer& operator=(const ViewerServer&) = delete;

  // Binds and listens; false with a one-line reason (address in use, ...).
  bool start(const ServerOptions& options, std::string* error);
  void on_open(OpenHandler handler) { on_open_ = std::move(handler); }
  void on_text(TextHandler handler) { on_text_ = std::move(handler); }

  // The descriptors to poll (listening socket first), and the work once ready.
  void fill_pollfds(std::vector<pollfd>* fds) const;
  void handle(const std::vector<pollfd>& fds, double now_s);
  // Pings, timeouts; call at least every ping period.
  void tick(double now_s);

  // To every WebSocket page; droppable messages are skipped for slow clients.
  void broadcast(const PageMessage& message, bool droppable);
  void send(int client, const PageMessage& message);
  void close_all();

  int port() const { return port_; }
  size_t client_count() const;
  const ServerCounters& counters() const { return counters_; }
  std::string counters_json() const;

 private:
  enum class Phase { kHttp, kWebSocket, kClosing };
  struct Connection {
    int fd = -1;
    int id = 0;
    Phase phase = Phase::kHttp;
    std::string in;
    std::string out;
    size_t out_sent = 0;
    FrameDecoder decoder{true, 0};
    double opened_s = 0.0;
    double last_heard_s = 0.0;
    double last_ping_s = 0.0;
    double tokens = 0.0;
    double tokens_s = 0.0;
    int64_t dropped_in_row = 0;
    double last_flood_reply_s = -1e9;
    bool close_frame_seen = false;
  };

  void accept_all(double now_s);
  void on_readable(Connection& c, double now_s);
  void on_http(Connection& c, double now_s);
  void on_frames(Connection& c, double now_s);
  void on_command(Connection& c, const std::string& text, double now_s);
  void respond(Connection& c, int status, const std::string& content_type, const std::string& body);
  void queue(Connection& c, const std::string& bytes);
  void flush(Connection& c);
  void close_ws(Connection& c, uint16_t code, const std::string& reason);
  void drop(Connection& c, bool vanished);
  bool host_allowed(const std::string& host) const;
  bool token_ok(const HttpRequest& request) const;
  void reap();

  ServerOptions options_;
  int listen_fd_ = -1;
  int port_ = 0;
  int next_id_ = 1;
  std::map<int, std::unique_ptr<Connection>> connections_;  // by id
  ServerCounters counters_;
  OpenHandler on_open_;
  TextHandler on_text_;
};

// A random token of 32 hex digits from /dev/urandom (throws if unavailable).
std::string random_token();

}  // namespace ardop::viewer
