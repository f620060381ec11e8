ptm_add_library(geometry
  SRCS intrinsics.cc pan_tilt_head.cc camera.cc
  DEPS Eigen3::Eigen)

ptm_add_test(geometry_test
  SRCS intrinsics_test.cc pan_tilt_head_test.cc camera_test.cc
  DEPS ptm_geometry)
