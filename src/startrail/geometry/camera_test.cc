#include "startrail/geometry/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

TEST(CameraModel, PaperSensorScaleAndField) {
  CameraModel cam;  // defaults are the paper's sensor
  EXPECT_NEAR(cam.focal_px(), 43.3 / 0.015, 1e-9);
  // METHOD.md: 71.4″/px, ≈20.3° field.
  EXPECT_NEAR(cam.pixel_scale_arcsec(), 71.45, 0.05);
  EXPECT_NEAR(cam.fov_x_deg(), 20.1, 0.3);
  EXPECT_NEAR(cam.principal_x(), 511.5, 1e-12);
  EXPECT_NEAR(cam.principal_y(), 511.5, 1e-12);
}

TEST(CameraModel, BoresightLandsOnPrincipalPoint) {
  CameraModel cam;
  cam.cx = 500.25;
  cam.cy = 530.75;
  auto p = cam.project_to_pixel({0, 0, 1});
  ASSERT_TRUE(p);
  EXPECT_DOUBLE_EQ(p->x(), 500.25);
  EXPECT_DOUBLE_EQ(p->y(), 530.75);
}

TEST(CameraModel, AxesFollowConvention) {
  CameraModel cam;
  // A direction tilted toward sensor +x lands right of centre, +y lands below.
  auto px = cam.project_to_pixel({0.01, 0, 1});
  auto py = cam.project_to_pixel({0, 0.01, 1});
  EXPECT_NEAR(px->x() - cam.principal_x(), 0.01 * cam.focal_px(), 1e-9);
  EXPECT_NEAR(py->y() - cam.principal_y(), 0.01 * cam.focal_px(), 1e-9);
  EXPECT_FALSE(cam.project_to_pixel({0, 0, -1}));
}

TEST(CameraModel, RoundTripWithAndWithoutDistortion) {
  for (bool distorted : {false, true}) {
    CameraModel cam;
    if (distorted) {
      cam.k1 = -0.08;
      cam.k2 = 0.01;
      cam.p1 = 2e-4;
      cam.p2 = -1e-4;
    }
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-0.5, cam.width - 0.5);
    double worst = 0;
    for (int i = 0; i < 2000; ++i) {
      Eigen::Vector2d pix(u(rng), u(rng));
      Eigen::Vector3d dir = cam.pixel_to_direction(pix);
      EXPECT_NEAR(dir.norm(), 1.0, 1e-12);
      auto back = cam.project_to_pixel(dir);
      ASSERT_TRUE(back);
      worst = std::max(worst, (*back - pix).norm());
    }
    EXPECT_LT(worst, 1e-8) << (distorted ? "distorted" : "ideal");
  }
}

TEST(CameraModel, AngleBetweenStarsPreservedThroughProjection) {
  CameraModel cam;
  Eigen::Vector3d a = Eigen::Vector3d(0.05, -0.03, 1).normalized();
  Eigen::Vector3d b = Eigen::Vector3d(-0.07, 0.08, 1).normalized();
  Eigen::Vector3d a2 = cam.pixel_to_direction(*cam.project_to_pixel(a));
  Eigen::Vector3d b2 = cam.pixel_to_direction(*cam.project_to_pixel(b));
  EXPECT_NEAR(angle_between(a2, b2), angle_between(a, b), 1e-13);
}

TEST(CameraModel, ValidateRejectsNonsense) {
  CameraModel cam;
  cam.focal_length_mm = 0;
  EXPECT_THROW(cam.validate(), Error);
  cam = CameraModel{};
  cam.pixel_pitch_mm = -1;
  EXPECT_THROW(cam.validate(), Error);
  cam = CameraModel{};
  cam.width = 0;
  EXPECT_THROW(cam.validate(), Error);
  cam = CameraModel{};
  cam.k1 = std::nan("");
  EXPECT_THROW(cam.validate(), Error);
  EXPECT_NO_THROW(CameraModel{}.validate());
}

TEST(CameraModel, InImageUsesPixelEdges) {
  CameraModel cam;
  EXPECT_TRUE(cam.in_image({-0.49, 0}));
  EXPECT_FALSE(cam.in_image({-0.51, 0}));
  EXPECT_TRUE(cam.in_image({1023.49, 1023.49}));
  EXPECT_FALSE(cam.in_image({1023.51, 5}));
  EXPECT_FALSE(cam.in_image({5, 5}, 6));
}

}  // namespace
}  // namespace startrail
