// The sample of every catalogue type: values chosen so that a swapped,
// truncated or mis-signed field shows (distinct, negative, fractional values;
// ragged string lengths; several points in the nested trajectory).
#include "sample_messages.hpp"

namespace ardop::testing {
namespace {

constexpr int64_t kSampleUtime = 1765640000123456;  // µs, a fixed instant

std::vector<double> ramp(size_t n, double start, double step) {
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = start + step * static_cast<double>(i);
  return out;
}

template <class Msg>
SampleType make_sample_type(const std::string& name) {
  Msg msg;
  fill_sample(&msg);
  SampleType type;
  type.name = name;
  type.fingerprint = static_cast<uint64_t>(Msg::getHash());
  type.encoded = encode(msg);
  type.decode_and_reencode = [](const uint8_t* data, size_t size, std::vector<uint8_t>* reencoded) {
    Msg decoded;
    if (decoded.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) return false;
    *reencoded = encode(decoded);
    return true;
  };
  return type;
}

}  // namespace

void fill_sample(ardop::arm_request_t* msg) {
  msg->utime = kSampleUtime;
  msg->arm = 1;
  msg->source = "ardop-teleop";
}

void fill_sample(ardop::camera_info_t* msg) {
  msg->utime = kSampleUtime + 1;
  msg->frame = "kinect_optical";
  msg->width = 640;
  msg->height = 480;
  msg->fx = 525.5;
  msg->fy = 524.25;
  msg->cx = 319.75;
  msg->cy = 239.125;
  msg->distortion_model = "plumb_bob";
  msg->distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
  msg->num_distortion = static_cast<int32_t>(msg->distortion.size());
  msg->depth_min = 0.5;
  msg->depth_max = 4.5;
}

void fill_sample(ardop::controller_status_t* msg) {
  msg->utime = kSampleUtime + 2;
  msg->mode = ardop::controller_status_t::MODE_FOLLOWING;
  msg->armed = 1;
  msg->estop_engaged = 0;
  msg->faults =
      ardop::controller_status_t::FAULT_SERIAL_LINK | ardop::controller_status_t::FAULT_LIMIT;
  msg->fault_text = "left_s1 at its upper limit";
  msg->trajectory_id = 42;
  msg->trajectory_progress = 0.375;
  msg->trajectories_accepted = 17;
  msg->trajectories_rejected = 4;
  msg->targets_accepted = 250;
  msg->targets_rejected = 1;
  msg->last_reject = ardop::controller_status_t::REJECT_START_TOO_FAR;
  msg->commands_limited = 12;
  msg->period_target_s = 0.01;
  msg->period_mean_s = 0.0100125;
  msg->period_max_s = 0.0142;
  msg->period_jitter_p50_us = 12.25;
  msg->period_jitter_p99_us = 85.5;
  msg->period_jitter_max_us = 4200.0;
  msg->run_time_max_s = 0.0009;
  msg->ticks = 123456789;
  msg->overruns = 3;
  msg->link_state = ardop::controller_status_t::LINK_DEGRADED;
  msg->frames_sent = 98765;
  msg->frames_received = 98760;
  msg->frame_errors = 2;
  msg->link_timeouts = 3;
  msg->reconnects = 1;
  msg->nacks = 0;
  msg->board_watchdog_trips = 2;
  msg->board_clamped = 5;
  msg->round_trip_s = 0.0031;
  msg->tick_to_wire_p99_us = 310.0;
  msg->target_to_wire_s = 0.0084;
  msg->supply_voltage = 6.05;
}

void fill_sample(ardop::detections_t* msg) {
  msg->utime = kSampleUtime + 3;
  msg->image_sequence = 1017;
  msg->frame = "base";
  msg->class_name = {"ball", "cup", "token_x"};
  msg->num_detections = static_cast<int32_t>(msg->class_name.size());
  msg->confidence = {0.97f, 0.5f, 0.125f};
  msg->bbox = {{10, 20, 30, 40}, {-5, 0, 640, 480}, {300, 200, 12, 13}};
  msg->position = {{0.4, 0.1, -0.3}, {0.35, -0.2, -0.31}, {0.5, 0.0, -0.45}};
  msg->covariance.clear();
  for (int i = 0; i < msg->num_detections; ++i)
    msg->covariance.push_back(ramp(9, 1e-4 * (i + 1), 1e-6));
  msg->size = {{0.06, 0.06, 0.06}, {0.07, 0.07, 0}, {0.03, 0.03, 0}};
  msg->cell = {-1, -1, 4};
  msg->board_found = true;
  msg->board_complete = true;
  for (int i = 0; i < 9; ++i) msg->board_cells[i] = static_cast<int8_t>(i % 3);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j) msg->board_corners[i][j] = 0.1 * i - 0.01 * j;
}

void fill_sample(ardop::controller_trace_t* msg) {
  msg->utime = kSampleUtime + 40;
  msg->sequence = 1234;
  msg->event = ardop::controller_trace_t::EVENT_FRAME_SENT;
  msg->link_up = 1;
  msg->frame_type = 0x02;
  msg->frame_seq = 200;
  msg->payload = {0x10, 0x0b, 0x00, 0xff};
  msg->payload_size = static_cast<int16_t>(msg->payload.size());
  msg->input_channel = "ARDOP_TRAJECTORY";
  msg->input_utime = kSampleUtime + 39;
}

void fill_sample(ardop::estop_t* msg) {
  msg->utime = kSampleUtime + 4;
  msg->engaged = 1;
  msg->source = "ardop-spy";
  msg->reason = "operator pressed the stop key";
}

void fill_sample(ardop::heartbeat_t* msg) {
  msg->utime = kSampleUtime + 5;
  msg->process = "ardop-motion";
  msg->hostname = "ardop-laptop";
  msg->pid = 4242;
  msg->state = ardop::heartbeat_t::STATE_DEGRADED;
  msg->status_text = "no joint state for 0.5 s";
  msg->uptime_s = 3600.25;
  msg->channel = {"ARDOP_JOINT_STATE", "ARDOP_IK_REQUEST", "ARDOP_PLAN_REQUEST"};
  msg->num_channels = static_cast<int32_t>(msg->channel.size());
  msg->received = {360000, 12, 7};
  msg->decode_errors = {0, 1, 0};
  msg->dropped = {15, 0, 2};
  msg->published = {0, 0, 3};
  msg->kernel_drops = 37;
}

void fill_sample(ardop::ik_request_t* msg) {
  msg->utime = kSampleUtime + 6;
  msg->request_id = 9001;
  msg->arm = ardop::ik_request_t::ARM_RIGHT;
  msg->goal_type = ardop::ik_request_t::GOAL_POSITION_APPROACH;
  const double position[3] = {0.3, -0.38, -0.6};
  const double orientation[4] = {0.7071, 0.0, 0.7071, 0.0};
  const double approach[3] = {0.0, 0.0, -1.0};
  const double seed[6] = {0.1, -0.2, 0.3, -0.4, 0.5, -0.6};
  std::copy(position, position + 3, msg->position);
  std::copy(orientation, orientation + 4, msg->orientation);
  std::copy(approach, approach + 3, msg->approach);
  msg->use_seed = 1;
  std::copy(seed, seed + 6, msg->seed);
  msg->all_solutions = 1;
}

void fill_sample(ardop::ik_response_t* msg) {
  msg->utime = kSampleUtime + 7;
  msg->request_id = 9001;
  msg->error_code = ardop::ik_response_t::JOINT_LIMITS;
  msg->error_message = "s2 outside [-1.57, 1.57] on 2 of 4 branches";
  msg->solutions = {ramp(6, 0.1, 0.05), ramp(6, -0.3, 0.1)};
  msg->num_solutions = static_cast<int32_t>(msg->solutions.size());
  msg->solve_time_s = 0.00012;
}

void fill_sample(ardop::image_t* msg) {
  msg->utime = kSampleUtime + 8;
  msg->sequence = 1017;
  msg->frame = "kinect_optical";
  msg->width = 200;
  msg->height = 120;
  msg->row_stride = 200 * 3;
  msg->pixel_format = ardop::image_t::FORMAT_RGB8;
  msg->compression = ardop::image_t::COMPRESSION_NONE;
  // Larger than one UDP datagram, so LCM's fragmentation is exercised too.
  msg->data.resize(static_cast<size_t>(msg->row_stride * msg->height));
  for (size_t i = 0; i < msg->data.size(); ++i)
    msg->data[i] = static_cast<uint8_t>((i * 7 + 3) % 251);
  msg->size = static_cast<int32_t>(msg->data.size());
}

void fill_sample(ardop::joint_state_t* msg) {
  msg->utime = kSampleUtime + 9;
  msg->name = {"left_s0", "left_s1", "left_s2", "head_pan"};
  msg->num_joints = static_cast<int32_t>(msg->name.size());
  msg->position = {0.5, -1.25, 0.0625, 3.0};
  msg->velocity = {0.01, -0.02, 0.0, 1.5};
  msg->effort = {0.0, 0.35, -0.7, 0.0};
}

void fill_sample(ardop::joint_target_t* msg) {
  msg->utime = kSampleUtime + 10;
  msg->name = {"head_pan", "head_tilt"};
  msg->num_joints = static_cast<int32_t>(msg->name.size());
  msg->position = {-0.5, 0.25};
  msg->max_velocity = {0.0, 1.2};
}

void fill_sample(ardop::joint_trajectory_t* msg) {
  msg->utime = kSampleUtime + 11;
  msg->trajectory_id = 77;
  msg->start_utime = kSampleUtime + 500000;
  msg->joint_names = {"right_s0", "right_s1", "right_s2"};
  msg->num_joints = static_cast<int32_t>(msg->joint_names.size());
  msg->time_from_start = {0.0, 0.4, 0.9, 1.5};
  msg->num_points = static_cast<int32_t>(msg->time_from_start.size());
  msg->positions.clear();
  msg->velocities.clear();
  for (int p = 0; p < msg->num_points; ++p) {
    msg->positions.push_back(ramp(3, -0.5 + 0.25 * p, 0.125));
    msg->velocities.push_back(ramp(3, 0.1 * p, -0.05));
  }
}

void fill_sample(ardop::octomap_t* msg) {
  msg->utime = kSampleUtime + 12;
  msg->frame = "base";
  msg->resolution = 0.02;
  msg->binary = 1;
  msg->num_occupied = 1234;
  const std::string header = "# Octomap OcTree binary file\nid OcTree\nres 0.02\n";
  msg->data.assign(header.begin(), header.end());
  for (int i = 0; i < 300; ++i) msg->data.push_back(static_cast<uint8_t>(255 - i % 256));
  msg->size = static_cast<int32_t>(msg->data.size());
}

void fill_sample(ardop::plan_request_t* msg) {
  msg->utime = kSampleUtime + 13;
  msg->request_id = 314;
  msg->arm = ardop::plan_request_t::ARM_LEFT;
  msg->goal_type = ardop::plan_request_t::GOAL_CARTESIAN_LINE;
  const std::vector<double> joint_goal = ramp(6, -0.75, 0.3);
  std::copy(joint_goal.begin(), joint_goal.end(), msg->joint_goal);
  const double position[3] = {0.35, 0.38, -0.55};
  const double orientation[4] = {1.0, 0.0, 0.0, 0.0};
  const double approach[3] = {0.0, 1.0, 0.0};
  std::copy(position, position + 3, msg->position);
  std::copy(orientation, orientation + 4, msg->orientation);
  std::copy(approach, approach + 3, msg->approach);
  msg->use_start = 1;
  const std::vector<double> start = ramp(6, 0.05, -0.02);
  std::copy(start.begin(), start.end(), msg->start);
  msg->avoid_obstacles = 1;
  msg->execute = 0;
  msg->time_budget_s = 0.25;
  msg->velocity_scale = 0.6;
  msg->num_allowed = 1;
  msg->allowed_names = {"ball and the table under it"};
  msg->allowed_min = {{0.30, 0.15, -0.84}};
  msg->allowed_max = {{0.40, 0.25, -0.76}};
  msg->allowed_links = {ardop::plan_request_t::LINK_GRIPPER};
}

void fill_sample(ardop::plan_response_t* msg) {
  msg->utime = kSampleUtime + 14;
  msg->request_id = 314;
  msg->error_code = ardop::plan_response_t::OK;
  msg->error_message = "";
  msg->planning_time_s = 0.083;
  msg->path_length_rad = 2.75;
  msg->duration_s = 1.5;
  msg->executed = 1;
  fill_sample(&msg->trajectory);
}

void fill_sample(ardop::robot_description_t* msg) {
  msg->utime = kSampleUtime + 15;
  msg->process = "ardop-controller";
  msg->source_path = "/opt/ardop/config/ardop.yaml";
  msg->yaml_text = "robot: ardop\narm:\n  L1_m: 0.20\n  L2_m: 0.22\n";
}

void fill_sample(ardop::sim_ground_truth_t* msg) {
  msg->utime = kSampleUtime + 16;
  msg->sim_time_s = 12.5;
  msg->object_name = {"ball", "cup"};
  msg->num_objects = static_cast<int32_t>(msg->object_name.size());
  msg->object_position = {{0.4, 0.05, -0.62}, {0.45, -0.1, -0.6}};
  msg->object_orientation = {{1.0, 0.0, 0.0, 0.0}, {0.9239, 0.0, 0.0, 0.3827}};
  msg->joint_name = {"left_s0", "right_s0", "head_tilt"};
  msg->num_joints = static_cast<int32_t>(msg->joint_name.size());
  msg->joint_position = {0.125, -0.25, 0.5};
}

void fill_sample(ardop::sim_clock_t* msg) {
  msg->utime = kSampleUtime + 17;
  msg->step = 12500;
  msg->lockstep = true;
  msg->real_time_factor = 7.25;
}

void fill_sample(ardop::sim_command_t* msg) {
  msg->utime = kSampleUtime + 19;
  msg->action = ardop::sim_command_t::ACTION_PLACE;
  msg->name = "o_token_3";
  msg->shape = ardop::sim_command_t::SHAPE_CYLINDER;
  msg->size[0] = 0.035;
  msg->size[1] = 0.005;
  msg->size[2] = 0.0;
  msg->mass = 0.01;
  msg->color_rgb[0] = 30;
  msg->color_rgb[1] = 90;
  msg->color_rgb[2] = 200;
  msg->friction = 0.8;
  msg->held = true;
  msg->position[0] = 0.4;
  msg->position[1] = -0.05;
  msg->position[2] = -0.8;
  msg->orientation[0] = 1.0;
  msg->orientation[1] = 0.0;
  msg->orientation[2] = 0.0;
  msg->orientation[3] = 0.0;
}

void fill_sample(ardop::sim_sync_t* msg) {
  msg->utime = kSampleUtime + 18;
  msg->process = "ardop-controller";
  msg->pid = 4242;
  msg->done_utime = kSampleUtime + 18;
  msg->next_deadline_utime = kSampleUtime + 10018;
}

const std::vector<SampleType>& catalogue_samples() {
  static const std::vector<SampleType> samples = [] {
    std::vector<SampleType> out;
#define ARDOP_SAMPLE_TYPE(type) out.push_back(make_sample_type<ardop::type>(#type));
    ARDOP_FOR_EACH_CATALOGUE_TYPE(ARDOP_SAMPLE_TYPE)
#undef ARDOP_SAMPLE_TYPE
    return out;
  }();
  return samples;
}

const SampleType* find_sample(const std::string& name) {
  for (const SampleType& sample : catalogue_samples()) {
    if (sample.name == name) return &sample;
  }
  return nullptr;
}

}  // namespace ardop::testing
