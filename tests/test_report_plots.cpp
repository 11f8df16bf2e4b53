// The report's hazard map and the planned paths it draws: the file a
// planner writes (planner_stub --plans-out) read back and refused when it is
// not that format, and the categorical map drawn where its cells and paths
// are (pixels read back from the PNG).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "output/planned_paths.hpp"
#include "output/plot.hpp"
#include "support/subprocess.hpp"

namespace {

const char* kHead =
    "# r2d planned paths, format 1: each path planner_stub found, pose by pose\n"
    "plan,map_utime,x,y,heading\n";

std::string write(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string p = dir + "/" + name;
  std::ofstream(p) << text;
  return p;
}

TEST(PlannedPaths, ReadBackPlanByPlanInDrivingOrder) {
  const std::string dir = r2d::test::make_temp_dir("plans");
  const std::string p = write(dir, "ok.csv",
                              std::string(kHead) +
                                  "2,1767225601000000,0.5,1.0,0.0\n2,1767225601000000,0.6,1.0,0.0\n"
                                  "2,1767225601000000,0.7,1.1,0.7854\n\n"
                                  "5,1767225604000000,1.0,1.2,-0.1\n");
  const auto plans = r2d::read_planned_paths(p);
  ASSERT_EQ(plans.size(), 2u);
  EXPECT_EQ(plans[0].plan, 2);
  EXPECT_EQ(plans[0].map_utime, 1767225601000000);
  ASSERT_EQ(plans[0].poses.size(), 3u);
  EXPECT_DOUBLE_EQ(plans[0].poses[2][1], 1.1);
  EXPECT_DOUBLE_EQ(plans[0].poses[2][2], 0.7854);
  EXPECT_EQ(plans[1].plan, 5);
  ASSERT_EQ(plans[1].poses.size(), 1u);
  EXPECT_DOUBLE_EQ(plans[1].poses[0][2], -0.1);
  EXPECT_TRUE(r2d::read_planned_paths(write(dir, "none.csv", kHead)).empty());
}

TEST(PlannedPaths, AnythingElseIsRefusedWithItsLine) {
  const std::string dir = r2d::test::make_temp_dir("plans");
  const std::string row = "1,5,0.5,1.0,0.0\n";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"# r2d planned paths, format 2\nplan,map_utime,x,y,heading\n" + row, ":1:"},
      {"plan,map_utime,x,y,heading\n" + row, ":1:"},
      {"# r2d planned paths, format 1\nplan,x,y\n" + row, ":2:"},
      {std::string(kHead) + row + "1,5,0.5,1.0\n", ":4:"},
      {std::string(kHead) + row + "1,5,0.5,1.0,0.0,9\n", ":4:"},
      {std::string(kHead) + "1,5,nan,1.0,0.0\n", ":3:"},
      {std::string(kHead) + "1,5,0.5x,1.0,0.0\n", ":3:"},
      {std::string(kHead) + "1,5,,1.0,0.0\n", ":3:"},
      {std::string(kHead) + "1.5,5,0.5,1.0,0.0\n", ":3:"},
      {std::string(kHead) + "2,5,0.5,1.0,0.0\n1,5,0.5,1.0,0.0\n", ":4:"},
  };
  for (size_t i = 0; i < bad.size(); ++i) {
    const std::string p = write(dir, "bad" + std::to_string(i) + ".csv", bad[i].first);
    try {
      r2d::read_planned_paths(p);
      ADD_FAILURE() << "read: " << bad[i].first;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(p + bad[i].second), std::string::npos)
          << e.what() << " for " << bad[i].first;
    }
  }
  EXPECT_THROW(r2d::read_planned_paths(dir + "/missing.csv"), std::runtime_error);
}

TEST(CategoryMap, CellsTakeTheirCategorysColourAndPathsAreDrawnWhereTheyRun) {
  namespace plot = r2d::plot;
  plot::MapImage m;
  m.rows = 20;
  m.cols = 30;
  m.x0 = 1.0;
  m.y0 = 2.0;
  m.res = 0.1;
  m.value.assign(static_cast<size_t>(m.rows * m.cols), NAN);
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < 20; ++c) m.value[static_cast<size_t>(r * m.cols + c)] = c < 10 ? 0 : 1;
  const std::string dir = r2d::test::make_temp_dir("catmap");
  const std::string png = dir + "/map.png";
  const int scale = 4, top = 40;
  // A plan along row 15 (y = 3.5), the driven path along row 5 (y = 2.5).
  plot::category_map(png, "test", m, {{"safe", plot::kGreen}, {"unsafe", plot::kRed}},
                     {{1.0, 2.5}, {3.9, 2.5}}, {{{1.0, 3.5}, {3.9, 3.5}}}, scale);
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  // The centre of the cell at row r, column c (image rows run downwards).
  auto at = [&](int r, int c) {
    return img.at<cv::Vec3b>(top + (m.rows - 1 - r) * scale + scale / 2 - 1, c * scale + 1);
  };
  auto is = [](const cv::Vec3b& p, const plot::Rgb& rgb) {
    return std::abs(p[2] - rgb[0]) < 3 && std::abs(p[1] - rgb[1]) < 3 &&
           std::abs(p[0] - rgb[2]) < 3;
  };
  EXPECT_TRUE(is(at(10, 3), plot::kGreen));
  EXPECT_TRUE(is(at(10, 15), plot::kRed));
  EXPECT_TRUE(is(at(10, 25), {200, 200, 200}));  // no node
  // Both paths cross the green half; the plan is blue, the driven path dark.
  const cv::Vec3b plan = img.at<cv::Vec3b>(top + (m.rows - 1 - 15) * scale + scale / 2, 5 * scale);
  EXPECT_GT(plan[0], 200);  // blue channel
  EXPECT_LT(plan[2], 100);
  const cv::Vec3b driven = img.at<cv::Vec3b>(top + (m.rows - 1 - 5) * scale + scale / 2, 5 * scale);
  EXPECT_LT(driven[0] + driven[1] + driven[2], 200);
  EXPECT_THROW(plot::category_map(dir + "/empty.png", "t", plot::MapImage{}, {}, {}, {}),
               std::runtime_error);
}

}  // namespace
