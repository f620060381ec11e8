find_package(Ceres REQUIRED)

ptm_add_library(calib
  SRCS pan_tilt_calibration.cc sweep_simulator.cc
  DEPS ptm_geometry Ceres::ceres)

ptm_add_test(calib_test
  SRCS pan_tilt_calibration_test.cc
  DEPS ptm_calib)

ptm_add_benchmark(calib_benchmark
  SRCS pan_tilt_calibration_benchmark.cc
  DEPS ptm_calib)
