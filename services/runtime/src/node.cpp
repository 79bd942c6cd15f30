// The process runtime: LCM start-up with an explained failure, checked
// decoding, heartbeat and description publishing, timers, and the poll loop.
#include "ardop/runtime/node.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>

#include "ardop/robot_description_t.hpp"
#include "ardop/sim_clock_t.hpp"
#include "ardop/sim_sync_t.hpp"

namespace ardop::runtime {
namespace {

constexpr double kHeartbeatPeriod_s = 1.0;
constexpr double kDescriptionPeriod_s = 5.0;
constexpr std::chrono::seconds kDecodeErrorLogInterval{1};
constexpr double kDecodeErrorReportPeriod_s = 0.25;  // how often pending errors are checked
constexpr int kMaxMessagesPerWake = 1000;  // bound the drain so timers still run under flood
constexpr int64_t kUnset = INT64_MIN;      // a timer deadline before the clock has time
constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";  // LCM's own default
constexpr int kReceiveBufferBytes = 4 * 1024 * 1024;
constexpr int kSubscriptionQueueCapacity = 100000;  // messages, bounded by memory, not time

std::atomic<int> g_signal{0};
int g_wake_pipe[2] = {-1, -1};

extern "C" void on_signal(int signal_number) {
  g_signal = signal_number;
  const char byte = 1;
  // A full pipe already guarantees a wake-up, so the result is not needed.
  [[maybe_unused]] ssize_t written = write(g_wake_pipe[1], &byte, 1);
}

void install_signal_handlers() {
  if (g_wake_pipe[0] < 0) {
    if (pipe2(g_wake_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
      throw StartupError(std::string("cannot create the signal pipe: ") + std::strerror(errno));
    }
  }
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

// A udpm URL without recv_buf_size gets one big enough for the catalogue's
// traffic (a 30 Hz depth stream is ~18 MB/s; bursts of requests): LCM's default
// is the kernel's, ~200 KB, and lets requests vanish under load.
std::string with_receive_buffer(const std::string& url) {
  const std::string base = url.empty() ? std::string(kDefaultLcmUrl) : url;
  if (base.rfind("udpm://", 0) != 0 || base.find("recv_buf_size=") != std::string::npos) {
    return base;
  }
  const char separator = base.find('?') == std::string::npos ? '?' : '&';
  return base + separator + "recv_buf_size=" + std::to_string(kReceiveBufferBytes);
}

// Starts LCM with its stderr chatter captured, so a failure is explained in
// one line with the fix instead of LCM's multi-line message.
std::unique_ptr<lcm::LCM> start_lcm(const std::string& url) {
  std::fflush(stderr);
  const int saved_stderr = dup(STDERR_FILENO);
  FILE* captured = std::tmpfile();
  if (captured != nullptr) dup2(fileno(captured), STDERR_FILENO);
  auto instance = std::make_unique<lcm::LCM>(url);
  std::fflush(stderr);
  dup2(saved_stderr, STDERR_FILENO);
  close(saved_stderr);
  std::string chatter;
  if (captured != nullptr) {
    std::rewind(captured);
    char buffer[512];
    size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, captured)) > 0) chatter.append(buffer, n);
    std::fclose(captured);
  }
  if (instance->good()) {
    // LCM warns when the kernel grants less than recv_buf_size (net.core.rmem_max).
    if (chatter.find("smaller than requested") != std::string::npos ||
        chatter.find("smaller than reqested") != std::string::npos) {
      ARDOP_LOG_WARN(
          "the kernel limits LCM's receive buffer below %d bytes: messages may be lost under "
          "load (counted as kernel_drops in the heartbeat). Fix: `sudo sysctl -w "
          "net.core.rmem_max=%d` (tools/ardop-sysctl.conf)",
          kReceiveBufferBytes, kReceiveBufferBytes);
    }
    return instance;
  }
  const std::string shown = url;
  if (chatter.find("multicast route") != std::string::npos ||
      chatter.find("No route") != std::string::npos ||
      chatter.find("unreachable") != std::string::npos) {
    throw StartupError("LCM cannot start on " + shown +
                       ": no multicast route. Fix: `sudo ip link set lo multicast on && sudo ip "
                       "route add 224.0.0.0/4 dev lo` (one host), or pass --lcm-url "
                       "(e.g. memq:// inside one process), or run under tools/netns-run");
  }
  std::string first_line = chatter.substr(0, chatter.find('\n'));
  throw StartupError("LCM cannot start on " + shown +
                     (first_line.empty() ? "" : " (" + first_line + ")") +
                     ". Check --lcm-url (e.g. udpm://239.255.76.67:7667?ttl=0) and the network");
}

std::string hostname() {
  char name[256] = {0};
  gethostname(name, sizeof name - 1);
  return name;
}

}  // namespace

Node::Node(const CommandLine& cli) : name_(cli.program()), start_(Clock::now()) {
  set_log_name(name_);
  robot_ = load_robot_description(cli.config_path());
  install_signal_handlers();
  lcm_ = start_lcm(with_receive_buffer(cli.lcm_url()));
  if (cli.sim_time()) {
    runtime_clock().use_simulated_time();
    subscribe<sim_clock_t>(channels::kSimClock, [](const sim_clock_t& msg) {
      if (!runtime_clock().on_sim_clock(msg.utime, msg.step, msg.lockstep)) {
        ARDOP_LOG_WARN("SIM_CLOCK went backwards (utime %lld < %lld): ignored",
                       static_cast<long long>(msg.utime),
                       static_cast<long long>(runtime_clock().now_utime()));
      }
    });
    ARDOP_LOG_INFO("time from %s (--sim-time): nothing runs until the simulator publishes it",
                   channels::kSimClock);
  }
  every(kHeartbeatPeriod_s, [this] { publish_heartbeat(); });
  every(kDecodeErrorReportPeriod_s, [this] { report_decode_errors(); });
  every(kDescriptionPeriod_s, [this] { publish_description(); });
  ARDOP_LOG_INFO("started: robot description %s, LCM %s", robot_.source_path.c_str(),
                 with_receive_buffer(cli.lcm_url()).c_str());
}

Node::~Node() = default;

void Node::on_message(const lcm::ReceiveBuffer* buffer, const std::string& channel,
                      Subscriber* subscriber) {
  Node& node = *subscriber->node;
  ChannelCounters& counters = node.counters_[channel];
  ++counters.received;
  if (subscriber->decode_and_handle(*buffer, channel)) return;
  ++counters.decode_errors;
  ++subscriber->errors_since_log;
  subscriber->last_error_bytes = buffer->data_size;
  // The first error of a quiet period is logged at once; the rest of a burst
  // is summed and reported by report_decode_errors() once a second.
  if (Clock::now() - subscriber->last_error_log >= kDecodeErrorLogInterval) {
    node.report_decode_errors();
  }
}

void Node::report_decode_errors() {
  const Clock::time_point now = Clock::now();
  for (auto& subscriber : subscribers_) {
    if (subscriber->errors_since_log == 0) continue;
    if (now - subscriber->last_error_log < kDecodeErrorLogInterval) continue;  // at most 1 line/s
    // A pattern subscription logs under its pattern; the heartbeat has the per-channel split.
    const auto found = counters_.find(subscriber->channel);
    const int64_t total = found != counters_.end() ? found->second.decode_errors : -1;
    if (total >= 0) {
      ARDOP_LOG_WARN(
          "%s: dropped %lld malformed or wrong-type message(s) (%u bytes last), %lld since start",
          subscriber->channel.c_str(), static_cast<long long>(subscriber->errors_since_log),
          subscriber->last_error_bytes, static_cast<long long>(total));
    } else {
      ARDOP_LOG_WARN("%s: dropped %lld malformed or wrong-type message(s) (%u bytes last)",
                     subscriber->channel.c_str(),
                     static_cast<long long>(subscriber->errors_since_log),
                     subscriber->last_error_bytes);
    }
    subscriber->errors_since_log = 0;
    subscriber->last_error_log = now;
  }
}

void Node::count_published(const std::string& channel) {
  auto found = counters_.find(channel);
  if (found == counters_.end()) found = counters_.emplace(channel, ChannelCounters{}).first;
  ++found->second.published;
}

int64_t Node::kernel_drops() const {
  // Our sockets' inodes from /proc/self/fd, then their `drops` column in /proc/net/udp{,6}.
  std::set<unsigned long> inodes;
  if (DIR* dir = opendir("/proc/self/fd")) {
    while (const dirent* entry = readdir(dir)) {
      char path[300];
      char target[64] = {0};
      std::snprintf(path, sizeof path, "/proc/self/fd/%s", entry->d_name);
      const ssize_t n = readlink(path, target, sizeof target - 1);
      unsigned long inode = 0;
      if (n > 0 && std::sscanf(target, "socket:[%lu]", &inode) == 1) inodes.insert(inode);
    }
    closedir(dir);
  }
  int64_t drops = 0;
  for (const char* table : {"/proc/net/udp", "/proc/net/udp6"}) {
    FILE* file = std::fopen(table, "r");
    if (file == nullptr) continue;
    char line[512];
    if (std::fgets(line, sizeof line, file) == nullptr) {  // header
      std::fclose(file);
      continue;
    }
    while (std::fgets(line, sizeof line, file) != nullptr) {
      unsigned long inode = 0;
      long long socket_drops = 0;
      // sl local rem st tx:rx tr:tm retrnsmt uid timeout inode ref pointer drops
      if (std::sscanf(line, "%*s %*s %*s %*s %*s %*s %*s %*s %*s %lu %*s %*s %lld", &inode,
                      &socket_drops) == 2 &&
          inodes.count(inode) != 0) {
        drops += socket_drops;
      }
    }
    std::fclose(file);
  }
  return drops;
}

void Node::subscribe_raw(const std::string& channel_regex, RawHandler handler) {
  auto subscriber = std::make_unique<Subscriber>();
  subscriber->node = this;
  subscriber->channel = channel_regex;
  subscriber->decode_and_handle = std::move(handler);
  lcm::Subscription* subscription =
      lcm_->subscribeFunction(channel_regex, &Node::on_message, subscriber.get());
  // LCM's default queue of 30 messages per subscription drops silently when a
  // burst arrives between two handle() calls; the socket buffer is the limit instead.
  if (subscription != nullptr) subscription->setQueueCapacity(kSubscriptionQueueCapacity);
  // A plain channel name is listed in the heartbeat from the start; channels
  // matched by a pattern appear as their messages arrive.
  if (channel_regex.find_first_of(".*+?[]()|^$\\") == std::string::npos) counters_[channel_regex];
  subscribers_.push_back(std::move(subscriber));
}

void Node::every(double period_s, std::function<void()> fn) {
  const int64_t period_ns = std::max<int64_t>(1, std::llround(period_s * 1e9));
  const RuntimeClock& clock = runtime_clock();
  timers_.push_back(
      Timer{period_ns, clock.has_time() ? clock.timer_now_ns() : kUnset, std::move(fn)});
}

void Node::set_state(int8_t state, const std::string& status_text, bool log_change) {
  if (state != state_ || (log_change && status_text != status_text_)) {
    ARDOP_LOG_INFO("state %d: %s", state, status_text.c_str());
  }
  state_ = state;
  status_text_ = status_text;
}

double Node::uptime_s() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

bool Node::stopping() const {
  return stop_requested_ || g_signal != 0;
}

void Node::publish_heartbeat() {
  heartbeat_t beat;
  beat.utime = now_utime();
  beat.process = name_;
  beat.hostname = hostname();
  beat.pid = getpid();
  beat.state = state_;
  beat.status_text = status_text_;
  beat.uptime_s = uptime_s();
  for (const auto& [channel, counters] : counters_) {
    beat.channel.push_back(channel);
    beat.received.push_back(counters.received);
    beat.decode_errors.push_back(counters.decode_errors);
    beat.dropped.push_back(counters.dropped ? counters.dropped() : 0);
    beat.published.push_back(counters.published);
  }
  beat.num_channels = static_cast<int32_t>(beat.channel.size());
  beat.kernel_drops = kernel_drops();
  publish(channels::kHealth, beat);
}

void Node::publish_description() {
  robot_description_t msg;
  msg.utime = now_utime();
  msg.process = name_;
  msg.source_path = robot_.source_path;
  msg.yaml_text = robot_.yaml_text;
  publish(channels::kRobotDescription, msg);
}

void Node::run_due_timers() {
  const RuntimeClock& clock = runtime_clock();
  if (!clock.has_time()) return;
  const int64_t now = clock.timer_now_ns();
  for (Timer& timer : timers_) {
    if (timer.deadline_ns == kUnset) timer.deadline_ns = now;
    if (now < timer.deadline_ns) continue;
    timer.fn();
    // Next absolute deadline after now: a late tick does not cause a burst.
    timer.deadline_ns += ((now - timer.deadline_ns) / timer.period_ns + 1) * timer.period_ns;
  }
}

int64_t Node::next_timer_deadline_ns() const {
  int64_t next = INT64_MAX;
  const RuntimeClock& clock = runtime_clock();
  for (const Timer& timer : timers_) {
    const int64_t deadline = timer.deadline_ns == kUnset
                                 ? (clock.has_time() ? clock.timer_now_ns() : INT64_MAX)
                                 : timer.deadline_ns;
    next = std::min(next, deadline);
  }
  return next;
}

int Node::wake_fd() const { return g_wake_pipe[0]; }

void Node::poll_input(double timeout_s) {
  pollfd fds[2] = {{lcm_->getFileno(), POLLIN, 0}, {g_wake_pipe[0], POLLIN, 0}};
  // Round up so we never wake just before a deadline and spin.
  const int wait_ms = timeout_s <= 0.0 ? 0 : static_cast<int>(std::ceil(timeout_s * 1e3));
  const int ready = poll(fds, 2, wait_ms);
  if (ready > 0 && (fds[0].revents & POLLIN)) {
    for (int i = 0; i < kMaxMessagesPerWake && lcm_->handleTimeout(0) > 0; ++i) {
    }
  }
  if (ready > 0 && (fds[1].revents & POLLIN)) {
    char drain[16];
    while (read(g_wake_pipe[0], drain, sizeof drain) > 0) {
    }
  }
}

bool Node::sync_lockstep(int64_t other_deadline_ns) {
  const RuntimeClock& clock = runtime_clock();
  if (!clock.lockstep() || !clock.has_time()) return false;
  const int64_t done_utime = clock.now_utime();
  if (done_utime <= last_synced_utime_) return false;
  const int64_t next_ns = std::min(next_timer_deadline_ns(), other_deadline_ns);
  sim_sync_t sync;
  sync.utime = done_utime;
  sync.process = name_;
  sync.pid = getpid();
  sync.done_utime = done_utime;
  sync.next_deadline_utime = next_ns == INT64_MAX ? -1 : clock.timer_ns_to_utime(next_ns);
  publish(channels::kSimSync, sync);
  last_synced_utime_ = done_utime;
  ++sim_syncs_sent_;
  return true;
}

bool Node::spin_once(double timeout_s) {
  if (stopping()) return false;
  if (state_ == heartbeat_t::STATE_STARTING) state_ = heartbeat_t::STATE_RUNNING;
  const RuntimeClock& clock = runtime_clock();
  double wait_s = timeout_s;
  // On simulated time only a message (SIM_CLOCK) can make a deadline come.
  if (!clock.simulated()) {
    const int64_t next = next_timer_deadline_ns();
    if (next != INT64_MAX) {
      wait_s = std::min(wait_s, std::max(0.0, (next - clock.timer_now_ns()) * 1e-9));
    }
  }
  poll_input(wait_s);
  run_due_timers();
  sync_lockstep();
  return !stopping();
}

int Node::spin() {
  ARDOP_LOG_INFO("running");
  while (spin_once(1.0)) {
  }
  return 0;
}

void Node::shut_down() {
  state_ = heartbeat_t::STATE_STOPPING;
  status_text_ = g_signal != 0 ? std::string("stopping on ") + strsignal(g_signal) : "stopping";
  publish_heartbeat();
  ARDOP_LOG_INFO("%s", status_text_.c_str());
}

int run_process(CommandLine& cli, int argc, char** argv, const std::function<int(Node&)>& body) {
  set_log_name(cli.program());
  // Before anything slow (the description, LCM): a SIGINT/SIGTERM that comes
  // early still ends the process cleanly (a background job of a script starts
  // with SIGINT ignored).
  try {
    install_signal_handlers();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", cli.program().c_str(), e.what());
    return 1;
  }
  if (const auto exit_code = cli.parse(argc, argv)) return *exit_code;
  std::unique_ptr<Node> node;
  try {
    node = std::make_unique<Node>(cli);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", cli.program().c_str(), e.what());
    return 1;
  }
  int exit_code = 1;
  try {
    exit_code = body(*node);
  } catch (const std::exception& e) {
    ARDOP_LOG_ERROR("fatal: %s", e.what());
  }
  node->shut_down();
  return exit_code;
}

}  // namespace ardop::runtime
