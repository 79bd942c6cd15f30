// The outcome codes every ARDOP inverse-kinematics solver returns. A refused
// goal gets one of these, never a wrong answer; they map one to one onto the
// error codes of ik_response_t.
#pragma once

namespace ardop::motion {

enum class IkResult {
  kOk = 0,
  kUnreachable,    // the goal is outside the arm's workspace
  kJointLimits,    // solutions exist, but none within the joint limits
  kNotFinite,      // a NaN or infinity in the goal or the seed
  kInvalidGoal,    // e.g. an orientation that is not a rotation, a zero approach axis
  kNoConvergence,  // iterative solver: iteration limit reached
};

const char* to_string(IkResult result);

}  // namespace ardop::motion
