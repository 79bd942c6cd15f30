// One filled-in sample of every message type of the catalogue, shared by the
// round-trip tests (tests/lcmtypes) and the ardop-spy tests (tests/tools).
// The list of types is generated from lcmtypes/*.lcm (catalogue_types.hpp), so
// a new .lcm file without a fill_sample() overload below does not compile:
// no type can be left out of the round trip.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "catalogue_types.hpp"  // generated: includes every ardop/<type>.hpp

namespace ardop::testing {

// Non-trivial values in every field: several array elements, negative and
// fractional numbers, non-empty strings, a nested trajectory.
void fill_sample(ardop::arm_request_t* msg);
void fill_sample(ardop::camera_info_t* msg);
void fill_sample(ardop::controller_status_t* msg);
void fill_sample(ardop::controller_trace_t* msg);
void fill_sample(ardop::detections_t* msg);
void fill_sample(ardop::estop_t* msg);
void fill_sample(ardop::heartbeat_t* msg);
void fill_sample(ardop::ik_request_t* msg);
void fill_sample(ardop::ik_response_t* msg);
void fill_sample(ardop::image_t* msg);
void fill_sample(ardop::joint_state_t* msg);
void fill_sample(ardop::joint_target_t* msg);
void fill_sample(ardop::joint_trajectory_t* msg);
void fill_sample(ardop::octomap_t* msg);
void fill_sample(ardop::plan_request_t* msg);
void fill_sample(ardop::plan_response_t* msg);
void fill_sample(ardop::robot_description_t* msg);
void fill_sample(ardop::sim_clock_t* msg);
void fill_sample(ardop::sim_command_t* msg);
void fill_sample(ardop::sim_ground_truth_t* msg);
void fill_sample(ardop::sim_sync_t* msg);

// A catalogue type, type-erased so programs can loop over all of them.
struct SampleType {
  std::string name;              // "joint_state_t", as the .lcm file is named
  uint64_t fingerprint = 0;      // the generated getHash()
  std::vector<uint8_t> encoded;  // the sample, encoded by the generated code
  // Decodes data with the generated code; true only if it consumed every
  // byte, and then *reencoded holds the decoded message encoded again.
  std::function<bool(const uint8_t* data, size_t size, std::vector<uint8_t>* reencoded)>
      decode_and_reencode;
};

// Every type of the catalogue, in the order of the .lcm file names.
const std::vector<SampleType>& catalogue_samples();
const SampleType* find_sample(const std::string& name);

template <class Msg>
std::vector<uint8_t> encode(const Msg& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace ardop::testing
