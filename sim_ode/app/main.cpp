// ardop-sim: the simulated ARDOP. It impersonates the hardware so that the
// deployed binaries run against it unchanged: the servo board on a
// pseudo-terminal (firmware/logic, or the real firmware under simavr) and the
// Kinect on the bus; SIM_GROUND_TRUTH, SIM_CLOCK and SIM_COMMAND are the
// simulator's own channels. Real time by default, lock-step with --fast.
#include "ardop/runtime/command_line.hpp"
#include "ardop/runtime/node.hpp"
#include "simulator.hpp"

int main(int argc, char** argv) {
  ardop::runtime::CommandLine cli(
      "ardop-sim",
      "ODE simulation of ARDOP: the servo board on a pty (printed on stdout), the Kinect on "
      "KINECT_DEPTH/RGB/INFO, SIM_GROUND_TRUTH; SIM_COMMAND places, moves and removes objects.");
  ardop::sim::SimulatorOptions o;
  cli.add_option("--pty-link", &o.pty_link, "FILE: make FILE a symlink to the board's pty");
  cli.add_option("--firmware", &o.firmware_elf,
                 "ELF: run this firmware under simavr instead of firmware/logic");
  cli.add_flag("--fast", &o.fast,
               "lock-step with the --sim-time participants, as fast as possible");
  cli.add_option("--participants", &o.participants,
                 "lock-step: comma-separated process names to wait for (others join by SIM_SYNC)");
  cli.add_option("--sync-timeout", &o.sync_timeout_s,
                 "s: a lock-step participant silent this long stops the run (exit 1)");
  cli.add_option("--scene", &o.scene, "FILE: scene to load (config/scenes/*.yaml)");
  cli.add_option("--objects", &o.objects,
                 "extra objects 'name,shape,x,y,z,s1,s2,s3,mass[,r,g,b];...' "
                 "(shape sphere|box|cylinder|capsule|cup; m, kg, base frame)");
  cli.add_option("--seed", &o.seed, "seed of the depth noise");
  cli.add_flag("--exact-depth", &o.exact_depth, "depth without the Kinect v1 noise model");
  cli.add_flag("--no-camera", &o.no_camera, "do not render or publish the Kinect");
  cli.add_flag("--compress", &o.compress,
               "publish depth as lossless PNG and colour as JPEG (image_t.compression)");
  cli.add_option("--jpeg-quality", &o.jpeg_quality, "1..100: JPEG quality of the colour image");
  cli.add_option("--png-level", &o.png_level, "0..9: zlib level of the depth PNG");
  cli.add_option("--camera-rate", &o.camera_rate_hz,
                 "Hz of the Kinect frames (0: the description's camera.rate); a lower rate "
                 "makes lock-step runs that need few frames faster",
                 ardop::runtime::NumberRange::non_negative());
  cli.add_option("--snapshot", &o.snapshot_dir,
                 "DIR: write PNGs of the Kinect view and an overview camera there");
  cli.add_option("--snapshot-every", &o.snapshot_every_s,
                 "s of simulated time between snapshots (0: at start and on SIM_COMMAND)");
  cli.add_option("--duration", &o.duration_s,
                 "s of simulated time, then exit 0 (0: run until stopped)");
  cli.add_option("--step", &o.step_s, "s, fixed physics step");
  cli.add_option("--epoch-utime", &o.epoch_utime,
                 "us, lock-step only: utime of simulated time 0 (0: the wall clock at start); "
                 "in real time every stamp is the wall clock of the instant it shows");
  cli.add_option(
      "--max-lag", &o.max_lag_s,
      "s, real time: physics further behind the wall clock than this stops catching "
      "up and slips its schedule (counted, logged); 0: half the description's "
      "serial.link_watchdog, so a catch-up never starves the simulated board's watchdog");
  cli.add_option("--ground-truth-rate", &o.ground_truth_rate_hz, "Hz of SIM_GROUND_TRUTH");
  return ardop::runtime::run_process(cli, argc, argv, [&](ardop::runtime::Node& node) {
    if (cli.sim_time()) {
      throw ardop::runtime::StartupError(
          "--sim-time: ardop-sim makes the simulated time (SIM_CLOCK); give --sim-time to its "
          "participants");
    }
    if (!(o.step_s > 0 && o.step_s <= 0.01))
      throw ardop::runtime::StartupError("--step: (0, 0.01] s");
    if (!(o.ground_truth_rate_hz > 0))
      throw ardop::runtime::StartupError("--ground-truth-rate: > 0");
    if (!o.fast && o.epoch_utime != 0) {
      throw ardop::runtime::StartupError(
          "--epoch-utime: lock-step (--fast) only; in real time every message is stamped with "
          "the wall clock");
    }
    // A catch-up runs the steps of the backlog back to back and the board sees
    // the frames that came meanwhile all at its first step, then none for the
    // rest: kept below the link watchdog, the catch-up cannot trip it.
    if (o.max_lag_s == 0) o.max_lag_s = 0.5 * node.robot().serial.link_watchdog;
    if (!(o.max_lag_s >= o.step_s && o.max_lag_s <= 10))
      throw ardop::runtime::StartupError("--max-lag: 0 or [--step, 10] s");
    if (!(o.sync_timeout_s > 0)) throw ardop::runtime::StartupError("--sync-timeout: > 0");
    if (o.jpeg_quality < 1 || o.jpeg_quality > 100)
      throw ardop::runtime::StartupError("--jpeg-quality: 1..100");
    if (o.png_level < 0 || o.png_level > 9) throw ardop::runtime::StartupError("--png-level: 0..9");
    o.lcm_url = cli.lcm_url();
    ardop::sim::Simulator simulator(node, o);
    return simulator.run();
  });
}
