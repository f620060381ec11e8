find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)

# The production library: what talks to real motor drivers.
ptm_add_library(hw
  SRCS register_map.cc driver_client.cc interpolate.cc head_link.cc head_poller.cc tracking.cc
  DEPS ptm_geometry Threads::Threads
  PRIVATE_DEPS PkgConfig::MODBUS)

# The hardware-side simulator (a test fixture): simulated drivers behind real Modbus TCP
# servers, linked by the studio's simulated heads, the bindings and the tests only.
add_library(ptm_hw_sim STATIC sim_driver_server.cc)
add_library(ptm::hw_sim ALIAS ptm_hw_sim)
target_link_libraries(ptm_hw_sim PUBLIC ptm_hw ptm_sim Threads::Threads PRIVATE PkgConfig::MODBUS)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  target_compile_options(ptm_hw_sim PRIVATE -O3)
endif()
ptm_target_defaults(ptm_hw_sim)

ptm_add_test(hw_test
  SRCS register_map_test.cc interpolate_test.cc driver_client_test.cc head_link_test.cc
       head_poller_test.cc tracking_test.cc drive_profile_test.cc
  DEPS ptm_hw ptm_hw_sim PkgConfig::MODBUS)

# Layering: the production library holds no simulator symbol.
if(PTM_BUILD_TESTS)
  add_test(NAME hw_has_no_simulator
    COMMAND sh -c [[syms=$(nm -C "$0") || exit 2
case "$syms" in *SimDriverServer*) echo "$0 holds SimDriverServer: it belongs to ptm_hw_sim"; exit 1;; esac]]
            $<TARGET_FILE:ptm_hw>)
endif()

ptm_add_benchmark(hw_benchmark
  SRCS hw_benchmark.cc
  DEPS ptm_hw ptm_hw_sim)
