# ptm_extract: threshold, SIMD run scan, union-find labelling, sub-pixel centroids.
ptm_add_library(extract
  SRCS extract.cc
  DEPS ptm_geometry)

ptm_add_test(extract_test
  SRCS extract_test.cc
  DEPS ptm_extract)

if(PTM_BUILD_BENCHMARKS)
  # The benchmark compares against OpenCV; the library itself does not use it.
  find_package(OpenCV REQUIRED COMPONENTS core imgproc features2d)
  ptm_add_benchmark(extract_benchmark
    SRCS extract_benchmark.cc
    DEPS ptm_extract ${OpenCV_LIBS})
  target_include_directories(extract_benchmark PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
