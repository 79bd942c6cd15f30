// view_screenshot: pictures of the ardop-view page while a command runs on
// the same isolated bus (tools/netns-run), e.g. the pick-and-place experiment
// on the simulated stack; it made the README's screenshot:
//
//   build/tools/view_screenshot --out /tmp/shots --every 3 --duration 120
//       --query "cam=-0.9,-1.2,0.3&look=0.3,0,-0.7" --
//       build/bin/ardop-pick-place --sim --trials 1
//
// It starts ardop-view (port 8765) and headless Chromium, then the command,
// and writes <out>/shot-NNN.png every --every seconds until the command exits
// or --duration passes; --at S JS runs JS in the page S seconds after the
// start (e.g. a plan request). Every child dies with it (testing::Child). Not a bus
// process: it only watches.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "ardop/viewer/testing.hpp"

using namespace ardop::viewer;
using ardop::viewer::testing::monotonic_s;
using ardop::viewer::testing::sleep_s;

int main(int argc, char** argv) {
  std::string out = "/tmp/view-shots", query;
  double every_s = 3.0, duration_s = 120.0;
  int width = 1280, height = 760;
  std::vector<std::string> command;
  std::vector<std::pair<double, std::string>> scripts;  // --at S JS: run JS in the page at S
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--") {
      command.assign(argv + i + 1, argv + argc);
      break;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "view_screenshot: %s needs a value\n", arg.c_str());
      return 64;
    }
    const std::string value = argv[++i];
    if (arg == "--at") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "view_screenshot: --at needs SECONDS and JAVASCRIPT\n");
        return 64;
      }
      scripts.emplace_back(std::atof(value.c_str()), argv[++i]);
    } else if (arg == "--out") {
      out = value;
    } else if (arg == "--every") {
      every_s = std::atof(value.c_str());
    } else if (arg == "--duration") {
      duration_s = std::atof(value.c_str());
    } else if (arg == "--query") {
      query = value;
    } else if (arg == "--size") {
      std::sscanf(value.c_str(), "%dx%d", &width, &height);
    } else {
      std::fprintf(stderr,
                   "usage: view_screenshot [--out DIR] [--every S] [--duration S] [--query Q] "
                   "[--size WxH] [--at SECONDS JAVASCRIPT]... -- COMMAND...\n");
      return 64;
    }
  }
  if (!(every_s > 0.1) || !(duration_s > 0) || width < 200 || height < 200) {
    std::fprintf(stderr, "view_screenshot: bad --every, --duration or --size\n");
    return 64;
  }
  if (!std::getenv("ARDOP_IN_NETNS")) {
    const std::string netns = std::string(ARDOP_SOURCE_DIR) + "/tools/netns-run";
    std::vector<char*> args = {const_cast<char*>(netns.c_str())};
    for (int i = 0; i < argc; ++i) args.push_back(argv[i]);
    args.push_back(nullptr);
    execv(netns.c_str(), args.data());
    std::perror("view_screenshot: tools/netns-run");
    return 1;
  }
  mkdir(out.c_str(), 0755);
  testing::Child viewer({ARDOP_VIEW_BINARY, "--port", "8765"}, out + "/ardop-view.log");
  if (!viewer.wait_for_log("running", 10.0)) {
    std::fprintf(stderr, "view_screenshot: ardop-view did not start: %s\n", viewer.log().c_str());
    return 1;
  }
  testing::Browser browser("http://127.0.0.1:8765/" + (query.empty() ? "" : "?" + query), width,
                           height, 9222, out);
  if (!browser.ok() || !browser.wait_until("ardopView.sceneReceived", 60.0)) {
    std::fprintf(stderr, "view_screenshot: the page did not load: %s\n", browser.error().c_str());
    return 1;
  }
  std::unique_ptr<testing::Child> run;
  if (!command.empty()) run = std::make_unique<testing::Child>(command, out + "/command.log");
  const double start = monotonic_s();
  for (int shot = 0; monotonic_s() - start < duration_s; ++shot) {
    sleep_s(std::max(0.0, start + (shot + 1) * every_s - monotonic_s()));
    for (auto& [at_s, script] : scripts) {
      if (script.empty() || monotonic_s() - start < at_s) continue;
      const auto value = browser.evaluate(script);
      std::printf("at %.0f s: %s -> %s\n", monotonic_s() - start, script.c_str(),
                  value ? value->dump().c_str() : browser.error().c_str());
      script.clear();
    }
    const auto png = browser.screenshot_png();
    if (!png) continue;
    char name[64];
    std::snprintf(name, sizeof name, "/shot-%03d.png", shot);
    std::ofstream(out + name, std::ios::binary) << *png;
    std::printf("%s%s at %.0f s\n", out.c_str(), name, monotonic_s() - start);
    std::fflush(stdout);
    if (run && !run->running()) break;
  }
  return 0;
}
