ptm_add_library(sim
  SRCS random.cc render.cc motor.cc occlusion.cc scene.cc studio.cc
  DEPS ptm_geometry)

ptm_add_test(sim_test
  SRCS render_test.cc motor_test.cc occlusion_test.cc scene_test.cc studio_test.cc
  DEPS ptm_sim)

ptm_add_benchmark(sim_benchmark
  SRCS sim_benchmark.cc
  DEPS ptm_sim)
