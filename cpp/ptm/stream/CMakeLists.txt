# stream: Qualisys Track Manager (QTM) real-time protocol server for existing lab clients.
ptm_add_library(stream
  SRCS qtm_protocol.cc server.cc
  DEPS Threads::Threads)

ptm_add_test(stream_test
  SRCS qtm_protocol_test.cc server_test.cc
  DEPS ptm_stream)

ptm_add_benchmark(stream_benchmark SRCS stream_benchmark.cc DEPS ptm_stream)
