#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "henav/core/error.hpp"
#include "henav/sim/svg.hpp"
#include "henav/sim/world_gen.hpp"

using namespace henav::sim;

namespace {
std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}
std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
}  // namespace

TEST(Svg, RoomPictureIsWellFormed) {
  const World w = generate_world(WorldKind::Room, 1);
  SvgOptions opt;
  opt.title = "room <seed 1>";
  SvgOverlay path;
  path.points = {w.start(), {0, 0, 2.0}, w.goal()};
  path.colour = {0, 0, 255};
  path.label = "aerial";
  opt.overlays.push_back(path);
  const std::string file = ::testing::TempDir() + "henav_room.svg";
  write_world_svg(w, file, opt);
  const std::string text = read(file);
  ASSERT_EQ(text.rfind("<svg", 0), 0u);
  EXPECT_NE(text.find("</svg>"), std::string::npos);
  EXPECT_EQ(count(text, "class=\"obstacle\""), 2 * w.obstacles().size());  // one per obstacle per view
  EXPECT_EQ(count(text, "class=\"overlay\""), 2u);
  EXPECT_EQ(count(text, "<"), count(text, ">"));
  EXPECT_NE(text.find("&lt;seed 1&gt;"), std::string::npos);
  for (const char* label : {">wall<", ">pillar<", ">ring<", ">barrier<", ">aerial<", ">start<", ">goal<", " m<"})
    EXPECT_NE(text.find(label), std::string::npos) << label;
}

TEST(Svg, EveryKindRenders) {
  for (WorldKind kind : {WorldKind::Corridor, WorldKind::Forest}) {
    const World w = generate_world(kind, 2);
    const std::string text = world_svg(w);
    EXPECT_EQ(count(text, "class=\"obstacle\""), 2 * w.obstacles().size());
  }
}

TEST(Svg, UnwritablePathThrowsIoError) {
  try {
    write_world_svg(World(), "/nonexistent-dir/henav/x.svg");
    FAIL();
  } catch (const henav::Error& e) {
    EXPECT_EQ(e.code(), henav::ErrorCode::IoError);
    EXPECT_EQ(e.context(), "/nonexistent-dir/henav/x.svg");
  }
}
