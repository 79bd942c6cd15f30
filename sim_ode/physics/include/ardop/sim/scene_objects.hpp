// The objects of a scene (services/scene, the one scene loader) as simulator
// objects: table, ball, cup, handover stand, Tic-Tac-Toe board and the tokens
// lying on it, the strip and the boxes, with the scene's sizes, masses and
// colours. Pure conversion; parsing errors are the loader's (SceneError).
#pragma once

#include <string>
#include <vector>

#include "ardop/scene/scene.hpp"
#include "ardop/sim/world.hpp"

namespace ardop::sim {

// Wall and bottom thickness of the simulated cup, m (the scene gives only its
// radius and height; 3 mm is a plastic cup's).
constexpr double kCupWall_m = 0.003;

std::vector<ObjectSpec> scene_objects(const scene::Scene& scene);

// An O or X token of the scene's token shapes, named `name`, centred at `pose`.
ObjectSpec token_object(const scene::Scene& scene, scene::TokenType type, const std::string& name,
                        const Eigen::Isometry3d& pose);

// Parses one command-line object: "name,shape,x,y,z,s1,s2,s3,mass[,r,g,b]" with
// shape sphere|box|cylinder|capsule|cup (sizes as in ObjectSpec). Throws
// std::invalid_argument naming the bad field.
ObjectSpec parse_object_argument(const std::string& text);

}  // namespace ardop::sim
