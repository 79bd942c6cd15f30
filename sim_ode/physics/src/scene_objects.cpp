// Scene (services/scene) to simulator objects, and the --objects syntax.
#include "ardop/sim/scene_objects.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace ardop::sim {
namespace {

std::array<uint8_t, 3> rgb(const scene::Rgb& c) {
  return {static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]), static_cast<uint8_t>(c[2])};
}

Eigen::Isometry3d at(const Eigen::Vector3d& p, double yaw = 0.0) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = p;
  return pose;
}

ObjectSpec box(const std::string& name, const Eigen::Isometry3d& pose, const Eigen::Vector3d& size,
               double mass, const scene::Rgb& colour) {
  ObjectSpec spec;
  spec.name = name;
  spec.shape = ShapeKind::kBox;
  spec.size = size;
  spec.mass_kg = mass;
  spec.pose = pose;
  spec.color_rgb = rgb(colour);
  return spec;
}

}  // namespace

ObjectSpec token_object(const scene::Scene& scene, scene::TokenType type, const std::string& name,
                        const Eigen::Isometry3d& pose) {
  const scene::TokenShapes& t = scene.tokens;
  ObjectSpec spec;
  spec.name = name;
  spec.pose = pose;
  if (type == scene::TokenType::kO) {
    spec.shape = ShapeKind::kCylinder;
    spec.size = Eigen::Vector3d(t.o_radius, t.thickness, 0);
    spec.mass_kg = t.o_mass;
    spec.color_rgb = rgb(t.o_colour);
  } else {
    // The X is cut from a square: simulated as the square (its grip and footprint).
    spec.shape = ShapeKind::kBox;
    spec.size = Eigen::Vector3d(t.x_side, t.x_side, t.thickness);
    spec.mass_kg = t.x_mass;
    spec.color_rgb = rgb(t.x_colour);
  }
  return spec;
}

std::vector<ObjectSpec> scene_objects(const scene::Scene& s) {
  std::vector<ObjectSpec> out;
  if (s.table) {
    const scene::Table& t = *s.table;
    out.push_back(box("table", at({t.center.x(), t.center.y(), t.top_z - 0.5 * t.thickness}),
                      {t.size.x(), t.size.y(), t.thickness}, 0.0, t.colour));
  }
  if (s.handover) {
    const scene::HandoverStand& h = *s.handover;
    const double bottom = s.table ? s.table->top_z : h.stand_top_z - 0.3;
    out.push_back(box(h.name, at({h.center.x(), h.center.y(), 0.5 * (bottom + h.stand_top_z)}),
                      {h.size.x(), h.size.y(), h.stand_top_z - bottom}, 0.0, h.colour));
  }
  if (s.board) {
    const scene::Board& b = *s.board;
    out.push_back(box("board", at({b.center.x(), b.center.y(), b.top_z - 0.5 * b.thickness}, b.yaw),
                      {b.size.x(), b.size.y(), b.thickness}, 0.0, b.colour));
    int index = 0;
    for (const scene::PlacedToken& token : s.placed_tokens) {
      const std::string name = std::string(token.type == scene::TokenType::kO ? "o" : "x") +
                               "_token_" + std::to_string(index++);
      out.push_back(token_object(s, token.type, name, at(token.center, b.yaw)));
    }
  }
  if (s.strip) {
    const scene::Strip& st = *s.strip;
    out.push_back(box(st.name, at({st.center.x(), st.center.y(), st.top_z - 0.5 * st.thickness}, st.yaw),
                      {st.size.x(), st.size.y(), st.thickness}, 0.0, st.colour));
  }
  for (const scene::Box& b : s.boxes) out.push_back(box(b.name, at(b.center), b.size, b.mass, b.colour));
  if (s.cup) {
    const scene::Cup& c = *s.cup;
    ObjectSpec cup;
    cup.name = c.name;
    cup.shape = ShapeKind::kCup;
    cup.size = Eigen::Vector3d(c.radius, c.height, kCupWall_m);
    cup.mass_kg = c.mass;
    cup.pose = at(c.base_center + Eigen::Vector3d(0, 0, 0.5 * c.height));
    cup.color_rgb = rgb(c.colour);
    out.push_back(cup);
  }
  if (s.ball) {
    const scene::Ball& b = *s.ball;
    ObjectSpec ball;
    ball.name = b.name;
    ball.shape = ShapeKind::kSphere;
    ball.size = Eigen::Vector3d(b.radius, 0, 0);
    ball.mass_kg = b.mass;
    ball.pose = at(b.center);
    ball.color_rgb = rgb(b.colour);
    out.push_back(ball);
  }
  return out;
}

ObjectSpec parse_object_argument(const std::string& text) {
  std::vector<std::string> fields;
  std::stringstream in(text);
  std::string field;
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (fields.size() != 9 && fields.size() != 12) {
    throw std::invalid_argument("object '" + text +
                                "': expected name,shape,x,y,z,s1,s2,s3,mass[,r,g,b]");
  }
  ObjectSpec spec;
  spec.name = fields[0];
  const std::string& shape = fields[1];
  if (shape == "sphere") spec.shape = ShapeKind::kSphere;
  else if (shape == "box") spec.shape = ShapeKind::kBox;
  else if (shape == "cylinder") spec.shape = ShapeKind::kCylinder;
  else if (shape == "capsule") spec.shape = ShapeKind::kCapsule;
  else if (shape == "cup") spec.shape = ShapeKind::kCup;
  else throw std::invalid_argument("object '" + text + "': unknown shape '" + shape + "'");
  std::vector<double> v;
  for (size_t i = 2; i < fields.size(); ++i) {
    size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(fields[i], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != fields[i].size() || !std::isfinite(value)) {
      throw std::invalid_argument("object '" + text + "': field " + std::to_string(i + 1) +
                                  " '" + fields[i] + "' is not a number");
    }
    v.push_back(value);
  }
  spec.pose = at({v[0], v[1], v[2]});
  spec.size = Eigen::Vector3d(v[3], v[4], v[5]);
  spec.mass_kg = v[6];
  if (v.size() == 10) {
    for (int k = 0; k < 3; ++k) {
      if (v[7 + k] < 0 || v[7 + k] > 255) throw std::invalid_argument("object '" + text + "': colour 0..255");
      spec.color_rgb[k] = static_cast<uint8_t>(v[7 + k]);
    }
  }
  return spec;
}

}  // namespace ardop::sim
