# skeleton: bones, segment frames and joint angles from labeled part poses (the fifth stage).
ptm_add_library(skeleton
  SRCS skeleton.cc synthetic.cc
  DEPS ptm_label Eigen3::Eigen)

ptm_add_test(skeleton_test SRCS skeleton_test.cc DEPS ptm_skeleton)

ptm_add_benchmark(skeleton_benchmark SRCS skeleton_benchmark.cc DEPS ptm_skeleton)
