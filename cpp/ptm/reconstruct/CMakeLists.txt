# ptm_reconstruct: encoder interpolation, ray correspondence, triangulation + Gauss-Newton.
ptm_add_library(reconstruct
  SRCS encoder.cc triangulate.cc reconstruct.cc
  DEPS ptm_geometry)

ptm_add_test(reconstruct_test
  SRCS encoder_test.cc triangulate_test.cc reconstruct_test.cc
  DEPS ptm_reconstruct)

ptm_add_benchmark(reconstruct_benchmark
  SRCS reconstruct_benchmark.cc
  DEPS ptm_reconstruct)
