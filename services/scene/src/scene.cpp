// Loader of the scene files (config/scenes/*.yaml) into ardop::scene::Scene.
// Every section lists the keys it understands; unknown and duplicate keys are
// errors naming file, line and key. Heights of objects resting on the table
// are derived from table.top_z here, once, so no program re-derives them.
#include "ardop/scene/scene.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "ardop/strict_yaml.hpp"

namespace ardop::scene {
namespace {

using Reader = StrictYamlReader<SceneError>;
using Node = YAML::Node;

Eigen::Vector2d vec2(const Reader& r, const Node& parent, const std::string& key,
                     const std::string& name) {
  const std::vector<double> v =
      r.numbers(r.required(parent, key, name), Reader::join(key, name), 2);
  return {v[0], v[1]};
}

Eigen::Vector3d vec3(const Reader& r, const Node& parent, const std::string& key,
                     const std::string& name) {
  const std::vector<double> v =
      r.numbers(r.required(parent, key, name), Reader::join(key, name), 3);
  return {v[0], v[1], v[2]};
}

Eigen::Vector2d positive2(const Reader& r, const Node& parent, const std::string& key,
                          const std::string& name) {
  const Eigen::Vector2d v = vec2(r, parent, key, name);
  if (v.minCoeff() <= 0.0) r.fail(Reader::join(key, name), "must be positive", parent[name]);
  return v;
}

Eigen::Vector3d positive3(const Reader& r, const Node& parent, const std::string& key,
                          const std::string& name) {
  const Eigen::Vector3d v = vec3(r, parent, key, name);
  if (v.minCoeff() <= 0.0) r.fail(Reader::join(key, name), "must be positive", parent[name]);
  return v;
}

// A unit direction; the file may give any non-zero length.
Eigen::Vector3d direction(const Reader& r, const Node& parent, const std::string& key,
                          const std::string& name) {
  const Eigen::Vector3d v = vec3(r, parent, key, name);
  if (v.norm() < 1e-9) r.fail(Reader::join(key, name), "must not be zero", parent[name]);
  return v.normalized();
}

Eigen::Vector3d optional_direction(const Reader& r, const Node& parent, const std::string& key,
                                   const std::string& name) {
  return Reader::has(parent, name) ? direction(r, parent, key, name) : -Eigen::Vector3d::UnitZ();
}

double non_negative(const Reader& r, const Node& parent, const std::string& key,
                    const std::string& name) {
  const double v = r.number(parent, key, name);
  if (v < 0.0) r.fail(Reader::join(key, name), "must not be negative", parent[name]);
  return v;
}

Rgb colour(const Reader& r, const Node& parent, const std::string& key, const std::string& name) {
  const std::string ckey = Reader::join(key, name);
  const Node node = r.required(parent, key, name);
  if (!node.IsSequence() || node.size() != 3) r.fail(ckey, "must be [r, g, b], 0..255", node);
  Rgb c{};
  for (size_t i = 0; i < 3; ++i) {
    c[i] = r.integer(node[i], Reader::index(ckey, i));
    if (c[i] < 0 || c[i] > 255) r.fail(Reader::index(ckey, i), "must be 0..255", node[i]);
  }
  return c;
}

Arm arm(const Reader& r, const Node& node, const std::string& key) {
  const std::string name = r.text(node, key);
  if (name == "left") return Arm::kLeft;
  if (name == "right") return Arm::kRight;
  r.fail(key, "must be left or right, not '" + name + "'", node);
}

std::string optional_name(const Reader& r, const Node& parent, const std::string& key,
                          const std::string& fallback) {
  return Reader::has(parent, "name") ? r.text(parent["name"], Reader::join(key, "name")) : fallback;
}

// A resting object's position: [x, y] on the table (z = top_z + lift) or [x, y, z].
Eigen::Vector3d resting_position(const Reader& r, const Node& parent, const std::string& key,
                                 const std::string& name, const std::optional<Table>& table,
                                 double lift) {
  const std::string pkey = Reader::join(key, name);
  const Node node = r.required(parent, key, name);
  if (node.IsSequence() && node.size() == 2) {
    if (!table) r.fail(pkey, "[x, y] rests the object on the table, but there is no table", node);
    const std::vector<double> v = r.numbers(node, pkey, 2);
    return {v[0], v[1], table->top_z + lift};
  }
  if (!node.IsSequence() || node.size() != 3) {
    r.fail(pkey, "must be [x, y] (resting on the table) or [x, y, z]", node);
  }
  const std::vector<double> v = r.numbers(node, pkey, 3);
  return {v[0], v[1], v[2]};
}

const Table& need_table(const Reader& r, const std::optional<Table>& table, const std::string& key,
                        const Node& node) {
  if (!table) r.fail(key, "lies on the table, but the scene has no table", node);
  return *table;
}

Table read_table(const Reader& r, const Node& node) {
  const std::string k = "table";
  r.expect_map(node, k, {"top_z", "center", "size", "thickness", "colour"});
  Table t;
  t.top_z = r.number(node, k, "top_z");
  t.center = vec2(r, node, k, "center");
  t.size = positive2(r, node, k, "size");
  t.thickness = r.positive(node, k, "thickness");
  t.colour = colour(r, node, k, "colour");
  return t;
}

Ball read_ball(const Reader& r, const Node& node, const std::optional<Table>& table) {
  const std::string k = "ball";
  r.expect_map(node, k, {"name", "position", "radius", "mass", "colour", "approach"});
  Ball b;
  b.name = optional_name(r, node, k, "ball");
  b.radius = r.positive(node, k, "radius");
  b.center = resting_position(r, node, k, "position", table, b.radius);
  b.mass = r.positive(node, k, "mass");
  b.colour = colour(r, node, k, "colour");
  b.approach = optional_direction(r, node, k, "approach");
  return b;
}

Cup read_cup(const Reader& r, const Node& node, const std::optional<Table>& table) {
  const std::string k = "cup";
  r.expect_map(node, k, {"name", "position", "radius", "height", "mass", "colour", "approach"});
  Cup c;
  c.name = optional_name(r, node, k, "cup");
  c.base_center = resting_position(r, node, k, "position", table, 0.0);
  c.radius = r.positive(node, k, "radius");
  c.height = r.positive(node, k, "height");
  c.mass = r.positive(node, k, "mass");
  c.colour = colour(r, node, k, "colour");
  c.approach = optional_direction(r, node, k, "approach");
  return c;
}

HandoverStand read_handover(const Reader& r, const Node& node, const std::optional<Table>& table) {
  const std::string k = "handover";
  r.expect_map(
      node, k,
      {"name", "position", "size", "stand_top_z", "colour", "approach_left", "approach_right"});
  HandoverStand h;
  h.name = optional_name(r, node, k, "handover_stand");
  h.center = vec2(r, node, k, "position");
  h.size = positive2(r, node, k, "size");
  h.stand_top_z = r.number(node, k, "stand_top_z");
  const Table& t = need_table(r, table, k, node);
  if (h.stand_top_z <= t.top_z) {
    r.fail(k + ".stand_top_z", "must be above table.top_z", node["stand_top_z"]);
  }
  h.colour = colour(r, node, k, "colour");
  h.approach_left = direction(r, node, k, "approach_left");
  h.approach_right = direction(r, node, k, "approach_right");
  return h;
}

Board read_board(const Reader& r, const Node& node, const std::optional<Table>& table) {
  const std::string k = "board";
  r.expect_map(node, k,
               {"center", "yaw", "size", "cell_size", "thickness", "line_width", "colour",
                "line_colour", "serving_arm"});
  Board b;
  b.center = vec2(r, node, k, "center");
  b.yaw = r.number(node, k, "yaw");
  b.size = positive2(r, node, k, "size");
  b.cell_size = positive2(r, node, k, "cell_size");
  if (b.cell_size.x() * Board::kRows > b.size.x() + 1e-9 ||
      b.cell_size.y() * Board::kCols > b.size.y() + 1e-9) {
    r.fail(k + ".cell_size", "3 x 3 cells do not fit on the board", node["cell_size"]);
  }
  b.thickness = r.positive(node, k, "thickness");
  b.line_width = r.positive(node, k, "line_width");
  b.colour = colour(r, node, k, "colour");
  b.line_colour = colour(r, node, k, "line_colour");
  b.top_z = need_table(r, table, k, node).top_z + b.thickness;
  if (Reader::has(node, "serving_arm")) {
    const std::string skey = k + ".serving_arm";
    const Node rows = node["serving_arm"];
    if (!rows.IsSequence() || rows.size() != Board::kRows) {
      r.fail(skey, "must be 3 rows of 3 arm names", rows);
    }
    for (int row = 0; row < Board::kRows; ++row) {
      const std::string rkey = Reader::index(skey, row);
      if (!rows[row].IsSequence() || rows[row].size() != Board::kCols) {
        r.fail(rkey, "must be a row of 3 arm names", rows[row]);
      }
      for (int col = 0; col < Board::kCols; ++col) {
        b.serving_arm[row][col] = arm(r, rows[row][col], Reader::index(rkey, col));
      }
    }
  } else {
    for (int row = 0; row < Board::kRows; ++row) {
      for (int col = 0; col < Board::kCols; ++col) {
        b.serving_arm[row][col] = b.cell_center(row, col).y() >= 0.0 ? Arm::kLeft : Arm::kRight;
      }
    }
  }
  return b;
}

void read_tokens(const Reader& r, const Node& node, Scene& scene) {
  const std::string k = "tokens";
  r.expect_map(node, k, {"o", "x", "placed"});
  TokenShapes& s = scene.tokens;
  const Node o = r.required(node, k, "o");
  r.expect_map(o, k + ".o", {"radius", "thickness", "mass", "colour"});
  s.o_radius = r.positive(o, k + ".o", "radius");
  const double o_thickness = r.positive(o, k + ".o", "thickness");
  s.o_mass = r.positive(o, k + ".o", "mass");
  s.o_colour = colour(r, o, k + ".o", "colour");
  const Node x = r.required(node, k, "x");
  r.expect_map(x, k + ".x", {"side", "thickness", "mass", "colour"});
  s.x_side = r.positive(x, k + ".x", "side");
  s.thickness = r.positive(x, k + ".x", "thickness");
  if (std::fabs(s.thickness - o_thickness) > 1e-12) {
    r.fail(k + ".x.thickness", "O and X tokens must be equally thick", x["thickness"]);
  }
  s.x_mass = r.positive(x, k + ".x", "mass");
  s.x_colour = colour(r, x, k + ".x", "colour");
  if (!Reader::has(node, "placed")) return;
  const Node placed = node["placed"];
  if (!placed.IsSequence()) r.fail(k + ".placed", "must be a list", placed);
  if (!scene.board)
    r.fail(k + ".placed", "tokens are placed in board cells: needs a board", placed);
  for (size_t i = 0; i < placed.size(); ++i) {
    const std::string pkey = Reader::index(k + ".placed", i);
    r.expect_map(placed[i], pkey, {"type", "cell"});
    PlacedToken t;
    const std::string type = r.text(r.required(placed[i], pkey, "type"), pkey + ".type");
    if (type != "o" && type != "x") r.fail(pkey + ".type", "must be o or x", placed[i]["type"]);
    t.type = type == "o" ? TokenType::kO : TokenType::kX;
    const Node cell = r.required(placed[i], pkey, "cell");
    if (!cell.IsSequence() || cell.size() != 2) r.fail(pkey + ".cell", "must be [row, col]", cell);
    t.row = r.integer(cell[0], pkey + ".cell[0]");
    t.col = r.integer(cell[1], pkey + ".cell[1]");
    if (t.row < 0 || t.row >= Board::kRows || t.col < 0 || t.col >= Board::kCols) {
      r.fail(pkey + ".cell", "row and col must be 0..2", cell);
    }
    for (const PlacedToken& other : scene.placed_tokens) {
      if (other.row == t.row && other.col == t.col)
        r.fail(pkey + ".cell", "cell taken twice", cell);
    }
    t.center = scene.board->cell_center(t.row, t.col) + Eigen::Vector3d(0, 0, s.thickness / 2);
    scene.placed_tokens.push_back(t);
  }
}

TokenSupply read_supply(const Reader& r, const Node& node) {
  const std::string k = "x_supply";
  r.expect_map(node, k, {"position", "approach", "arm"});
  TokenSupply s;
  s.position = vec3(r, node, k, "position");
  s.approach = direction(r, node, k, "approach");
  s.arm = arm(r, r.required(node, k, "arm"), k + ".arm");
  return s;
}

Strip read_strip(const Reader& r, const Node& node, const std::optional<Table>& table) {
  const std::string k = "strip";
  r.expect_map(node, k, {"name", "center", "yaw", "size", "thickness", "colour"});
  Strip s;
  s.name = optional_name(r, node, k, "strip");
  s.center = vec2(r, node, k, "center");
  s.yaw = r.number(node, k, "yaw");
  s.size = positive2(r, node, k, "size");
  s.thickness = r.positive(node, k, "thickness");
  s.colour = colour(r, node, k, "colour");
  s.top_z = need_table(r, table, k, node).top_z + s.thickness;
  return s;
}

Box read_box(const Reader& r, const Node& node, const std::string& k,
             const std::optional<Table>& table) {
  r.expect_map(node, k, {"name", "center", "size", "mass", "colour"});
  Box b;
  b.name = r.text(r.required(node, k, "name"), k + ".name");
  b.size = positive3(r, node, k, "size");
  b.center = resting_position(r, node, k, "center", table, b.size.z() / 2.0);
  b.mass = non_negative(r, node, k, "mass");
  b.colour = colour(r, node, k, "colour");
  return b;
}

PlanningTask read_task(const Reader& r, const Node& node) {
  const std::string k = "task";
  r.expect_map(node, k, {"arm", "start_position", "goal_min", "goal_max", "approach"});
  PlanningTask t;
  t.arm = arm(r, r.required(node, k, "arm"), k + ".arm");
  t.start_position = vec3(r, node, k, "start_position");
  t.goal_min = vec3(r, node, k, "goal_min");
  t.goal_max = vec3(r, node, k, "goal_max");
  if ((t.goal_min.array() > t.goal_max.array()).any()) {
    r.fail(k + ".goal_min", "must not exceed goal_max", node["goal_min"]);
  }
  t.approach = direction(r, node, k, "approach");
  return t;
}

}  // namespace

const char* arm_name(Arm a) {
  return a == Arm::kLeft ? "left" : "right";
}

Eigen::Vector3d Board::to_base(const Eigen::Vector2d& board_xy) const {
  const Eigen::Vector2d xy = center + Eigen::Rotation2Dd(yaw) * board_xy;
  return {xy.x(), xy.y(), top_z};
}

Eigen::Vector3d Board::cell_center(int row, int col) const {
  return to_base({(row - 1) * cell_size.x(), (col - 1) * cell_size.y()});
}

std::array<Eigen::Vector3d, 4> Strip::corners() const {
  std::array<Eigen::Vector3d, 4> out;
  const Eigen::Vector2d half = size / 2.0;
  const Eigen::Vector2d local[4] = {
      {-half.x(), -half.y()}, {half.x(), -half.y()}, {half.x(), half.y()}, {-half.x(), half.y()}};
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d xy = center + Eigen::Rotation2Dd(yaw) * local[i];
    out[i] = {xy.x(), xy.y(), top_z};
  }
  return out;
}

Eigen::Vector3d Scene::handover_point() const {
  if (!ball || !handover) throw SceneError(source + ": handover point needs a ball and a handover");
  return {handover->center.x(), handover->center.y(), handover->stand_top_z + ball->radius};
}

Scene parse_scene(const std::string& yaml_text, const std::string& source) {
  const Reader r(source);
  const Node root = r.load(yaml_text);
  r.expect_map(root, "",
               {"format_version", "name", "octomap_resolution", "approach_height", "table", "ball",
                "cup", "handover", "board", "tokens", "x_supply", "strip", "boxes", "task"});
  Scene scene;
  scene.source = source;
  if (r.integer(r.required(root, "", "format_version"), "format_version") != 1) {
    r.fail("format_version", "only version 1 is understood", root["format_version"]);
  }
  scene.name = r.text(r.required(root, "", "name"), "name");
  if (Reader::has(root, "octomap_resolution")) {
    scene.octomap_resolution_m = r.positive(root, "", "octomap_resolution");
  }
  if (Reader::has(root, "approach_height")) {
    scene.approach_height_m = r.positive(root, "", "approach_height");
  }
  if (Reader::has(root, "table")) scene.table = read_table(r, root["table"]);
  if (Reader::has(root, "ball")) scene.ball = read_ball(r, root["ball"], scene.table);
  if (Reader::has(root, "cup")) scene.cup = read_cup(r, root["cup"], scene.table);
  if (Reader::has(root, "handover")) {
    scene.handover = read_handover(r, root["handover"], scene.table);
  }
  if (Reader::has(root, "board")) scene.board = read_board(r, root["board"], scene.table);
  if (Reader::has(root, "tokens")) read_tokens(r, root["tokens"], scene);
  if (Reader::has(root, "x_supply")) scene.x_supply = read_supply(r, root["x_supply"]);
  if (Reader::has(root, "strip")) scene.strip = read_strip(r, root["strip"], scene.table);
  if (Reader::has(root, "boxes")) {
    const Node boxes = root["boxes"];
    if (!boxes.IsSequence()) r.fail("boxes", "must be a list", boxes);
    for (size_t i = 0; i < boxes.size(); ++i) {
      Box b = read_box(r, boxes[i], Reader::index("boxes", i), scene.table);
      for (const Box& other : scene.boxes) {
        if (other.name == b.name) r.fail(Reader::index("boxes", i) + ".name", "name used twice");
      }
      scene.boxes.push_back(b);
    }
  }
  if (Reader::has(root, "task")) scene.task = read_task(r, root["task"]);
  return scene;
}

Scene load_scene(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw SceneError(path + ": cannot open the scene file");
  std::stringstream text;
  text << file.rdbuf();
  return parse_scene(text.str(), path);
}

std::vector<Box> obstacle_boxes(const Scene& scene) {
  std::vector<Box> out;
  if (scene.table) {
    const Table& t = *scene.table;
    out.push_back(Box{"table",
                      {t.center.x(), t.center.y(), t.top_z - t.thickness / 2},
                      {t.size.x(), t.size.y(), t.thickness},
                      0.0,
                      t.colour});
  }
  if (scene.handover && scene.table) {
    const HandoverStand& h = *scene.handover;
    const double bottom = scene.table->top_z;
    out.push_back(Box{h.name,
                      {h.center.x(), h.center.y(), (bottom + h.stand_top_z) / 2},
                      {h.size.x(), h.size.y(), h.stand_top_z - bottom},
                      0.0,
                      h.colour});
  }
  if (scene.cup) {
    const Cup& c = *scene.cup;
    out.push_back(Box{c.name,
                      c.base_center + Eigen::Vector3d(0, 0, c.height / 2),
                      {2 * c.radius, 2 * c.radius, c.height},
                      c.mass,
                      c.colour});
  }
  out.insert(out.end(), scene.boxes.begin(), scene.boxes.end());
  return out;
}

}  // namespace ardop::scene
