// ODE implementation of the simulated world (see world.hpp for the model).
// Bodies carry the DH frame of their link; every number of the robot comes
// from the description, the only constants here are ODE's solver settings.
#include "ardop/sim/world.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "ardop/motion/kinematics.hpp"

namespace ardop::sim {
namespace {

// Solver and contact settings: stiff enough that a 0.2 kg ball does not sink
// visibly into the fingers or the table at 1 kHz, soft enough to stay stable.
constexpr double kGlobalErp = 0.2;
constexpr double kGlobalCfm = 1e-7;
constexpr double kContactErp = 0.3;
constexpr double kContactCfm = 1e-6;
constexpr double kSurfaceLayer_m = 0.0005;
// Fastest a contact may push bodies apart to undo a penetration, m/s. ODE's
// default is unbounded, so a deep penetration (a ball squeezed against a cup's
// rim by a closing gripper) could launch a light object; bounded, it is undone
// over a few steps. A ball dropped 5 cm lands at 1 m/s, so ordinary contacts
// do not reach the limit.
constexpr double kMaxCorrectingVel_m_s = 1.0;
constexpr int kMaxContactsPerPair = 4;
// Gear friction of an unpowered (limp) servo, N·m (a hobby servo back-drives easily).
constexpr double kLimpFriction_nm = 0.02;
// Finger mass as a share of the gripper mass (the rest is the palm and servo).
constexpr double kFingerMassShare = 0.1;
// Servo bodies as inertia boxes (m): a 35 kg·cm servo is about 4 x 2 x 4 cm.
constexpr double kServoBox_m = 0.04;
// Opening of the gripper command past the grasp gap that releases a grasp, m.
constexpr double kReleaseMargin_m = 0.002;
// Closing command below the current gap that counts as squeezing, m.
constexpr double kSqueezeMargin_m = 0.001;
// Sleep of resting objects (ODE auto-disable): an object whose speeds, averaged
// over kSleepSamples steps, stay below these for kSleepSteps steps (50 ms at
// 1 kHz) sleeps. Tight enough that a ball rolling at 2 mm/s keeps rolling.
constexpr double kSleepLinear_m_s = 0.002;
constexpr double kSleepAngular_rad_s = 0.02;
constexpr int kSleepSamples = 10;
constexpr int kSleepSteps = 50;

enum Category : unsigned long { kCatRobot = 1, kCatBody = 2, kCatObject = 4, kCatHead = 8 };
// Arm links and fingers touch objects, the body, the head and each other.
constexpr unsigned long kRobotCollides = kCatObject | kCatBody | kCatHead | kCatRobot;

enum class Role { kRobotLink, kFinger, kFixedBody, kObject, kCamera };

struct Object;

struct GeomInfo {
  Role role;
  int arm = -1;     // arm index for robot links and fingers
  int finger = -1;  // 0 or 1 for fingers
  Object* object = nullptr;
  std::array<uint8_t, 3> color;
  int part = -1;     // robot parts: index in robot_geoms (self-collision pairs)
  std::string name;  // robot parts: e.g. "left_forearm", "upper_base"
};

struct Object {
  ObjectSpec spec;
  dBodyID body = nullptr;  // nullptr: fixed
  std::vector<dGeomID> geoms;
  std::vector<Eigen::Isometry3d> part_in_object;
  std::vector<std::unique_ptr<GeomInfo>> infos;
};

struct JointServo {
  enum class Kind { kArm, kGripper, kHead } kind;
  int arm = -1;    // arm index (arm joints and grippers)
  int index = -1;  // joint number within the arm (0..5) or head (0..1)
  dJointID hinge = nullptr;
  ServoModel servo{};
  double target_rad = 0.0;
  bool limp = true;  // no pulse yet: a hobby servo without a signal does not hold
  double min_rad = 0.0, max_rad = 0.0;  // servo's mechanical range (pulse range)
};

struct Arm {
  std::array<dBodyID, kArmJointCount> link{};
  std::array<Eigen::Isometry3d, kArmJointCount> frame_in_body;  // DH frame k+1 in body k
  Eigen::Isometry3d base_from_arm;
  std::array<dBodyID, 2> finger{};
  std::array<dJointID, 2> slider{};
  double grip_max_rad = 1.0;  // gripper joint upper limit (fully open)
  // Grasp constraint.
  std::array<Object*, 2> touching{};  // object each finger touched this step
  dJointID weld = nullptr;
  Object* grasped = nullptr;
  double grasp_gap_m = 0.0;
};

void to_ode(const Eigen::Matrix3d& m, dMatrix3 r) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i * 4 + j] = m(i, j);
    r[i * 4 + 3] = 0.0;
  }
}

Eigen::Matrix3d from_ode(const dReal* r) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m(i, j) = r[i * 4 + j];
  }
  return m;
}

Eigen::Isometry3d body_pose(dBodyID body) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = from_ode(dBodyGetRotation(body));
  const dReal* p = dBodyGetPosition(body);
  pose.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return pose;
}

Eigen::Isometry3d geom_pose(dGeomID geom) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = from_ode(dGeomGetRotation(geom));
  const dReal* p = dGeomGetPosition(geom);
  pose.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return pose;
}

// Rotation taking local z onto direction (unit).
Eigen::Matrix3d z_onto(const Eigen::Vector3d& direction) {
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), direction).toRotationMatrix();
}

// Mass accumulation in a body's local coordinates.
class MassBuilder {
 public:
  MassBuilder() { dMassSetZero(&total_); }
  void add_point(double mass, const Eigen::Vector3d& at, double box_m = kServoBox_m) {
    if (mass <= 0.0) return;
    dMass m;
    dMassSetBoxTotal(&m, mass, box_m, box_m, box_m);
    dMassTranslate(&m, at.x(), at.y(), at.z());
    dMassAdd(&total_, &m);
  }
  void add_rod(double mass, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
    const double length = (b - a).norm();
    if (mass <= 0.0 || length < 1e-9) return;
    dMass m;
    dMassSetCylinderTotal(&m, mass, 3, radius, length);
    dMatrix3 r;
    to_ode(z_onto((b - a) / length), r);
    dMassRotate(&m, r);
    const Eigen::Vector3d mid = 0.5 * (a + b);
    dMassTranslate(&m, mid.x(), mid.y(), mid.z());
    dMassAdd(&total_, &m);
  }
  // Centres the mass on its centre of mass; returns that centre (local).
  Eigen::Vector3d centre(dMass* out) {
    *out = total_;
    const Eigen::Vector3d c(total_.c[0], total_.c[1], total_.c[2]);
    dMassTranslate(out, -c.x(), -c.y(), -c.z());
    return c;
  }

 private:
  dMass total_;
};

}  // namespace

const char* to_string(ObjectResult result) {
  switch (result) {
    case ObjectResult::kOk:
      return "ok";
    case ObjectResult::kDuplicateName:
      return "an object of that name exists";
    case ObjectResult::kUnknownName:
      return "no object of that name";
    case ObjectResult::kBadSpec:
      return "bad object: sizes must be positive and finite, mass >= 0, pose finite";
  }
  return "?";
}

struct World::Impl {
  dWorldID world = nullptr;
  dSpaceID space = nullptr;
  dJointGroupID contacts = nullptr;
  std::array<Arm, kArmCount> arms;
  std::array<dBodyID, kHeadJointCount> head{};
  std::array<Eigen::Isometry3d, kHeadJointCount> head_frame_in_body;
  std::vector<JointServo> joints;                // by joint id
  std::vector<std::unique_ptr<Object>> objects;  // insertion order (determinism)
  std::vector<dGeomID> robot_geoms;              // drawn robot parts, in creation order
  bool sleep_resting_objects = true;
  std::vector<std::unique_ptr<GeomInfo>> robot_infos;
  // Self-collision: 1 where robot parts i and j (robot_geoms) collide, n x n.
  std::vector<uint8_t> self_pairs;
  std::vector<dBodyID> world_mounted;  // bodies hinged to the fixed body (S0 links, head pan)
  std::vector<std::pair<int, int>> self_contacts;  // robot part pairs in contact this step
  double finger_gain = 0.0, finger_speed = 0.0, finger_force = 0.0, open_gap = 0.0;

  GeomInfo* info(const std::string& name, Role role, std::array<uint8_t, 3> color, int arm = -1,
                 int finger = -1) {
    robot_infos.push_back(
        std::make_unique<GeomInfo>(GeomInfo{role, arm, finger, nullptr, color, -1, name}));
    return robot_infos.back().get();
  }

  void attach_geom(dGeomID geom, dBodyID body, const Eigen::Isometry3d& body_pose_world,
                   const Eigen::Isometry3d& geom_world, GeomInfo* gi, unsigned long category,
                   unsigned long collide) {
    gi->part = static_cast<int>(robot_geoms.size());
    dGeomSetData(geom, gi);
    dGeomSetCategoryBits(geom, category);
    dGeomSetCollideBits(geom, collide);
    if (body != nullptr) {
      dGeomSetBody(geom, body);
      const Eigen::Isometry3d local = body_pose_world.inverse() * geom_world;
      dGeomSetOffsetPosition(geom, local.translation().x(), local.translation().y(),
                             local.translation().z());
      dMatrix3 r;
      to_ode(local.linear(), r);
      dGeomSetOffsetRotation(geom, r);
    } else {
      dGeomSetPosition(geom, geom_world.translation().x(), geom_world.translation().y(),
                       geom_world.translation().z());
      dMatrix3 r;
      to_ode(geom_world.linear(), r);
      dGeomSetRotation(geom, r);
    }
    robot_geoms.push_back(geom);
  }

  // A capsule from a to b (world) on body.
  void capsule(dBodyID body, const Eigen::Isometry3d& body_world, const Eigen::Vector3d& a,
               const Eigen::Vector3d& b, double radius, GeomInfo* gi, unsigned long category,
               unsigned long collide) {
    const double length = (b - a).norm();
    if (length < 1e-9) return;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = z_onto((b - a) / length);
    pose.translation() = 0.5 * (a + b);
    attach_geom(dCreateCapsule(space, radius, length), body, body_world, pose, gi, category,
                collide);
  }

  dBodyID make_body(const Eigen::Isometry3d& frame_world, MassBuilder& mass,
                    Eigen::Isometry3d* frame_in_body) {
    dMass m;
    const Eigen::Vector3d com_local = mass.centre(&m);
    dBodyID body = dBodyCreate(world);
    dBodySetMass(body, &m);
    const Eigen::Vector3d com_world = frame_world * com_local;
    dBodySetPosition(body, com_world.x(), com_world.y(), com_world.z());
    dMatrix3 r;
    to_ode(frame_world.linear(), r);
    dBodySetRotation(body, r);
    *frame_in_body = Eigen::Isometry3d::Identity();
    frame_in_body->translation() = -com_local;
    return body;
  }

  static void near_callback(void* data, dGeomID a, dGeomID b) {
    static_cast<Impl*>(data)->collide(a, b);
  }

  void collide(dGeomID a, dGeomID b) {
    const auto* ia = static_cast<const GeomInfo*>(dGeomGetData(a));
    const auto* ib = static_cast<const GeomInfo*>(dGeomGetData(b));
    if (ia == nullptr || ib == nullptr) return;
    dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
    if (ba == nullptr && bb == nullptr) return;
    if (ba != nullptr && ba == bb) return;
    if (ia->role != Role::kObject && ib->role != Role::kObject &&
        !self_pairs[ia->part * robot_geoms.size() + ib->part]) {
      return;  // robot parts that are neighbours (or both fixed)
    }
    // A welded object does not collide with the gripper arm that holds it.
    for (int k = 0; k < 2; ++k) {
      const GeomInfo* robot = k == 0 ? ia : ib;
      const GeomInfo* other = k == 0 ? ib : ia;
      if ((robot->role == Role::kRobotLink || robot->role == Role::kFinger) &&
          other->object != nullptr && arms[robot->arm].grasped == other->object) {
        return;
      }
    }
    dContact contact[kMaxContactsPerPair];
    const int n = dCollide(a, b, kMaxContactsPerPair, &contact[0].geom, sizeof(dContact));
    if (n <= 0) return;
    if (ia->role != Role::kObject && ib->role != Role::kObject)
      self_contacts.emplace_back(std::min(ia->part, ib->part), std::max(ia->part, ib->part));
    for (int k = 0; k < 2; ++k) {
      const GeomInfo* finger = k == 0 ? ia : ib;
      const GeomInfo* other = k == 0 ? ib : ia;
      if (finger->role == Role::kFinger && other->object != nullptr &&
          other->object->body != nullptr) {  // a held (kinematic) object counts: it has a body
        arms[finger->arm].touching[finger->finger] = other->object;
      }
    }
    // A held object (kinematic) only gets contacts with movable bodies.
    const bool a_moves = ba != nullptr && !dBodyIsKinematic(ba);
    const bool b_moves = bb != nullptr && !dBodyIsKinematic(bb);
    if (!a_moves && !b_moves) return;
    const double mu_a = ia->object != nullptr ? ia->object->spec.friction : 1.0;
    const double mu_b = ib->object != nullptr ? ib->object->spec.friction : 1.0;
    for (int i = 0; i < n; ++i) {
      contact[i].surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
      contact[i].surface.mu = std::sqrt(mu_a * mu_b);
      contact[i].surface.soft_erp = kContactErp;
      contact[i].surface.soft_cfm = kContactCfm;
      dJointID joint = dJointCreateContact(world, contacts, &contact[i]);
      dJointAttach(joint, ba, bb);
    }
  }

  // Which robot parts collide with each other: every pair except (as MoveIt's
  // setup assistant disables them) parts on one body or on adjacent bodies
  // (joined by a joint, directly or through shapeless wrist links) or hinged to the fixed body (the
  // shoulder brackets on the shoulder bar), parts that touch in the home pose the world is built in
  // (the forearm and the wrist block), the two fingers of one gripper (their slider stops keep them
  // apart) and two fixed parts. So an arm stops against the other arm, the body or the head instead
  // of passing through. Bodies joined by a joint, directly or through bodies that carry no shape
  // (the wrist links S4 and S5: forearm and gripper are neighbours).
  bool adjacent(dBodyID from, dBodyID to) const {
    std::vector<dBodyID> stack{from}, seen{from};
    while (!stack.empty()) {
      dBodyID b = stack.back();
      stack.pop_back();
      for (int k = 0; k < dBodyGetNumJoints(b); ++k) {
        dJointID joint = dBodyGetJoint(b, k);
        for (int end = 0; end < 2; ++end) {
          dBodyID next = dJointGetBody(joint, end);
          if (next == nullptr || std::find(seen.begin(), seen.end(), next) != seen.end()) continue;
          if (next == to) return true;
          seen.push_back(next);
          if (dBodyGetFirstGeom(next) == nullptr) stack.push_back(next);
        }
      }
    }
    return false;
  }

  void build_self_pairs() {
    const size_t n = robot_geoms.size();
    self_pairs.assign(n * n, 0);
    auto mounted = [&](dBodyID b) {
      return std::find(world_mounted.begin(), world_mounted.end(), b) != world_mounted.end();
    };
    for (size_t i = 0; i < n; ++i) {
      for (size_t j = i + 1; j < n; ++j) {
        dGeomID gi = robot_geoms[i], gj = robot_geoms[j];
        dBodyID bi = dGeomGetBody(gi), bj = dGeomGetBody(gj);
        if (bi == bj) continue;  // same body, or both fixed
        if (bi != nullptr && bj != nullptr && adjacent(bi, bj)) continue;
        if ((bi == nullptr && mounted(bj)) || (bj == nullptr && mounted(bi))) continue;
        const auto* ii = static_cast<const GeomInfo*>(dGeomGetData(gi));
        const auto* ij = static_cast<const GeomInfo*>(dGeomGetData(gj));
        // The fingers of one gripper: their sliders' stops keep them apart.
        if (ii->role == Role::kFinger && ij->role == Role::kFinger && ii->arm == ij->arm) continue;
        dContactGeom contact;
        if (dCollide(gi, gj, 1, &contact, sizeof(dContactGeom)) > 0) continue;
        self_pairs[i * n + j] = self_pairs[j * n + i] = 1;
      }
    }
  }

  // Wakes every sleeping object: the world changed under them (an object added,
  // moved or removed, e.g. the table they rest on).
  void wake_objects() {
    for (const auto& object : objects) {
      if (object->body != nullptr) dBodyEnable(object->body);
    }
  }
};

World::World(const RobotDescription& robot, const WorldOptions& options)
    : robot_(robot), options_(options), impl_(std::make_unique<Impl>()) {
  if (!(options.step_s > 0.0 && options.step_s <= 0.01)) {
    throw DescriptionError("physics step must be in (0, 0.01] s");
  }
  dInitODE2(0);
  Impl& w = *impl_;
  w.world = dWorldCreate();
  dWorldSetGravity(w.world, 0, 0, -options.gravity_m_s2);
  dWorldSetERP(w.world, kGlobalErp);
  dWorldSetCFM(w.world, kGlobalCfm);
  dWorldSetContactSurfaceLayer(w.world, kSurfaceLayer_m);
  dWorldSetContactMaxCorrectingVel(w.world, kMaxCorrectingVel_m_s);
  // A simple space: its pair tests cost less than hashing ~60 geoms every step
  // (callgrind: 43k instead of 196k instructions per step).
  w.space = dSimpleSpaceCreate(nullptr);
  w.contacts = dJointGroupCreate(0);
  w.sleep_resting_objects = options.sleep_resting_objects;

  const Dynamics& dyn = robot.dynamics;
  const CollisionDescription& shapes = robot.collision;
  const GripperDescription& grip = robot.gripper;
  const double K = dyn.link_mass_per_length;
  const std::array<uint8_t, 3> aluminium{185, 188, 192}, dark{45, 45, 50}, base_grey{90, 90, 100};

  w.joints.resize(robot.joints.size());
  for (size_t id = 0; id < robot.joints.size(); ++id) {
    JointServo& js = w.joints[id];
    js.servo = servo_model_for(robot, static_cast<int>(id));
    const ServoCalibration& cal = robot.joints[id].servo;
    const double a = cal.position_rad(cal.min_us), b = cal.position_rad(cal.max_us);
    js.min_rad = std::min(a, b);
    js.max_rad = std::max(a, b);
  }

  // Fixed body parts.
  for (const BoxShape& box : shapes.body_boxes) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = box.center;
    w.attach_geom(dCreateBox(w.space, box.size.x(), box.size.y(), box.size.z()), nullptr, pose,
                  pose, w.info(box.name, Role::kFixedBody, base_grey), kCatBody,
                  kCatObject | kCatRobot);
  }
  for (const CapsuleShape& cap : shapes.body_capsules) {
    w.capsule(nullptr, Eigen::Isometry3d::Identity(), cap.a, cap.b, cap.radius,
              w.info(cap.name, Role::kFixedBody, aluminium), kCatBody, kCatObject | kCatRobot);
  }

  // Arms, built at q = 0.
  for (int a = 0; a < kArmCount; ++a) {
    const ArmSide side = static_cast<ArmSide>(a);
    const ArmDescription& desc = robot.arm(side);
    Arm& arm = w.arms[a];
    arm.base_from_arm = desc.base_from_arm;
    motion::ArmKinematics kin(robot, side);
    motion::ArmFrames f;
    kin.frames(motion::JointVector::Zero(), f);
    const auto& F = f.base_from_frame;
    auto o = [&](int k) -> Eigen::Vector3d { return F[k].translation(); };
    const double m = dyn.servo_mass;
    dBodyID parent = nullptr;
    for (int k = 1; k <= kArmJointCount; ++k) {
      const Eigen::Isometry3d to_local = F[k].inverse();
      MassBuilder mass;
      switch (k) {
        case 1:  // shoulder bracket (L0) carrying the S1 motors
          mass.add_rod(K * (o(1) - o(0)).norm(), to_local * o(0), to_local * o(1),
                       shapes.shoulder_radius);
          mass.add_point(m * robot.joints[desc.joint_ids[1]].stall_torque_motors, to_local * o(1));
          break;
        case 2:  // upper arm (L1) with S2 at the elbow (eq. 1)
          mass.add_rod(K * (o(2) - o(1)).norm(), to_local * o(1), to_local * o(2),
                       shapes.upper_arm_radius);
          mass.add_point(m, to_local * o(2));
          break;
        case 3:  // forearm (L2) with S3 at the wrist (eq. 1: 3 m at the wrist)
          mass.add_rod(K * (o(4) - o(3)).norm(), to_local * o(3), to_local * o(4),
                       shapes.forearm_radius);
          mass.add_point(m, to_local * o(4));
          break;
        case 4:  // S4 at the wrist
        case 5:  // S5 at the wrist
          mass.add_point(m, to_local * o(k));
          break;
        case 6:  // the gripper's palm and servo, between the wrist and the grasp point
          mass.add_point(grip.mass * (1.0 - 2 * kFingerMassShare),
                         to_local * (0.5 * (o(5) + o(6))));
          break;
      }
      dBodyID body = w.make_body(F[k], mass, &arm.frame_in_body[k - 1]);
      arm.link[k - 1] = body;
      const Eigen::Isometry3d body_world = body_pose(body);
      const std::string side_name = side == ArmSide::kLeft ? "left_" : "right_";
      static const char* const kLinkNames[] = {"shoulder", "upper_arm", "forearm"};
      GeomInfo* gi =
          k <= 3 ? w.info(side_name + kLinkNames[k - 1], Role::kRobotLink, aluminium, a) : nullptr;
      if (k == 1)
        w.capsule(body, body_world, o(0), o(1), shapes.shoulder_radius, gi, kCatRobot,
                  kRobotCollides);
      if (k == 2)
        w.capsule(body, body_world, o(1), o(2), shapes.upper_arm_radius, gi, kCatRobot,
                  kRobotCollides);
      if (k == 3)
        w.capsule(body, body_world, o(3), o(4), shapes.forearm_radius, gi, kCatRobot,
                  kRobotCollides);
      if (k == 6) {
        // Wrist block from the wrist centre to the palm plate at the finger roots.
        const Eigen::Vector3d z6 = F[6].linear().col(2);
        const double root = shapes.gripper_extension - grip.finger_length;  // along z6 from o6
        const double wrist = -(o(6) - o(5)).norm();
        Eigen::Isometry3d block = F[6];
        block.translation() = o(6) + 0.5 * (root + wrist) * z6;
        const double block_len = std::max(root - wrist, 1e-3);
        w.attach_geom(dCreateBox(w.space, grip.finger_width, grip.finger_width, block_len), body,
                      body_world, block, w.info(side_name + "wrist", Role::kRobotLink, dark, a),
                      kCatRobot, kRobotCollides);
        Eigen::Isometry3d palm = F[6];
        palm.translation() = o(6) + (root - 0.005) * z6;
        w.attach_geom(
            dCreateBox(w.space, grip.finger_width, grip.open_gap + 2 * grip.finger_thickness, 0.01),
            body, body_world, palm, w.info(side_name + "palm", Role::kRobotLink, dark, a),
            kCatRobot, kRobotCollides);
      }
      JointServo& js = w.joints[desc.joint_ids[k - 1]];
      js.kind = JointServo::Kind::kArm;
      js.arm = a;
      js.index = k - 1;
      js.hinge = dJointCreateHinge(w.world, nullptr);
      dJointAttach(js.hinge, body, parent);
      if (parent == nullptr) w.world_mounted.push_back(body);
      const Eigen::Vector3d axis = F[k - 1].linear().col(2);
      dJointSetHingeAnchor(js.hinge, o(k - 1).x(), o(k - 1).y(), o(k - 1).z());
      dJointSetHingeAxis(js.hinge, axis.x(), axis.y(), axis.z());
      dJointSetHingeParam(js.hinge, dParamLoStop, js.min_rad);
      dJointSetHingeParam(js.hinge, dParamHiStop, js.max_rad);
      parent = body;
    }
    // Fingers on sliders along y6, built closed (gap 0).
    const JointDescription& grip_joint = robot.joints[desc.gripper_id];
    arm.grip_max_rad = grip_joint.limits.max_position;
    const Eigen::Vector3d y6 = F[6].linear().col(1), z6 = F[6].linear().col(2);
    for (int fi = 0; fi < 2; ++fi) {
      const double sign = fi == 0 ? 1.0 : -1.0;
      Eigen::Isometry3d pad = F[6];
      pad.translation() = o(6) + sign * 0.5 * grip.finger_thickness * y6 +
                          (shapes.gripper_extension - 0.5 * grip.finger_length) * z6;
      MassBuilder mass;
      mass.add_point(grip.mass * kFingerMassShare, Eigen::Vector3d::Zero(), grip.finger_width);
      Eigen::Isometry3d unused;
      dBodyID finger = w.make_body(pad, mass, &unused);
      arm.finger[fi] = finger;
      w.attach_geom(
          dCreateBox(w.space, grip.finger_width, grip.finger_thickness, grip.finger_length), finger,
          pad, pad,
          w.info((side == ArmSide::kLeft ? "left_finger_" : "right_finger_") + std::to_string(fi),
                 Role::kFinger, dark, a, fi),
          kCatRobot, kRobotCollides);
      dJointID slider = dJointCreateSlider(w.world, nullptr);
      dJointAttach(slider, finger, arm.link[5]);
      dJointSetSliderAxis(slider, sign * y6.x(), sign * y6.y(), sign * y6.z());
      dJointSetSliderParam(slider, dParamLoStop, 0.0);
      dJointSetSliderParam(slider, dParamHiStop, 0.5 * grip.open_gap);
      arm.slider[fi] = slider;
    }
    JointServo& gs = w.joints[desc.gripper_id];
    gs.kind = JointServo::Kind::kGripper;
    gs.arm = a;
  }
  // Finger drive: the gripper servo's speed and torque through its horn.
  w.open_gap = grip.open_gap;
  {
    const JointServo& any_grip = w.joints[robot.arm(ArmSide::kLeft).gripper_id];
    const double metres_per_rad = 0.5 * grip.open_gap / w.arms[0].grip_max_rad;
    w.finger_speed = any_grip.servo.max_speed_rad_s * metres_per_rad;
    w.finger_gain = any_grip.servo.position_gain_per_s;
    w.finger_force = any_grip.servo.max_torque_nm / grip.horn_radius;
  }

  // Head: pan body (frame H1) and tilt body (frame H2, the Kinect), built at zero.
  {
    motion::HeadKinematics head(robot);
    const Eigen::Isometry3d h2 = head.base_from_h2(0.0, 0.0);
    const Eigen::Isometry3d h1 =
        motion::dh_transform(robot.head_dh[0], 0.0);  // O_H0 is the base frame
    MassBuilder pan_mass;
    pan_mass.add_point(dyn.servo_mass, h1.inverse() * h2.translation());  // tilt servo
    w.head[0] = w.make_body(h1, pan_mass, &w.head_frame_in_body[0]);
    MassBuilder tilt_mass;
    const BoxShape& kinect = shapes.head_box;
    tilt_mass.add_point(dyn.kinect_mass, kinect.center, kinect.size.minCoeff());
    w.head[1] = w.make_body(h2, tilt_mass, &w.head_frame_in_body[1]);
    Eigen::Isometry3d box_pose = h2;
    box_pose.translation() = h2 * kinect.center;
    w.attach_geom(dCreateBox(w.space, kinect.size.x(), kinect.size.y(), kinect.size.z()), w.head[1],
                  body_pose(w.head[1]), box_pose, w.info(kinect.name, Role::kCamera, dark),
                  kCatHead, kCatRobot);
    const Eigen::Isometry3d frames[2] = {Eigen::Isometry3d::Identity(), h1};
    for (int h = 0; h < kHeadJointCount; ++h) {
      JointServo& js = w.joints[robot.head_joint_ids[h]];
      js.kind = JointServo::Kind::kHead;
      js.index = h;
      js.hinge = dJointCreateHinge(w.world, nullptr);
      dJointAttach(js.hinge, w.head[h], h == 0 ? nullptr : w.head[0]);
      if (h == 0) w.world_mounted.push_back(w.head[0]);
      const Eigen::Vector3d anchor = frames[h].translation(), axis = frames[h].linear().col(2);
      dJointSetHingeAnchor(js.hinge, anchor.x(), anchor.y(), anchor.z());
      dJointSetHingeAxis(js.hinge, axis.x(), axis.y(), axis.z());
      dJointSetHingeParam(js.hinge, dParamLoStop, js.min_rad);
      dJointSetHingeParam(js.hinge, dParamHiStop, js.max_rad);
    }
  }
  w.build_self_pairs();
  if (!options.self_collision) std::fill(w.self_pairs.begin(), w.self_pairs.end(), 0);
}

World::~World() {
  clear_objects();
  dJointGroupDestroy(impl_->contacts);
  dSpaceDestroy(impl_->space);
  dWorldDestroy(impl_->world);
  dCloseODE();
}

void World::set_target_rad(int joint_id, double target_rad) {
  if (joint_id < 0 || joint_id >= static_cast<int>(impl_->joints.size()) ||
      !std::isfinite(target_rad)) {
    return;  // not a joint or not a number: the servo keeps its last command
  }
  JointServo& js = impl_->joints[joint_id];
  js.target_rad = std::clamp(target_rad, js.min_rad, js.max_rad);
  js.limp = false;
}

void World::set_pulse_us(int joint_id, double pulse_us) {
  if (joint_id < 0 || joint_id >= static_cast<int>(impl_->joints.size())) return;
  if (pulse_us <= 0.0) {
    set_limp(joint_id);
    return;
  }
  const ServoCalibration& cal = robot_.joints[joint_id].servo;
  set_target_rad(joint_id, cal.position_rad(std::clamp(pulse_us, cal.min_us, cal.max_us)));
}

void World::set_limp(int joint_id) {
  if (joint_id < 0 || joint_id >= static_cast<int>(impl_->joints.size())) return;
  impl_->joints[joint_id].limp = true;
}

double World::target_rad(int joint_id) const {
  return impl_->joints.at(joint_id).target_rad;
}

double World::finger_gap(ArmSide side) const {
  const Arm& arm = impl_->arms[static_cast<int>(side)];
  return dJointGetSliderPosition(arm.slider[0]) + dJointGetSliderPosition(arm.slider[1]);
}

double World::joint_position(int joint_id) const {
  const JointServo& js = impl_->joints.at(joint_id);
  if (js.kind == JointServo::Kind::kGripper) {
    return finger_gap(static_cast<ArmSide>(js.arm)) / impl_->open_gap *
           impl_->arms[js.arm].grip_max_rad;
  }
  return dJointGetHingeAngle(js.hinge);
}

double World::joint_velocity(int joint_id) const {
  const JointServo& js = impl_->joints.at(joint_id);
  if (js.kind == JointServo::Kind::kGripper) {
    const Arm& arm = impl_->arms[js.arm];
    return (dJointGetSliderPositionRate(arm.slider[0]) +
            dJointGetSliderPositionRate(arm.slider[1])) /
           impl_->open_gap * arm.grip_max_rad;
  }
  return dJointGetHingeAngleRate(js.hinge);
}

Eigen::Isometry3d World::arm_frame(ArmSide side, int k) const {
  const Arm& arm = impl_->arms[static_cast<int>(side)];
  if (k <= 0) return arm.base_from_arm;
  const int i = std::min(k, kArmJointCount) - 1;
  return body_pose(arm.link[i]) * arm.frame_in_body[i];
}

Eigen::Isometry3d World::base_from_camera_optical() const {
  Eigen::Isometry3d h2 = body_pose(impl_->head[1]) * impl_->head_frame_in_body[1];
  Eigen::Isometry3d optical = Eigen::Isometry3d::Identity();
  optical.linear() = robot_.camera.optical_in_h2;
  return h2 * optical;
}

void World::step() {
  Impl& w = *impl_;
  // Servo motors from the current state.
  for (size_t id = 0; id < w.joints.size(); ++id) {
    JointServo& js = w.joints[id];
    if (js.kind == JointServo::Kind::kGripper) {
      Arm& arm = w.arms[js.arm];
      double target_half_gap =
          0.5 * w.open_gap * std::clamp(js.target_rad / arm.grip_max_rad, 0.0, 1.0);
      if (arm.grasped != nullptr)
        target_half_gap = std::max(target_half_gap, 0.5 * arm.grasp_gap_m);
      for (dJointID slider : arm.slider) {
        const double p = dJointGetSliderPosition(slider);
        const double v =
            std::clamp(w.finger_gain * (target_half_gap - p), -w.finger_speed, w.finger_speed);
        dJointSetSliderParam(slider, dParamVel, js.limp ? 0.0 : v);
        dJointSetSliderParam(slider, dParamFMax, js.limp ? kLimpFriction_nm : w.finger_force);
      }
      continue;
    }
    const double angle = dJointGetHingeAngle(js.hinge);
    dJointSetHingeParam(js.hinge, dParamVel,
                        js.limp ? 0.0 : js.servo.commanded_velocity(js.target_rad, angle));
    dJointSetHingeParam(js.hinge, dParamFMax, js.limp ? kLimpFriction_nm : js.servo.max_torque_nm);
  }
  for (Arm& arm : w.arms) arm.touching = {nullptr, nullptr};
  w.self_contacts.clear();
  dSpaceCollide(w.space, &w, &Impl::near_callback);
  // Grasp constraint.
  for (int a = 0; a < kArmCount; ++a) {
    Arm& arm = w.arms[a];
    const JointServo& gs = w.joints[robot_.arm(static_cast<ArmSide>(a)).gripper_id];
    const double gap = finger_gap(static_cast<ArmSide>(a));
    const double target_gap = w.open_gap * std::clamp(gs.target_rad / arm.grip_max_rad, 0.0, 1.0);
    if (arm.grasped == nullptr) {
      if (!gs.limp && arm.touching[0] != nullptr && arm.touching[0] == arm.touching[1] &&
          target_gap < gap - kSqueezeMargin_m) {
        arm.grasped = arm.touching[0];
        arm.grasp_gap_m = gap;
        if (dBodyIsKinematic(arm.grasped->body)) {
          dBodySetDynamic(arm.grasped->body);  // the human lets go once the gripper holds it
          arm.grasped->spec.held = false;
        }
        dBodyEnable(arm.grasped->body);
        arm.weld = dJointCreateFixed(w.world, nullptr);
        dJointAttach(arm.weld, arm.grasped->body, arm.link[5]);
        dJointSetFixed(arm.weld);
      }
    } else if (gs.limp || target_gap > arm.grasp_gap_m + kReleaseMargin_m) {
      dJointDestroy(arm.weld);
      arm.weld = nullptr;
      arm.grasped = nullptr;
    }
  }
  dWorldStep(w.world, options_.step_s);
  dJointGroupEmpty(w.contacts);
  ++steps_;
}

namespace {

bool finite(const Eigen::Isometry3d& pose) {
  return pose.matrix().allFinite() && (pose.linear() * pose.linear().transpose()).isIdentity(1e-6);
}

}  // namespace

ObjectResult World::add_object(const ObjectSpec& spec) {
  Impl& w = *impl_;
  if (has_object(spec.name)) return ObjectResult::kDuplicateName;
  const Eigen::Vector3d& s = spec.size;
  bool sizes_ok = spec.name.size() > 0 && s.allFinite() && std::isfinite(spec.mass_kg) &&
                  spec.mass_kg >= 0.0 && std::isfinite(spec.friction) && spec.friction >= 0.0 &&
                  finite(spec.pose);
  switch (spec.shape) {
    case ShapeKind::kSphere:
      sizes_ok = sizes_ok && s.x() > 0;
      break;
    case ShapeKind::kBox:
      sizes_ok = sizes_ok && s.minCoeff() > 0;
      break;
    case ShapeKind::kCylinder:
    case ShapeKind::kCapsule:
      sizes_ok = sizes_ok && s.x() > 0 && s.y() > 0;
      break;
    case ShapeKind::kCup:
      sizes_ok = sizes_ok && s.x() > 0 && s.y() > 0 && s.z() > 0 && s.z() < s.x() && s.z() < s.y();
      break;
  }
  if (!sizes_ok) return ObjectResult::kBadSpec;

  auto object = std::make_unique<Object>();
  object->spec = spec;
  Object* obj = object.get();
  auto add_part = [&](dGeomID geom, const Eigen::Isometry3d& in_object) {
    obj->geoms.push_back(geom);
    obj->part_in_object.push_back(in_object);
    obj->infos.push_back(std::make_unique<GeomInfo>(
        GeomInfo{Role::kObject, -1, -1, obj, spec.color_rgb, -1, spec.name}));
    dGeomSetData(geom, obj->infos.back().get());
    dGeomSetCategoryBits(geom, kCatObject);
    dGeomSetCollideBits(geom, kCatRobot | kCatBody | kCatObject);
  };
  const Eigen::Isometry3d identity = Eigen::Isometry3d::Identity();
  dMass mass;
  switch (spec.shape) {
    case ShapeKind::kSphere:
      add_part(dCreateSphere(w.space, s.x()), identity);
      dMassSetSphereTotal(&mass, std::max(spec.mass_kg, 1e-6), s.x());
      break;
    case ShapeKind::kBox:
      add_part(dCreateBox(w.space, s.x(), s.y(), s.z()), identity);
      dMassSetBoxTotal(&mass, std::max(spec.mass_kg, 1e-6), s.x(), s.y(), s.z());
      break;
    case ShapeKind::kCylinder:
      add_part(dCreateCylinder(w.space, s.x(), s.y()), identity);
      dMassSetCylinderTotal(&mass, std::max(spec.mass_kg, 1e-6), 3, s.x(), s.y());
      break;
    case ShapeKind::kCapsule:
      add_part(dCreateCapsule(w.space, s.x(), s.y()), identity);
      dMassSetCapsuleTotal(&mass, std::max(spec.mass_kg, 1e-6), 3, s.x(), s.y());
      break;
    case ShapeKind::kCup: {
      // A bottom disc and a ring of wall boxes: open at the top so a ball drops in.
      const double radius = s.x(), height = s.y(), wall = s.z();
      Eigen::Isometry3d bottom = identity;
      bottom.translation().z() = -0.5 * height + 0.5 * wall;
      add_part(dCreateCylinder(w.space, radius, wall), bottom);
      constexpr int kWallSegments = 16;
      const double segment = 2.0 * M_PI * radius / kWallSegments * 1.1;
      for (int i = 0; i < kWallSegments; ++i) {
        const double angle = 2.0 * M_PI * i / kWallSegments;
        Eigen::Isometry3d part = identity;
        part.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        // The walls stand on the bottom disc, so only the disc touches the table
        // (a few contacts instead of four per wall segment).
        part.translation() = Eigen::Vector3d((radius - 0.5 * wall) * std::cos(angle),
                                             (radius - 0.5 * wall) * std::sin(angle), 0.5 * wall);
        add_part(dCreateBox(w.space, wall, segment, height - wall), part);
      }
      dMassSetCylinderTotal(&mass, std::max(spec.mass_kg, 1e-6), 3, radius, height);
      break;
    }
  }
  if (spec.mass_kg > 0.0) {
    obj->body = dBodyCreate(w.world);
    dBodySetMass(obj->body, &mass);
    for (size_t i = 0; i < obj->geoms.size(); ++i) {
      dGeomSetBody(obj->geoms[i], obj->body);
      const Eigen::Isometry3d& local = obj->part_in_object[i];
      dGeomSetOffsetPosition(obj->geoms[i], local.translation().x(), local.translation().y(),
                             local.translation().z());
      dMatrix3 r;
      to_ode(local.linear(), r);
      dGeomSetOffsetRotation(obj->geoms[i], r);
    }
  }
  if (obj->body != nullptr && spec.held) dBodySetKinematic(obj->body);
  if (obj->body != nullptr && w.sleep_resting_objects) {
    dBodySetAutoDisableFlag(obj->body, 1);
    dBodySetAutoDisableLinearThreshold(obj->body, kSleepLinear_m_s);
    dBodySetAutoDisableAngularThreshold(obj->body, kSleepAngular_rad_s);
    dBodySetAutoDisableAverageSamplesCount(obj->body, kSleepSamples);
    dBodySetAutoDisableSteps(obj->body, kSleepSteps);
    dBodySetAutoDisableTime(obj->body, 0);
  }
  w.objects.push_back(std::move(object));
  move_object(spec.name, spec.pose);  // also wakes every object
  return ObjectResult::kOk;
}

ObjectResult World::move_object(const std::string& name, const Eigen::Isometry3d& pose) {
  if (!finite(pose)) return ObjectResult::kBadSpec;
  for (auto& object : impl_->objects) {
    if (object->spec.name != name) continue;
    for (Arm& arm : impl_->arms) {
      if (arm.grasped == object.get()) {
        dJointDestroy(arm.weld);
        arm.weld = nullptr;
        arm.grasped = nullptr;
      }
    }
    object->spec.pose = pose;
    dMatrix3 r;
    if (object->body != nullptr) {
      to_ode(pose.linear(), r);
      dBodySetPosition(object->body, pose.translation().x(), pose.translation().y(),
                       pose.translation().z());
      dBodySetRotation(object->body, r);
      dBodySetLinearVel(object->body, 0, 0, 0);
      dBodySetAngularVel(object->body, 0, 0, 0);
    } else {
      for (size_t i = 0; i < object->geoms.size(); ++i) {
        const Eigen::Isometry3d part = pose * object->part_in_object[i];
        dGeomSetPosition(object->geoms[i], part.translation().x(), part.translation().y(),
                         part.translation().z());
        to_ode(part.linear(), r);
        dGeomSetRotation(object->geoms[i], r);
      }
    }
    impl_->wake_objects();
    return ObjectResult::kOk;
  }
  return ObjectResult::kUnknownName;
}

ObjectResult World::remove_object(const std::string& name) {
  auto& objects = impl_->objects;
  for (auto it = objects.begin(); it != objects.end(); ++it) {
    if ((*it)->spec.name != name) continue;
    for (Arm& arm : impl_->arms) {
      if (arm.grasped == it->get()) {
        dJointDestroy(arm.weld);
        arm.weld = nullptr;
        arm.grasped = nullptr;
      }
      for (Object*& touched : arm.touching) {
        if (touched == it->get()) touched = nullptr;
      }
    }
    for (dGeomID geom : (*it)->geoms) dGeomDestroy(geom);
    if ((*it)->body != nullptr) dBodyDestroy((*it)->body);
    objects.erase(it);
    impl_->wake_objects();
    return ObjectResult::kOk;
  }
  return ObjectResult::kUnknownName;
}

void World::clear_objects() {
  while (!impl_->objects.empty()) remove_object(impl_->objects.front()->spec.name);
}

std::vector<std::string> World::object_names() const {
  std::vector<std::string> names;
  for (const auto& object : impl_->objects) names.push_back(object->spec.name);
  return names;
}

bool World::has_object(const std::string& name) const {
  return object_spec(name) != nullptr;
}

const ObjectSpec* World::object_spec(const std::string& name) const {
  for (const auto& object : impl_->objects) {
    if (object->spec.name == name) return &object->spec;
  }
  return nullptr;
}

Eigen::Isometry3d World::object_pose(const std::string& name) const {
  for (const auto& object : impl_->objects) {
    if (object->spec.name != name) continue;
    return object->body != nullptr ? body_pose(object->body) : object->spec.pose;
  }
  return Eigen::Isometry3d::Identity();
}

std::vector<std::string> World::self_collision_exclusions() const {
  std::vector<std::string> out;
  const size_t n = impl_->robot_geoms.size();
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      dGeomID a = impl_->robot_geoms[i], b = impl_->robot_geoms[j];
      if (impl_->self_pairs[i * n + j] || dGeomGetBody(a) == dGeomGetBody(b)) continue;
      out.push_back(static_cast<const GeomInfo*>(dGeomGetData(a))->name + "/" +
                    static_cast<const GeomInfo*>(dGeomGetData(b))->name);
    }
  }
  return out;
}

std::vector<std::string> World::self_contacts() const {
  std::vector<std::string> out;
  for (const auto& [i, j] : impl_->self_contacts) {
    const auto* a = static_cast<const GeomInfo*>(dGeomGetData(impl_->robot_geoms[i]));
    const auto* b = static_cast<const GeomInfo*>(dGeomGetData(impl_->robot_geoms[j]));
    out.push_back(a->name + "/" + b->name);
  }
  return out;
}

bool World::object_sleeping(const std::string& name) const {
  for (const auto& object : impl_->objects) {
    if (object->spec.name == name) return object->body != nullptr && !dBodyIsEnabled(object->body);
  }
  return false;
}

std::string World::grasped_object(ArmSide side) const {
  const Arm& arm = impl_->arms[static_cast<int>(side)];
  return arm.grasped != nullptr ? arm.grasped->spec.name : std::string();
}

namespace {

void append_primitive(dGeomID geom, const std::array<uint8_t, 3>& color, bool camera_body,
                      std::vector<RenderPrimitive>* out) {
  RenderPrimitive p;
  p.camera_body = camera_body;
  p.pose = geom_pose(geom);
  p.color_rgb = color;
  switch (dGeomGetClass(geom)) {
    case dSphereClass:
      p.shape = ShapeKind::kSphere;
      p.size = Eigen::Vector3d(dGeomSphereGetRadius(geom), 0, 0);
      break;
    case dBoxClass: {
      dVector3 l;
      dGeomBoxGetLengths(geom, l);
      p.shape = ShapeKind::kBox;
      p.size = Eigen::Vector3d(l[0], l[1], l[2]);
      break;
    }
    case dCylinderClass: {
      dReal r, len;
      dGeomCylinderGetParams(geom, &r, &len);
      p.shape = ShapeKind::kCylinder;
      p.size = Eigen::Vector3d(r, len, 0);
      break;
    }
    case dCapsuleClass: {
      dReal r, len;
      dGeomCapsuleGetParams(geom, &r, &len);
      p.shape = ShapeKind::kCapsule;
      p.size = Eigen::Vector3d(r, len, 0);
      break;
    }
    default:
      return;
  }
  out->push_back(p);
}

}  // namespace

void World::render_primitives(std::vector<RenderPrimitive>* out) const {
  out->clear();
  for (dGeomID geom : impl_->robot_geoms) {
    const auto* gi = static_cast<const GeomInfo*>(dGeomGetData(geom));
    append_primitive(geom, gi->color, gi->role == Role::kCamera, out);
  }
  for (const auto& object : impl_->objects) {
    for (dGeomID geom : object->geoms) append_primitive(geom, object->spec.color_rgb, false, out);
  }
}

}  // namespace ardop::sim
