find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)

ptm_add_library(studio
  SRCS latency.cc take_writer.cc sources.cc pipeline.cc modbus_heads.cc
  DEPS ptm_geometry ptm_sim ptm_extract ptm_reconstruct ptm_label ptm_hw ptm_stream Threads::Threads
  PRIVATE_DEPS ${OpenCV_LIBS})
target_include_directories(ptm_studio SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

ptm_add_test(studio_test
  SRCS bounded_queue_test.cc latency_test.cc take_writer_test.cc pipeline_test.cc sim_heads_test.cc
    head_health_test.cc
  DEPS ptm_studio)
