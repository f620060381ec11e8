find_package(OpenCV REQUIRED COMPONENTS core imgproc videoio)

ptm_add_library(studio
  SRCS latency.cc take_writer.cc sources.cc pipeline.cc modbus_heads.cc fixed_heads.cc
  DEPS ptm_geometry ptm_sim ptm_extract ptm_reconstruct ptm_label ptm_skeleton ptm_hw ptm_hw_sim ptm_stream
       Threads::Threads
  PRIVATE_DEPS ${OpenCV_LIBS})
target_include_directories(ptm_studio SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# Live GenICam cameras when the camera stage is built (PTM_WITH_GENICAM, needs Aravis).
if(TARGET ptm_camera)
  target_sources(ptm_studio PRIVATE genicam_source.cc)
  target_link_libraries(ptm_studio PUBLIC ptm_camera)
  ptm_add_test(studio_genicam_test
    SRCS genicam_source_test.cc
    DEPS ptm_studio)
  if(TARGET studio_genicam_test)
    target_compile_definitions(studio_genicam_test PRIVATE
      PTM_ARV_FAKE_GV_CAMERA="$<$<BOOL:${PTM_ARV_FAKE_GV_CAMERA}>:${PTM_ARV_FAKE_GV_CAMERA}>")
  endif()
endif()

ptm_add_test(studio_test
  SRCS bounded_queue_test.cc latency_test.cc take_writer_test.cc pipeline_test.cc sim_heads_test.cc
    head_health_test.cc head_latch_test.cc fixed_heads_test.cc
  DEPS ptm_studio)
