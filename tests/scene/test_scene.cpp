// Tests of the scene loader (services/scene): the default scenes of
// config/scenes load, heights of resting objects follow table.top_z and the
// stand's stand_top_z, the board's cells sit where section 3.3 puts them, and
// unknown or duplicate keys are errors naming file and key as written.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "ardop/scene/scene.hpp"

namespace {

using namespace ardop::scene;

std::string scene_path(const std::string& name) {
  return std::string(ARDOP_SOURCE_DIR) + "/config/scenes/" + name + ".yaml";
}

const char* kMinimal = R"(format_version: 1
name: t
table: {top_z: -0.7, center: [0.4, 0], size: [0.5, 1.0], thickness: 0.03, colour: [1, 2, 3]}
)";

// The error message of parsing `text`, or "" when it parsed.
std::string error_of(const std::string& text) {
  try {
    parse_scene(text, "bad.yaml");
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

TEST(Scene, EveryDefaultSceneLoads) {
  int count = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(ARDOP_SOURCE_DIR) + "/config/scenes")) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    EXPECT_NO_THROW(load_scene(entry.path().string()));
    ++count;
  }
  EXPECT_GE(count, 4);
}

TEST(Scene, RestingObjectsFollowTheTableTop) {
  const Scene scene = load_scene(scene_path("pick_and_place"));
  ASSERT_TRUE(scene.table && scene.ball && scene.cup && scene.handover);
  EXPECT_NEAR(scene.ball->center.z(), scene.table->top_z + scene.ball->radius, 1e-12);
  EXPECT_NEAR(scene.cup->base_center.z(), scene.table->top_z, 1e-12);
  EXPECT_NEAR(scene.cup->rim_center().z(), scene.table->top_z + scene.cup->height, 1e-12);
  EXPECT_NEAR(scene.handover_point().z(), scene.handover->stand_top_z + scene.ball->radius, 1e-12);
}

TEST(Scene, MovingTheTableMovesWhatRestsOnIt) {
  const std::string text = std::string(kMinimal) +
                           "ball: {position: [0.3, 0.2], radius: 0.03, mass: 0.03, colour: [9, 9, "
                           "9]}\ncup: {position: [0.3, -0.2], radius: 0.035, height: 0.08, mass: "
                           "0.02, colour: [9, 9, 9]}\nboxes:\n  - {name: cube, center: [0.2, 0.1], "
                           "size: [0.1, 0.1, 0.1], mass: 0, colour: [0, 0, 0]}\n";
  const Scene scene = parse_scene(text, "t.yaml");
  EXPECT_NEAR(scene.ball->center.z(), -0.67, 1e-12);
  EXPECT_NEAR(scene.cup->rim_center().z(), -0.62, 1e-12);
  EXPECT_NEAR(scene.boxes[0].center.z(), -0.65, 1e-12);
}

TEST(Scene, BoardCellsAreThirteenByNineCentimetres) {
  const Scene scene = load_scene(scene_path("tictactoe"));
  ASSERT_TRUE(scene.board && scene.x_supply && scene.table);
  const Board& b = *scene.board;
  EXPECT_NEAR(b.size.x() * b.size.y(), 0.297 * 0.420, 1e-9);
  EXPECT_NEAR(b.top_z, scene.table->top_z + b.thickness, 1e-12);
  EXPECT_NEAR((b.cell_center(0, 1) - b.cell_center(0, 0)).norm(), 0.13, 1e-12);
  EXPECT_NEAR((b.cell_center(1, 0) - b.cell_center(0, 0)).norm(), 0.09, 1e-12);
  EXPECT_NEAR((b.cell_center(1, 1) - b.to_base(Eigen::Vector2d::Zero())).norm(), 0.0, 1e-12);
  EXPECT_LT(b.cell_center(0, 0).x(), b.cell_center(2, 0).x());  // row 0 nearest the robot
  EXPECT_LT(b.cell_center(0, 0).y(), b.cell_center(0, 2).y());  // col 0 on the right
  EXPECT_NEAR(scene.tokens.o_radius, 0.035, 1e-12);
  EXPECT_NEAR(scene.tokens.x_side, 0.03, 1e-12);
}

TEST(Scene, BoardYawTurnsTheCells) {
  const std::string text = std::string(kMinimal) +
                           "board: {center: [0.4, 0.1], yaw: pi/2, size: [0.297, 0.42], cell_size: "
                           "[0.09, 0.13], thickness: 0.002, line_width: 0.01, colour: [0, 0, 0], "
                           "line_colour: [255, 255, 255]}\n"
                           "tokens:\n  o: {radius: 0.035, thickness: 0.003, mass: 0.01, colour: "
                           "[1, 1, 1]}\n  x: {side: 0.03, thickness: 0.003, mass: 0.01, colour: "
                           "[1, 1, 1]}\n  placed:\n    - {type: x, cell: [2, 1]}\n";
  const Scene scene = parse_scene(text, "t.yaml");
  const Eigen::Vector3d c = scene.board->cell_center(2, 1);  // one row along board x = base y
  EXPECT_NEAR(c.x(), 0.4, 1e-12);
  EXPECT_NEAR(c.y(), 0.1 + 0.09, 1e-12);
  ASSERT_EQ(scene.placed_tokens.size(), 1u);
  EXPECT_NEAR(scene.placed_tokens[0].center.z(), -0.7 + 0.002 + 0.0015, 1e-12);
  // No serving_arm given: the arm on the cell's side, left on the plane.
  EXPECT_EQ(scene.board->serving_arm[2][1], Arm::kLeft);
}

TEST(Scene, StripCornersSpanItsSize) {
  const Scene scene = load_scene(scene_path("localization"));
  ASSERT_TRUE(scene.strip);
  const auto corners = scene.strip->corners();
  EXPECT_NEAR((corners[1] - corners[0]).norm(), scene.strip->size.x(), 1e-12);
  EXPECT_NEAR((corners[2] - corners[1]).norm(), scene.strip->size.y(), 1e-12);
  EXPECT_NEAR(corners[0].z(), scene.table->top_z + scene.strip->thickness, 1e-12);
}

TEST(Scene, ObstaclesAreTableStandCupThenBoxes) {
  const Scene scene = load_scene(scene_path("pick_and_place"));
  const std::vector<Box> boxes = obstacle_boxes(scene);
  ASSERT_EQ(boxes.size(), 3u);
  EXPECT_EQ(boxes[0].name, "table");
  EXPECT_NEAR(boxes[0].center.z() + boxes[0].size.z() / 2, scene.table->top_z, 1e-12);
  EXPECT_NEAR(boxes[1].center.z() + boxes[1].size.z() / 2, scene.handover->stand_top_z, 1e-12);
  EXPECT_NEAR(boxes[1].center.z() - boxes[1].size.z() / 2, scene.table->top_z, 1e-12);
  EXPECT_EQ(boxes[2].name, "cup");
  const Scene box_scene = load_scene(scene_path("tabletop_box"));
  const std::vector<Box> with_cube = obstacle_boxes(box_scene);
  ASSERT_EQ(with_cube.size(), 2u);
  EXPECT_EQ(with_cube[1].name, "cube");
}

TEST(Scene, UnknownKeyNamesFileAndKeyAsWritten) {
  const std::string error = error_of(std::string(kMinimal) +
                                     "ball: {position: [0.3, 0.2], raduis: 0.03, mass: 0.03, "
                                     "colour: [9, 9, 9]}\n");
  EXPECT_NE(error.find("bad.yaml:4"), std::string::npos) << error;
  EXPECT_NE(error.find("ball.raduis"), std::string::npos) << error;
  EXPECT_NE(error.find("unknown key"), std::string::npos) << error;
  EXPECT_NE(error_of(std::string(kMinimal) + "tabel: {}\n").find("tabel: unknown key"),
            std::string::npos);
}

TEST(Scene, DuplicateKeyIsAnError) {
  const std::string error = error_of(std::string(kMinimal) + "name: again\n");
  EXPECT_NE(error.find("bad.yaml:4: name: duplicate key"), std::string::npos) << error;
  const std::string nested = error_of(
      "format_version: 1\nname: t\ntable: {top_z: -0.7, top_z: -0.6, center: [0.4, 0], size: "
      "[0.5, 1.0], thickness: 0.03, colour: [1, 2, 3]}\n");
  EXPECT_NE(nested.find("table.top_z: duplicate key"), std::string::npos) << nested;
}

TEST(Scene, BadValuesAreRefusedWithTheirKey) {
  EXPECT_NE(error_of(std::string(kMinimal) +
                     "ball: {position: [0.3, 0.2], radius: -0.03, mass: 0.03, colour: [9, 9, 9]}\n")
                .find("ball.radius: must be positive"),
            std::string::npos);
  EXPECT_NE(
      error_of(std::string(kMinimal) +
               "ball: {position: [0.3, 0.2], radius: 0.03, mass: 0.03, colour: [9, 9, 300]}\n")
          .find("ball.colour[2]: must be 0..255"),
      std::string::npos);
  EXPECT_NE(error_of("format_version: 1\nname: t\nball: {position: [0.3, 0.2], radius: 0.03, "
                     "mass: 0.03, colour: [9, 9, 9]}\n")
                .find("no table"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) +
                     "x_supply: {position: [0.3, 0.3, -0.6], approach: [0, 0, -1], arm: middle}\n")
                .find("x_supply.arm: must be left or right"),
            std::string::npos);
  EXPECT_NE(error_of("format_version: 1\n").find("name: missing key"), std::string::npos);
  EXPECT_NE(error_of("format_version: 2\nname: t\n").find("format_version"), std::string::npos);
  EXPECT_NE(error_of("a: [1, 2\n").find("not valid YAML"), std::string::npos);
}

TEST(Scene, MissingFileIsAnError) {
  EXPECT_THROW(load_scene("/nonexistent/scene.yaml"), SceneError);
}

}  // namespace
