// Launch profiles (config/launch/<name>.yaml): which processes a stack runs,
// with what arguments, in what order, and what the supervisor does when one
// exits. Pure parsing and validation, no processes, no files beyond the text
// given: ardop-launch (tools/launch/src/ardop_launch_main.cpp) does the I/O.
//
//   description: The simulated robot.
//   record: true                  # lcm-logger records the bus (default true)
//   processes:
//     - name: sim                 # unique; --only and the status lines use it
//       binary: ardop-sim         # build/bin/<binary>, else $PATH
//       args: [--pty-link, "${run_dir}/servo.pty"]   # "@file:PATH": see below
//       restart: on-failure       # never | manual | on-failure | always
//       optional: false           # true: a missing binary is skipped, not an error
//       ready: heartbeat          # none | heartbeat | file:PATH, before the next starts
//
// An argument "@file:PATH" is replaced, when the process starts, by the first
// line of the file PATH (e.g. the pty path a simulator wrote there); a missing
// or empty file stops the launch with its name.
//
// Restart policies:
//   never       its exit stops the whole profile (launcher exit status 1);
//   manual      never restarted by the launcher; the rest keep running and the
//               log says the command to start it by hand (the controller: it
//               must come back disarmed, by an operator's decision);
//   on-failure  restarted after a non-zero exit or a death by signal, with backoff;
//   always      restarted after any exit, with backoff.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ardop::launch {

class ProfileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class RestartPolicy { kNever, kManual, kOnFailure, kAlways };
const char* to_string(RestartPolicy policy);

enum class Readiness { kNone, kHeartbeat, kFile };

struct Backoff {
  double initial_s = 0.5;         // s, delay before the first restart
  double max_s = 30.0;            // s, the delay doubles up to this
  double healthy_after_s = 10.0;  // s, a run this long resets the delay to initial_s
};

struct ProcessSpec {
  std::string name;
  std::string binary;             // a bare name (build/bin, then $PATH) or a path
  std::vector<std::string> args;  // ${run_dir}, ${source_dir}, ${config_dir} expanded later
  RestartPolicy restart = RestartPolicy::kOnFailure;
  Backoff backoff;
  bool optional = false;
  Readiness ready = Readiness::kNone;
  std::string ready_file;         // for Readiness::kFile (variables expanded later)
  double ready_timeout_s = 10.0;  // s, waiting longer for readiness stops the launch
  double stop_timeout_s = 5.0;    // s after SIGTERM before SIGKILL
};

struct Profile {
  std::string name;
  std::string description;
  bool record = true;  // lcm-logger records the whole bus
  std::vector<ProcessSpec> processes;
};

// Parses a profile's YAML text. Throws ProfileError("<source>: <key>: <problem>")
// on unknown keys, duplicate names, bad policies or numbers.
Profile parse_profile(const std::string& yaml_text, const std::string& source_name,
                      const std::string& profile_name);

// Keeps only the processes named in `only` (by name or binary, in profile order).
// Throws ProfileError naming an entry that matches nothing, with the known names.
Profile select_processes(const Profile& profile, const std::vector<std::string>& only);

// Replaces ${key} by its value for every key in `variables`; throws ProfileError
// on an unknown ${...}.
struct Variable {
  std::string key;
  std::string value;
};
std::string expand_variables(const std::string& text, const std::vector<Variable>& variables);

// The argument as the process gets it: "@file:PATH" becomes the first line of
// PATH, read by read_first_line (the caller's file access); anything else is
// unchanged. Throws ProfileError if the file is missing or empty.
std::string resolve_argument(
    const std::string& arg,
    const std::function<bool(const std::string&, std::string*)>& read_first_line);


}  // namespace ardop::launch
