find_package(Ceres REQUIRED)
# OpenCV (essential matrix of the wand calibration's initial poses) stays private.
find_package(OpenCV REQUIRED COMPONENTS core calib3d)

ptm_add_library(calib
  SRCS pan_tilt_calibration.cc sweep_simulator.cc wand_adjustment.cc wand_bump_check.cc
       wand_calibration.cc wand_detection.cc wand_floor_frame.cc wand_initial_poses.cc
       wand_simulator.cc
  DEPS ptm_geometry Ceres::ceres
  PRIVATE_DEPS ${OpenCV_LIBS})
target_include_directories(ptm_calib SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

ptm_add_test(calib_test
  SRCS pan_tilt_calibration_test.cc
  DEPS ptm_calib)

ptm_add_test(wand_calibration_test
  SRCS wand_calibration_test.cc
  DEPS ptm_calib)

ptm_add_benchmark(calib_benchmark
  SRCS pan_tilt_calibration_benchmark.cc
  DEPS ptm_calib)

ptm_add_benchmark(wand_calibration_benchmark
  SRCS wand_calibration_benchmark.cc
  DEPS ptm_calib)
