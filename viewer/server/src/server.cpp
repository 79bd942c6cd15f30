// ViewerServer: non-blocking sockets, HTTP file serving and the WebSocket of
// ardop-view, with every refusal counted. See server.hpp.
#include "ardop/viewer/server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ardop/runtime/log.hpp"

namespace ardop::viewer {
namespace {

const char* status_text(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 204:
      return "No Content";
    case 400:
      return "Bad Request";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 431:
      return "Request Header Fields Too Large";
    case 503:
      return "Service Unavailable";
  }
  return "Error";
}

bool read_file(const std::string& path, std::string* content) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return false;
  std::ostringstream s;
  s << file.rdbuf();
  *content = s.str();
  return true;
}

bool is_loopback(const sockaddr_storage& address) {
  if (address.ss_family == AF_INET) {
    const auto* in = reinterpret_cast<const sockaddr_in*>(&address);
    return (ntohl(in->sin_addr.s_addr) >> 24) == 127;
  }
  if (address.ss_family == AF_INET6) {
    const auto* in6 = reinterpret_cast<const sockaddr_in6*>(&address);
    if (IN6_IS_ADDR_LOOPBACK(&in6->sin6_addr)) return true;
    if (IN6_IS_ADDR_V4MAPPED(&in6->sin6_addr)) return in6->sin6_addr.s6_addr[12] == 127;
  }
  return false;
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace

std::string random_token() {
  std::ifstream random("/dev/urandom", std::ios::binary);
  unsigned char bytes[16];
  if (!random.read(reinterpret_cast<char*>(bytes), sizeof bytes)) {
    throw std::runtime_error("cannot read /dev/urandom for the access token");
  }
  static const char kHex[] = "0123456789abcdef";
  std::string token;
  for (const unsigned char b : bytes) {
    token.push_back(kHex[b >> 4]);
    token.push_back(kHex[b & 15]);
  }
  return token;
}

ViewerServer::~ViewerServer() {
  for (auto& [id, c] : connections_) ::close(c->fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

bool ViewerServer::start(const ServerOptions& options, std::string* error) {
  options_ = options;
  sockaddr_storage address{};
  socklen_t length = 0;
  auto* in = reinterpret_cast<sockaddr_in*>(&address);
  auto* in6 = reinterpret_cast<sockaddr_in6*>(&address);
  std::string host = options.bind_address;
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  if (inet_pton(AF_INET, host.c_str(), &in->sin_addr) == 1) {
    in->sin_family = AF_INET;
    in->sin_port = htons(static_cast<uint16_t>(options.port));
    length = sizeof(sockaddr_in);
  } else if (inet_pton(AF_INET6, host.c_str(), &in6->sin6_addr) == 1) {
    in6->sin6_family = AF_INET6;
    in6->sin6_port = htons(static_cast<uint16_t>(options.port));
    length = sizeof(sockaddr_in6);
  } else {
    *error = "--bind " + options.bind_address + " is not a numeric IPv4 or IPv6 address";
    return false;
  }
  if (options.port < 0 || options.port > 65535) {
    *error = "--port " + std::to_string(options.port) + " is not a TCP port";
    return false;
  }
  listen_fd_ = ::socket(address.ss_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) {
    *error = std::string("socket: ") + std::strerror(errno);
    return false;
  }
  const int one = 1;
  setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&address), length) != 0 ||
      ::listen(listen_fd_, 16) != 0) {
    *error = "cannot listen on " + options.bind_address + ":" + std::to_string(options.port) +
             ": " + std::strerror(errno) + ". Fix: choose another --port";
    ::close(listen_fd_);
    listen_fd_ = -1;
    return false;
  }
  sockaddr_storage bound{};
  socklen_t bound_length = sizeof bound;
  getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&bound), &bound_length);
  port_ = ntohs(bound.ss_family == AF_INET ? reinterpret_cast<sockaddr_in*>(&bound)->sin_port
                                           : reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port);
  return true;
}

void ViewerServer::fill_pollfds(std::vector<pollfd>* fds) const {
  fds->push_back({listen_fd_, POLLIN, 0});
  for (const auto& [id, c] : connections_) {
    short events = POLLIN;
    if (c->out.size() > c->out_sent) events |= POLLOUT;
    fds->push_back({c->fd, events, 0});
  }
}

void ViewerServer::handle(const std::vector<pollfd>& fds, double now_s) {
  std::map<int, short> ready;
  for (const pollfd& p : fds) {
    if (p.revents) ready[p.fd] = p.revents;
  }
  if (ready.count(listen_fd_)) accept_all(now_s);
  for (auto& [id, c] : connections_) {
    const auto it = ready.find(c->fd);
    if (it == ready.end() || c->fd < 0) continue;
    if (it->second & (POLLIN | POLLERR | POLLHUP)) on_readable(*c, now_s);
    if (c->fd >= 0 && (it->second & POLLOUT)) flush(*c);
  }
  reap();
}

void ViewerServer::accept_all(double now_s) {
  while (true) {
    sockaddr_storage peer{};
    socklen_t length = sizeof peer;
    const int fd = ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&peer), &length,
                             SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    ++counters_.connections;
    if (options_.loopback_only && !is_loopback(peer)) {
      ++counters_.non_local_refused;
      ARDOP_LOG_WARN("refused a connection from a non-local peer (bound to loopback only)");
      ::close(fd);
      continue;
    }
    if (connections_.size() >= options_.max_connections) {
      ++counters_.too_many;
      ::close(fd);
      continue;
    }
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    auto c = std::make_unique<Connection>();
    c->fd = fd;
    c->id = next_id_++;
    c->opened_s = now_s;
    c->last_heard_s = now_s;
    c->decoder = FrameDecoder(true, options_.max_message_bytes);
    c->tokens = options_.command_burst;
    c->tokens_s = now_s;
    connections_[c->id] = std::move(c);
  }
}

void ViewerServer::on_readable(Connection& c, double now_s) {
  char buffer[65536];
  while (c.fd >= 0) {
    const ssize_t n = ::recv(c.fd, buffer, sizeof buffer, 0);
    if (n > 0) {
      if (c.phase == Phase::kClosing) continue;  // discard what comes after our close
      c.in.append(buffer, static_cast<size_t>(n));
      c.last_heard_s = now_s;
      if (c.phase == Phase::kHttp) on_http(c, now_s);
      if (c.fd >= 0 && c.phase == Phase::kWebSocket) on_frames(c, now_s);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n < 0 && errno == EINTR) continue;
    // Orderly shutdown or error: a page that never said goodbye has vanished.
    drop(c, c.phase == Phase::kWebSocket && !c.close_frame_seen);
    return;
  }
}

bool ViewerServer::host_allowed(const std::string& host) const {
  std::string name = host;
  if (!name.empty() && name.front() == '[') {
    const size_t end = name.find(']');
    if (end == std::string::npos) return false;
    name = name.substr(0, end + 1);
  } else {
    name = name.substr(0, name.find(':'));
  }
  std::string bound = options_.bind_address;
  if (bound.find(':') != std::string::npos && bound.front() != '[') bound = "[" + bound + "]";
  return name == "127.0.0.1" || name == "localhost" || name == "[::1]" || name == bound;
}

bool ViewerServer::token_ok(const HttpRequest& request) const {
  if (options_.token.empty()) return true;
  return constant_time_equal(query_parameter(request.query, "token"), options_.token);
}

void ViewerServer::on_http(Connection& c, double now_s) {
  (void)now_s;
  HttpRequest request;
  size_t consumed = 0;
  const HttpParse result =
      parse_http_request(c.in, options_.max_request_bytes, &request, &consumed);
  if (result == HttpParse::kIncomplete) return;
  c.in.clear();
  if (result == HttpParse::kTooLarge) {
    ++counters_.http_errors;
    return respond(c, 431, "text/plain", "request head too large\n");
  }
  if (result == HttpParse::kMalformed) {
    ++counters_.http_errors;
    return respond(c, 400, "text/plain", "malformed request\n");
  }
  if (request.method != "GET") {
    ++counters_.http_errors;
    return respond(c, 405, "text/plain", "only GET\n");
  }
  // A Host that is not this server's name: a DNS-rebinding page, refused.
  if (!host_allowed(request.header("host"))) {
    ++counters_.bad_origin;
    return respond(c, 403, "text/plain", "unknown Host\n");
  }
  if (request.path == "/ws") {
    if (!header_has_token(request.header("upgrade"), "websocket") ||
        !header_has_token(request.header("connection"), "upgrade") ||
        request.header("sec-websocket-key").empty() ||
        request.header("sec-websocket-version") != "13") {
      ++counters_.http_errors;
      return respond(c, 400, "text/plain", "not a WebSocket upgrade\n");
    }
    // Only the served page may connect: its Origin is this very Host.
    if (request.header("origin") != "http://" + request.header("host")) {
      ++counters_.bad_origin;
      ARDOP_LOG_WARN("refused a WebSocket from origin '%s'", request.header("origin").c_str());
      return respond(c, 403, "text/plain", "origin not allowed\n");
    }
    if (!token_ok(request)) {
      ++counters_.bad_token;
      return respond(c, 403, "text/plain", "token required\n");
    }
    if (client_count() >= options_.max_clients) {
      ++counters_.too_many;
      return respond(c, 503, "text/plain", "too many pages\n");
    }
    queue(c,
          "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
          "Sec-WebSocket-Accept: " +
              websocket_accept_key(request.header("sec-websocket-key")) + "\r\n\r\n");
    c.phase = Phase::kWebSocket;
    c.in = c.in.size() > consumed ? c.in.substr(consumed) : "";
    if (on_open_) on_open_(c.id);
    return;
  }
  struct Served {
    const char* path;
    const std::string* dir;
    const char* file;
    const char* type;
    bool needs_token;
  };
  const Served served[] = {
      {"/", &options_.web_root, "index.html", "text/html; charset=utf-8", true},
      {"/viewer.js", &options_.web_root, "viewer.js", "text/javascript", false},
      {"/viewer.css", &options_.web_root, "viewer.css", "text/css", false},
      {"/three.min.js", &options_.three_dir, "three.min.js", "text/javascript", false},
      {"/OrbitControls.js", &options_.three_dir, "examples/js/controls/OrbitControls.js",
       "text/javascript", false},
      {"/TransformControls.js", &options_.three_dir, "examples/js/controls/TransformControls.js",
       "text/javascript", false},
  };
  if (request.path == "/favicon.ico") return respond(c, 204, "image/x-icon", "");
  for (const Served& s : served) {
    if (request.path != s.path) continue;
    if (s.needs_token && !token_ok(request)) {
      ++counters_.bad_token;
      return respond(c, 403, "text/plain", "token required: open the address ardop-view printed\n");
    }
    std::string body;
    if (!read_file(*s.dir + "/" + s.file, &body)) {
      ++counters_.http_errors;
      ARDOP_LOG_WARN("cannot read %s/%s", s.dir->c_str(), s.file);
      return respond(c, 404, "text/plain", "not installed\n");
    }
    ++counters_.pages_served;
    return respond(c, 200, s.type, body);
  }
  ++counters_.http_errors;
  respond(c, 404, "text/plain", "not found\n");
}

void ViewerServer::respond(Connection& c, int status, const std::string& content_type,
                           const std::string& body) {
  std::string head = "HTTP/1.1 " + std::to_string(status) + " " + status_text(status) +
                     "\r\nContent-Type: " + content_type +
                     "\r\nContent-Length: " + std::to_string(body.size()) +
                     "\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff"
                     "\r\nX-Frame-Options: DENY\r\nReferrer-Policy: no-referrer"
                     "\r\nContent-Security-Policy: default-src 'self'; img-src 'self' blob: data:; "
                     "style-src 'self' 'unsafe-inline'; connect-src 'self'"
                     "\r\nConnection: close\r\n\r\n";
  c.phase = Phase::kClosing;
  queue(c, head + body);
}

void ViewerServer::on_frames(Connection& c, double now_s) {
  WsMessage message;
  while (c.fd >= 0 && c.phase == Phase::kWebSocket) {
    const FrameParse result = c.decoder.next(c.in, &message);
    if (result == FrameParse::kIncomplete) return;
    if (result == FrameParse::kTooLarge) {
      ++counters_.oversized;
      ARDOP_LOG_WARN("client %d: %s: closed", c.id, c.decoder.error().c_str());
      return close_ws(c, kCloseTooBig, "message too large");
    }
    if (result == FrameParse::kProtocolError) {
      ++counters_.malformed;
      ARDOP_LOG_WARN("client %d: WebSocket protocol error (%s): closed", c.id,
                     c.decoder.error().c_str());
      return close_ws(c, kCloseProtocolError, c.decoder.error());
    }
    switch (message.opcode) {
      case Opcode::kPing:
        queue(c, encode_frame(Opcode::kPong, message.payload));
        break;
      case Opcode::kPong:
        break;
      case Opcode::kClose:
        c.close_frame_seen = true;
        close_ws(c, kCloseNormal, "bye");
        return;
      case Opcode::kBinary:
        ++counters_.malformed;
        send(
            c.id,
            {false,
             "{\"type\":\"reply\",\"ok\":false,\"message\":\"binary messages are not commands\"}"});
        break;
      default:
        on_command(c, message.payload, now_s);
        break;
    }
  }
}

void ViewerServer::on_command(Connection& c, const std::string& text, double now_s) {
  const std::string type = command_type(text);
  if (type.empty()) {
    ++counters_.malformed;
    send(c.id, {false, "{\"type\":\"reply\",\"ok\":false,\"message\":\"not a JSON command\"}"});
    return;
  }
  // The e-stop only ever stops the robot: it is never rate-limited.
  if (type != "estop") {
    c.tokens =
        std::min(options_.command_burst, c.tokens + (now_s - c.tokens_s) * options_.commands_per_s);
    c.tokens_s = now_s;
    if (c.tokens < 1.0) {
      ++counters_.flood_dropped;
      if (++c.dropped_in_row >= options_.flood_close_after) {
        ++counters_.flood_closed;
        ARDOP_LOG_WARN("client %d: closed for flooding (%lld commands dropped in a row)", c.id,
                       static_cast<long long>(c.dropped_in_row));
        return close_ws(c, kClosePolicy, "too many commands");
      }
      if (now_s - c.last_flood_reply_s >= 1.0) {
        c.last_flood_reply_s = now_s;
        send(c.id,
             {false,
              "{\"type\":\"reply\",\"ok\":false,\"message\":\"too many commands: dropped\"}"});
      }
      return;
    }
    c.tokens -= 1.0;
  }
  c.dropped_in_row = 0;
  ++counters_.commands;
  if (on_text_) on_text_(c.id, text);
}

void ViewerServer::queue(Connection& c, const std::string& bytes) {
  if (c.fd < 0) return;
  c.out += bytes;
  flush(c);
}

void ViewerServer::flush(Connection& c) {
  while (c.fd >= 0 && c.out_sent < c.out.size()) {
    const ssize_t n =
        ::send(c.fd, c.out.data() + c.out_sent, c.out.size() - c.out_sent, MSG_NOSIGNAL);
    if (n > 0) {
      c.out_sent += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    drop(c, c.phase == Phase::kWebSocket && !c.close_frame_seen);
    return;
  }
  if (c.fd < 0) return;
  if (c.out_sent == c.out.size()) {
    c.out.clear();
    c.out_sent = 0;
    if (c.phase == Phase::kClosing) drop(c, false);
  } else if (c.out_sent > (1u << 20)) {
    c.out.erase(0, c.out_sent);
    c.out_sent = 0;
  }
}

void ViewerServer::close_ws(Connection& c, uint16_t code, const std::string& reason) {
  if (c.phase != Phase::kWebSocket) return;
  c.phase = Phase::kClosing;
  queue(c, encode_frame(Opcode::kClose, close_payload(code, reason)));
}

void ViewerServer::drop(Connection& c, bool vanished) {
  if (c.fd < 0) return;
  if (vanished) {
    ++counters_.vanished;
    ARDOP_LOG_INFO("client %d vanished", c.id);
  }
  ::close(c.fd);
  c.fd = -1;
}

void ViewerServer::reap() {
  for (auto it = connections_.begin(); it != connections_.end();) {
    it = it->second->fd < 0 ? connections_.erase(it) : std::next(it);
  }
}

void ViewerServer::tick(double now_s) {
  for (auto& [id, c] : connections_) {
    if (c->fd < 0) continue;
    if (c->phase == Phase::kHttp && now_s - c->opened_s > options_.request_timeout_s) {
      ++counters_.http_errors;
      drop(*c, false);  // a request that never completes (slowloris)
    } else if (c->phase == Phase::kWebSocket) {
      if (now_s - c->last_heard_s > options_.client_timeout_s) {
        ARDOP_LOG_INFO("client %d silent for %.0f s", c->id, now_s - c->last_heard_s);
        drop(*c, true);
      } else if (now_s - c->last_ping_s >= options_.ping_period_s) {
        c->last_ping_s = now_s;
        queue(*c, encode_frame(Opcode::kPing, "ardop"));
      }
    } else if (c->phase == Phase::kClosing && now_s - c->last_heard_s > options_.client_timeout_s) {
      drop(*c, false);
    }
  }
  reap();
}

void ViewerServer::broadcast(const PageMessage& message, bool droppable) {
  std::string frame;
  for (auto& [id, c] : connections_) {
    if (c->fd < 0 || c->phase != Phase::kWebSocket) continue;
    const size_t pending = c->out.size() - c->out_sent;
    if (droppable && pending > options_.skip_droppable_above) {
      ++counters_.skipped;
      continue;
    }
    if (pending > options_.max_queued_bytes) {
      ++counters_.slow_closed;
      ARDOP_LOG_WARN("client %d: %zu bytes unread: closed", c->id, pending);
      drop(*c, false);
      continue;
    }
    if (frame.empty()) {
      frame = encode_frame(message.binary ? Opcode::kBinary : Opcode::kText, message.data);
    }
    queue(*c, frame);
  }
}

void ViewerServer::send(int client, const PageMessage& message) {
  const auto it = connections_.find(client);
  if (it == connections_.end() || it->second->phase != Phase::kWebSocket) return;
  queue(*it->second, encode_frame(message.binary ? Opcode::kBinary : Opcode::kText, message.data));
}

void ViewerServer::close_all() {
  for (auto& [id, c] : connections_) {
    if (c->phase == Phase::kWebSocket) {
      c->close_frame_seen = true;
      close_ws(*c, kCloseGoingAway, "ardop-view stopping");
    }
    drop(*c, false);
  }
  reap();
}

size_t ViewerServer::client_count() const {
  size_t n = 0;
  for (const auto& [id, c] : connections_) {
    if (c->fd >= 0 && c->phase == Phase::kWebSocket) ++n;
  }
  return n;
}

std::string ViewerServer::counters_json() const {
  const ServerCounters& k = counters_;
  return nlohmann::json{
      {"connections", k.connections},   {"pages_served", k.pages_served},
      {"http_errors", k.http_errors},   {"non_local_refused", k.non_local_refused},
      {"bad_token", k.bad_token},       {"bad_origin", k.bad_origin},
      {"too_many", k.too_many},         {"malformed", k.malformed},
      {"oversized", k.oversized},       {"flood_dropped", k.flood_dropped},
      {"flood_closed", k.flood_closed}, {"vanished", k.vanished},
      {"slow_closed", k.slow_closed},   {"skipped", k.skipped},
      {"commands", k.commands},         {"clients", client_count()}}
      .dump();
}

}  // namespace ardop::viewer
