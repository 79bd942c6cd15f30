// ardop-kinect: the real robot's Kinect v1 on the bus. libfreenect delivers
// 640 x 480 depth (registered to the colour camera, millimetres) and RGB at
// 30 Hz; KinectStream pairs them, stamps them with the host time of exposure
// and publishes KINECT_DEPTH, KINECT_RGB and KINECT_INFO exactly as ardop-sim
// does, with the intrinsics of the robot description (config/ardop.yaml);
// with --compress, depth as lossless PNG and colour as JPEG through the same
// encoder as ardop-sim --compress (KinectOutput, services/image_codec).
//
// No device, or the device unplugged: the process keeps running, reports
// STATE_FAULT with the reason in its heartbeat, logs the reason once (and
// again when it changes) and retries every --retry seconds, so that a
// supervisor (ardop-launch) does not restart-loop it and a Kinect plugged in
// later is picked up. A Kinect that stops sending frames for --stall seconds
// is closed and reopened.
#include <string>

#include "ardop/kinect/kinect_output.hpp"
#include "ardop/kinect/kinect_stream.hpp"
#include "ardop/runtime/node.hpp"
#include "src/freenect_camera.hpp"

using namespace ardop;
using namespace ardop::runtime;

int main(int argc, char** argv) {
  CommandLine cli("ardop-kinect",
                  "Kinect v1 driver (libfreenect): registered depth, RGB and intrinsics on "
                  "KINECT_DEPTH/RGB/INFO at 30 Hz, as ardop-sim publishes them.");
  int device_index = 0;
  std::string depth_format = "registered";
  double retry_s = 2.0;
  double stall_s = 2.0;
  double latency_s = 0.0;
  kinect::OutputOptions output_options;
  cli.add_option("--device", &device_index, "index of the Kinect when several are plugged in");
  cli.add_option("--depth-format", &depth_format,
                 "registered (mm, registered to colour: what ardop-vision expects) or raw11 "
                 "(11-bit disparity converted to mm, NOT registered: for checking the depth)");
  cli.add_option("--retry", &retry_s, "s between attempts to open the Kinect",
                 NumberRange::positive());
  cli.add_option("--stall", &stall_s, "s without frames before the Kinect is reopened",
                 NumberRange::positive());
  cli.add_option("--latency", &latency_s,
                 "s from exposure to the device timestamp, subtracted from every utime",
                 {0.0, 0.5});
  cli.add_flag("--compress", &output_options.compress,
               "publish depth as lossless PNG and colour as JPEG (image_t.compression), as "
               "ardop-sim --compress does");
  cli.add_option("--jpeg-quality", &output_options.encoder.jpeg_quality,
                 "1..100: JPEG quality of the colour image with --compress");
  cli.add_option("--png-level", &output_options.encoder.png_level,
                 "0..9: zlib level of the depth PNG with --compress (all lossless)");
  return run_process(cli, argc, argv, [&](Node& node) {
    if (cli.sim_time()) {
      throw StartupError(
          "--sim-time: ardop-kinect is the real camera; in simulation ardop-sim "
          "publishes KINECT_*");
    }
    kinect::StreamOptions options;
    if (!kinect::parse_depth_encoding(depth_format, &options.encoding)) {
      throw StartupError("--depth-format: '" + depth_format + "': registered or raw11");
    }
    if (device_index < 0) throw StartupError("--device: >= 0");
    options.latency_s = latency_s;
    if (output_options.encoder.jpeg_quality < 1 || output_options.encoder.jpeg_quality > 100)
      throw StartupError("--jpeg-quality: 1..100");
    if (output_options.encoder.png_level < 0 || output_options.encoder.png_level > 9)
      throw StartupError("--png-level: 0..9");
    kinect::KinectStream stream(node.robot().camera, options);
    kinect::KinectOutput output(output_options);

    auto publish_if_ready = [&](kinect::FrameResult result, const char* what) {
      if (result == kinect::FrameResult::kPairReady) {
        const image_codec::CodecResult packed = output.prepare(stream);
        if (packed != image_codec::CodecResult::kOk) {
          ARDOP_LOG_WARN("pair %lld not published: compression failed: %s",
                         static_cast<long long>(stream.depth_message().sequence),
                         image_codec::to_string(packed));
          return;
        }
        node.publish(channels::kKinectDepth, output.depth());
        node.publish(channels::kKinectRgb, output.rgb());
        node.publish(channels::kKinectInfo, output.info());
      } else if (result != kinect::FrameResult::kPending) {
        ARDOP_LOG_WARN("%s frame dropped: %s", what, kinect::to_string(result));
      }
    };
    int64_t last_frame_ns = monotonic_ns();
    kinect::FreenectCamera camera(
        [&](const void* data, size_t bytes, uint32_t timestamp) {
          last_frame_ns = monotonic_ns();
          publish_if_ready(stream.on_depth(data, bytes, timestamp, wall_utime()), "depth");
        },
        [&](const void* data, size_t bytes, uint32_t timestamp) {
          last_frame_ns = monotonic_ns();
          publish_if_ready(stream.on_rgb(data, bytes, timestamp, wall_utime()), "RGB");
        });

    std::string last_reason;
    int64_t next_attempt_ns = 0;
    int64_t opened = 0;
    kinect::StreamCounters reported;
    node.every(1.0, [&] {
      if (!camera.is_open()) return;
      const kinect::StreamCounters& c = stream.counters();
      char text[200];
      std::snprintf(text, sizeof(text),
                    "streaming: %lld pairs, lost %lld depth / %lld RGB, unpaired %lld / %lld",
                    static_cast<long long>(c.published), static_cast<long long>(c.depth_lost),
                    static_cast<long long>(c.rgb_lost), static_cast<long long>(c.unpaired_depth),
                    static_cast<long long>(c.unpaired_rgb));
      const bool losing = c.depth_lost + c.rgb_lost > reported.depth_lost + reported.rgb_lost;
      node.set_state(losing ? heartbeat_t::STATE_DEGRADED : heartbeat_t::STATE_RUNNING, text);
      if (losing) ARDOP_LOG_WARN("frames lost in the last second; %s", text);
      reported = c;
    });

    while (!node.stopping()) {
      if (!camera.is_open()) {
        if (monotonic_ns() >= next_attempt_ns) {
          std::string why;
          if (camera.open(device_index, options.encoding, &why)) {
            ++opened;
            stream.reset();
            last_frame_ns = monotonic_ns();
            last_reason.clear();
            ARDOP_LOG_INFO("Kinect %d open: %s depth and RGB, 640 x 480 at 30 Hz%s", device_index,
                           depth_format.c_str(),
                           output.compressing() ? ", published as PNG depth + JPEG colour" : "");
            node.set_state(heartbeat_t::STATE_RUNNING, "streaming");
          } else {
            if (why != last_reason) {
              ARDOP_LOG_ERROR("%s; retrying every %.1f s", why.c_str(), retry_s);
              last_reason = why;
            }
            node.set_state(heartbeat_t::STATE_FAULT, why + "; retrying");
            next_attempt_ns = monotonic_ns() + static_cast<int64_t>(retry_s * 1e9);
          }
        }
        node.spin_once(0.05);
        continue;
      }
      const bool usb_ok = camera.process_events(0.005);
      node.spin_once(0.0);
      const bool stalled = monotonic_ns() - last_frame_ns > static_cast<int64_t>(stall_s * 1e9);
      if (!usb_ok || stalled) {
        ARDOP_LOG_ERROR("Kinect %s; closing it and retrying every %.1f s",
                        usb_ok ? "sends no frames" : "lost (USB error: unplugged?)", retry_s);
        camera.close();
        last_reason.clear();
        node.set_state(heartbeat_t::STATE_FAULT, "Kinect lost; retrying");
        next_attempt_ns = monotonic_ns() + static_cast<int64_t>(retry_s * 1e9);
      }
    }
    camera.close();
    const kinect::StreamCounters& c = stream.counters();
    ARDOP_LOG_INFO(
        "opened %lld times; %lld pairs published; depth/RGB accepted %lld / %lld, lost %lld / "
        "%lld, unpaired %lld / %lld; %lld wrong size, %lld out of order, %lld skipped for rate, "
        "%lld not compressed",
        static_cast<long long>(opened), static_cast<long long>(c.published),
        static_cast<long long>(c.depth_frames), static_cast<long long>(c.rgb_frames),
        static_cast<long long>(c.depth_lost), static_cast<long long>(c.rgb_lost),
        static_cast<long long>(c.unpaired_depth), static_cast<long long>(c.unpaired_rgb),
        static_cast<long long>(c.bad_size), static_cast<long long>(c.out_of_order),
        static_cast<long long>(c.skipped_for_rate), static_cast<long long>(output.failed()));
    return 0;
  });
}
